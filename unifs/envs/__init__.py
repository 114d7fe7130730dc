"""Simulated tasks: robosuite Lift, Stack and the memory task SwapCubes, with scripted experts;
the LIBERO suites (libero_env, with the LIBERO extra) behind the same interface.

    env = make_env(spec.task); obs = env.reset(seed=0); obs, r, done, info = env.step(a, render=False)
    env = make_env(spec.task, suite_task=3); obs = env.reset(seed=0, init_state=7)   # task.name=libero_*

Never imports unifs.model, unifs.data or unifs.collect. `gl` comes first: it picks MUJOCO_GL before
mujoco is imported.
"""
from .gl import BACKEND as GL_BACKEND  # noqa: I001  (must precede robosuite)
from .task_env import TaskEnv, make_proprio
from .factory import make_env
from .tasks import TASKS, TaskInfo, task_info
from .experts import make_expert
from .expert_rollout import ExpertEpisode, expert_episode

__all__ = [
    "ExpertEpisode", "GL_BACKEND", "TASKS", "TaskEnv", "TaskInfo", "expert_episode", "make_env", "make_expert",
    "make_proprio", "task_info",
]
