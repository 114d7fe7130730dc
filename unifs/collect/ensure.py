"""The demo files a spec trains on: collected with the scripted expert when missing, checked when present."""
from __future__ import annotations

from pathlib import Path

from unifs.data import DemoDataset
from unifs.envs import task_info
from unifs.errors import SpecError

from .settings import check_collect_settings, check_collectable, dataset_path, demo_files


def ensure_datasets(spec) -> list[Path]:
    """The demo files of `spec` (`demo_files`), those missing collected with the scripted expert first."""
    files = demo_files(spec)
    missing = [f for f in files if not f.path.exists()]
    if missing:
        check_collectable(spec, files)  # before the simulator is imported
        from .collector import collect  # lazy: the simulator is imported only to collect

        collect(spec)
    tasks = task_info(spec.task.name).tasks
    for f in files:
        task = None if f.suite_task is None else tasks[f.suite_task]
        check_dataset(f.path, spec, None if task is None else task.name)
        if task is not None:
            check_instruction(f.path, spec.task.instruction or task.instruction, task.name)
    return [f.path for f in files]


def check_instruction(path: Path, expected: str, task: str) -> None:
    """A suite's file holds demos of its own task: its problem_info's instruction is the task's."""
    found = DemoDataset(path, []).instruction
    if found != expected:
        raise SpecError(f"{path}: its problem_info says {found!r}, but suite task {task} is {expected!r}; "
                        "the file of another task, or a renamed one?")


def ensure_dataset(spec) -> Path:
    """The one demo file of a single-file spec; collected with the scripted expert first if it does not exist."""
    path = dataset_path(spec)
    if not path.exists():
        from .collector import collect  # lazy: the simulator is imported only to collect

        collect(spec, out=path)
    check_dataset(path, spec)
    return path


def check_dataset(path: Path, spec, suite_task: str | None = None) -> None:
    """The file holds what the spec describes: its cameras at task.camera_size, and for a unifs
    file the same task and collect settings (for `suite_task`, or any task of the spec's)."""
    ds = DemoDataset(path, spec.task.cameras, spec.data.num_demos)
    h, w = ds.image_shape[:2]
    if (h, w) != (spec.task.camera_size, spec.task.camera_size):
        raise SpecError(f"{path}: images are {h}x{w} but task.camera_size={spec.task.camera_size}; "
                        f"set task.camera_size={h} or collect another file")
    check_collect_settings(path, spec, required=False, suite_task=suite_task)
