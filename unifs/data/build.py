"""A spec's temporal-batch loader over its demo files, and their action normaliser."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from unifs.errors import SpecError

from .dataset import DemoDataset
from .files import DemoFiles, open_files
from .grasp import GraspTargets
from .layout import json_attr, open_demo_file
from .loader import TemporalBatchLoader
from .normalize import ActionNormalizer
from .sampler import TemporalBatchSampler

Paths = str | Path | Sequence[str | Path]


def as_paths(paths: Paths) -> list[Path]:
    return [Path(paths)] if isinstance(paths, (str, Path)) else [Path(p) for p in paths]


def load_normalizer(paths: Paths) -> ActionNormalizer:
    """One file: its stored action statistics, or statistics computed from its actions (LIBERO files).
    Several files: statistics of all their demos' actions together (one normaliser for all tasks)."""
    paths = as_paths(paths)
    if len(paths) > 1:
        return ActionNormalizer.fit(np.concatenate([a for p in paths for a in DemoDataset(p, [], 0).actions]))
    (path,) = paths
    with open_demo_file(path) as f:
        stored = json_attr(f["data"], "action_stats", str(path))
    if stored is not None:
        return ActionNormalizer.from_dict(stored, f"{path}: data attribute action_stats")
    return ActionNormalizer.fit(np.concatenate(DemoDataset(path, [], 0).actions))


def trajectory_weights(dataset: DemoDataset | DemoFiles, sampling: str) -> list[float] | None:
    """data.task_sampling: demos -> None (every demo equally likely: tasks in proportion to their demos);
    balanced -> every file equally likely, then one of its demos uniformly."""
    if sampling == "demos" or not isinstance(dataset, DemoFiles):
        return None
    if sampling != "balanced":
        raise SpecError(f"data.task_sampling={sampling!r}: expected demos or balanced", "data.task_sampling")
    per_file = dataset.demos_per_file()
    return [1.0 / (len(per_file) * per_file[f]) for f in dataset.file_of]


def build_loader(spec, paths: Paths, seed: int | None = None) -> TemporalBatchLoader:
    """Temporal-batch loader of `spec` over its demo file(s) `paths`: dataset (one file, or several as
    one, each with its instruction), one normaliser over all of them, sampler (seeded by train.seed), and
    the trajectories' grasp points when train.grasp_aux_weight asks for them."""
    paths = as_paths(paths)
    if len(paths) == 1:
        ds = DemoDataset(paths[0], spec.task.cameras, spec.data.num_demos, spec.data.cache_images_mb)
    else:
        ds = open_files(paths, spec.task.cameras, spec.data.num_demos, spec.data.cache_images_mb)
    sampler = TemporalBatchSampler(ds.lengths, spec.data.window, spec.data.samples_per_traj,
                                   spec.train.trajectories_per_batch, spec.train.seed if seed is None else seed,
                                   weights=trajectory_weights(ds, spec.data.task_sampling),
                                   early_steps=spec.data.early_steps, early_weight=spec.data.early_weight)
    grasp = GraspTargets.of(ds, spec.train.grasp_aux_frames) if spec.train.grasp_aux_weight > 0 else None
    return TemporalBatchLoader(ds, sampler, load_normalizer(paths), spec.model.chunk_size, spec.data.shift_pixels,
                               spec.data.clip_actions, grasp)
