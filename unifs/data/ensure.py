"""The dataset a spec trains on: its path, collecting it when missing, checking it when present."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from unifs.errors import SpecError

from .dataset import DemoDataset
from .layout import json_attr, open_demo_file
from .loader import TemporalBatchLoader
from .normalize import ActionNormalizer
from .sampler import TemporalBatchSampler
from .settings import collect_settings, dataset_path


def ensure_dataset(spec) -> Path:
    """The demo file of `spec`; collected with the scripted expert first if it does not exist."""
    path = dataset_path(spec)
    if not path.exists():
        from unifs.collect import collect  # lazy: reading data needs no simulator

        collect(spec, out=path)
    check_matches(path, spec)
    return path


def check_matches(path: Path, spec) -> None:
    """The file holds what the spec describes: its cameras at task.camera_size, and for a unifs
    file the same task and collect settings (they are part of the training hash)."""
    ds = DemoDataset(path, spec.task.cameras, spec.data.num_demos)
    h, w = ds.image_shape[:2]
    if (h, w) != (spec.task.camera_size, spec.task.camera_size):
        raise SpecError(f"{path}: images are {h}x{w} but task.camera_size={spec.task.camera_size}; "
                        f"set task.camera_size={h} or collect another file")
    with open_demo_file(path) as f:
        made = json_attr(f["data"], "unifs_collect", str(path))
    if made is None:
        return  # not collected by unifs (e.g. LIBERO): nothing more to compare
    want = collect_settings(spec)
    diff = [f"{k}: file {made.get(k)!r}, spec {v!r}" for k, v in flat(want).items() if flat(made).get(k) != v]
    if diff:
        raise SpecError(f"{path}: collected with other settings ({'; '.join(diff)}); "
                        "use the file's settings, or another data.path / collect.out")


def flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        out.update(flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def load_normalizer(path: str | Path) -> ActionNormalizer:
    """The file's stored action statistics, or statistics computed from its actions (LIBERO files)."""
    with open_demo_file(path) as f:
        stored = json_attr(f["data"], "action_stats", str(path))
    if stored is not None:
        return ActionNormalizer.from_dict(stored, f"{path}: data attribute action_stats")
    return ActionNormalizer.fit(np.concatenate(DemoDataset(path, [], 0).actions))


def build_loader(spec, path: str | Path | None = None, seed: int | None = None) -> TemporalBatchLoader:
    """Temporal-batch loader of `spec`: dataset, normaliser, sampler (seeded by train.seed)."""
    path = Path(path or dataset_path(spec))
    ds = DemoDataset(path, spec.task.cameras, spec.data.num_demos, spec.data.cache_images_mb)
    sampler = TemporalBatchSampler(ds.lengths, spec.data.window, spec.data.samples_per_traj,
                                   spec.train.trajectories_per_batch, spec.train.seed if seed is None else seed)
    return TemporalBatchLoader(ds, sampler, load_normalizer(path), spec.model.chunk_size, spec.data.shift_pixels)
