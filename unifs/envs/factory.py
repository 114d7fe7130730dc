"""make_env: the env of a task config, a robosuite TaskEnv or, for a LIBERO suite, a LiberoEnv."""
from __future__ import annotations

from unifs.config.task_schema import TaskConfig

from .task_env import TaskEnv
from .tasks import task_info


def make_env(cfg: TaskConfig, suite_task: int = 0) -> TaskEnv:
    """The env of `cfg` playing its suite task `suite_task` (0 for a single task; a robosuite suite's
    env switches tasks with `select`). One LIBERO env per process, and one task per LIBERO env:
    another one made in the same process after close() can render wrong images."""
    if task_info(cfg.name).libero:
        from .libero_env import LiberoEnv  # lazy: needs the LIBERO extra

        return LiberoEnv(cfg, suite_task)
    return TaskEnv(cfg, suite_task)
