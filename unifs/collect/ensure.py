"""The demo file a spec trains on: collected with the scripted expert when missing, checked when present."""
from __future__ import annotations

from pathlib import Path

from unifs.data import DemoDataset
from unifs.errors import SpecError

from .settings import check_collect_settings, dataset_path


def ensure_dataset(spec) -> Path:
    """The demo file of `spec`; collected with the scripted expert first if it does not exist."""
    path = dataset_path(spec)
    if not path.exists():
        from .collector import collect  # lazy: the simulator is imported only to collect

        collect(spec, out=path)
    check_dataset(path, spec)
    return path


def check_dataset(path: Path, spec) -> None:
    """The file holds what the spec describes: its cameras at task.camera_size, and for a unifs
    file the same task and collect settings."""
    ds = DemoDataset(path, spec.task.cameras, spec.data.num_demos)
    h, w = ds.image_shape[:2]
    if (h, w) != (spec.task.camera_size, spec.task.camera_size):
        raise SpecError(f"{path}: images are {h}x{w} but task.camera_size={spec.task.camera_size}; "
                        f"set task.camera_size={h} or collect another file")
    check_collect_settings(path, spec, required=False)
