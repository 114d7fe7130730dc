"""Temporal batches from a DemoDataset (or DemoFiles): images, proprio, normalised action chunks, the
instruction of each trajectory.

    batch = loader.next_batch()
    batch["images"]      uint8   (B, K', n_cams, H, W, 3)
    batch["proprio"]     float32 (B, K', 8)
    batch["actions"]     float32 (B, K', chunk, 7), normalised
    batch["instruction"] list[str] (B), each trajectory's;  batch["tasks"] int64 (B,) its index in dataset.instructions
    batch["indices"]     int64   (B, K') step of each sample;  batch["demos"] int64 (B,)
    batch["grasp"]       float32 (B, 3) each trajectory's grasp point, centred and scaled (only with `grasp`)
    batch["grasp_counted"] bool  (B, K') the samples where that target counts (only with `grasp`)
"""
from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from .augment import random_shift
from .dataset import DemoDataset
from .files import DemoFiles
from .grasp import GraspTargets
from .normalize import ActionNormalizer
from .sampler import TemporalBatchSampler


class TemporalBatchLoader:
    def __init__(self, dataset: DemoDataset | DemoFiles, sampler: TemporalBatchSampler, normalizer: ActionNormalizer,
                 chunk_size: int, shift_pixels: int = 0, clip_actions: bool = True, grasp: GraspTargets | None = None):
        if sampler.lengths != dataset.lengths:
            raise ValueError("the sampler was built for other trajectories than the dataset holds")
        self.dataset = dataset
        self.sampler = sampler
        self.normalizer = normalizer
        self.chunk_size = chunk_size
        self.shift_pixels = shift_pixels
        self.clip_actions = clip_actions
        self.grasp = grasp

    def next_batch(self, part: slice = slice(None)) -> dict[str, Any]:
        """The next batch; `part` keeps only some of its trajectories (one process's share of a global
        batch: the sampler still draws the whole batch, so every process stays in step)."""
        demos, steps = self.sampler.sample()
        # offsets for the whole global batch, from the sampler's (checkpointed) generator: every
        # process draws the same ones and a resumed run the same as an uninterrupted one
        offsets_rng = np.random.default_rng(self.sampler.rng.integers(2**63)) if self.shift_pixels else None
        demos, steps = demos[part], steps[part]
        ds = self.dataset
        chunks = np.stack([ds.chunks(d, s, self.chunk_size) for d, s in zip(demos, steps)])
        images = np.stack([ds.images(d, s) for d, s in zip(demos, steps)])
        batch = {
            "images": random_shift(images, offsets_rng, self.shift_pixels) if self.shift_pixels else images,
            "proprio": np.stack([ds.proprio(d, s) for d, s in zip(demos, steps)]),
            "actions": self.normalizer.normalize(chunks, clip=self.clip_actions),
            "instruction": [ds.instructions[ds.task_of(d)] for d in demos],
            "tasks": np.array([ds.task_of(d) for d in demos], dtype=np.int64),
            "indices": steps.astype(np.int64),
            "demos": demos.astype(np.int64),
        }
        if self.grasp is not None:
            batch["grasp"] = self.grasp.normalized(demos)
            batch["grasp_counted"] = self.grasp.counted(steps)
        return batch

    def __iter__(self) -> Iterator[dict[str, Any]]:
        while True:
            yield self.next_batch()

    def state_dict(self) -> dict:
        return self.sampler.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.sampler.load_state_dict(state)


def to_torch(batch: dict[str, Any]) -> dict[str, Any]:
    """The same batch with numpy arrays as torch tensors (shared memory, no copy)."""
    import torch

    return {k: torch.from_numpy(v) if isinstance(v, np.ndarray) else v for k, v in batch.items()}
