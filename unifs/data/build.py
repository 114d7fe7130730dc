"""A spec's temporal-batch loader over a demo file, and the file's action normaliser."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .dataset import DemoDataset
from .layout import json_attr, open_demo_file
from .loader import TemporalBatchLoader
from .normalize import ActionNormalizer
from .sampler import TemporalBatchSampler


def load_normalizer(path: str | Path) -> ActionNormalizer:
    """The file's stored action statistics, or statistics computed from its actions (LIBERO files)."""
    with open_demo_file(path) as f:
        stored = json_attr(f["data"], "action_stats", str(path))
    if stored is not None:
        return ActionNormalizer.from_dict(stored, f"{path}: data attribute action_stats")
    return ActionNormalizer.fit(np.concatenate(DemoDataset(path, [], 0).actions))


def build_loader(spec, path: str | Path, seed: int | None = None) -> TemporalBatchLoader:
    """Temporal-batch loader of `spec` over the demo file `path`: dataset, normaliser, sampler
    (seeded by train.seed)."""
    path = Path(path)
    ds = DemoDataset(path, spec.task.cameras, spec.data.num_demos, spec.data.cache_images_mb)
    sampler = TemporalBatchSampler(ds.lengths, spec.data.window, spec.data.samples_per_traj,
                                   spec.train.trajectories_per_batch, spec.train.seed if seed is None else seed)
    return TemporalBatchLoader(ds, sampler, load_normalizer(path), spec.model.chunk_size, spec.data.shift_pixels,
                               spec.data.clip_actions)
