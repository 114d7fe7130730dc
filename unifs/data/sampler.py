"""Temporal batches (paper Algorithm 1).

For each trajectory of the batch (length T): W = min(T, W_max); a window start uniform in
[0, T - W]; K' sorted steps drawn without replacement from the window; when the window is
shorter than K', all its steps are taken and the last one is repeated to K'. Trajectories are drawn
uniformly, or with `weights` (one per trajectory: a suite's files balanced, unifs.data.build). With
`early_steps`, a trajectory's first steps are drawn `early_weight` times as likely as the rest of the
window (still without replacement): the frames before a suite's tasks part ways are the only ones
where the instruction alone says what to do.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def sample_window(rng: np.random.Generator, length: int, window: int) -> tuple[int, int]:
    """(start, W): W = min(T, W_max), start uniform in [0, T - W]."""
    w = min(length, window)
    return int(rng.integers(0, length - w + 1)), w


def temporal_indices(rng: np.random.Generator, length: int, window: int, samples: int,
                     early_steps: int = 0, early_weight: float = 1.0) -> np.ndarray:
    """(samples,) sorted step indices of one trajectory."""
    start, w = sample_window(rng, length, window)
    n = min(samples, w)
    p = None
    if early_steps and early_weight != 1.0 and start < early_steps:
        p = np.where(start + np.arange(w) < early_steps, early_weight, 1.0)
        p /= p.sum()
    picked = np.sort(rng.choice(w, size=n, replace=False, p=p)) + start
    if n < samples:
        picked = np.concatenate([picked, np.full(samples - n, picked[-1])])
    return picked


@dataclass
class TemporalBatchSampler:
    """Draws (trajectory ids, step indices) batches; seeded, with resumable state."""

    lengths: list[int]
    window: int
    samples_per_traj: int
    trajectories_per_batch: int
    seed: int = 0
    weights: list[float] | None = None  # relative probability of each trajectory; None = uniform
    early_steps: int = 0  # a trajectory's first steps drawn early_weight times as often (0 = off)
    early_weight: float = 1.0

    def __post_init__(self) -> None:
        if not self.lengths or min(self.lengths) < 1:
            raise ValueError("every trajectory needs at least one step")
        if min(self.window, self.samples_per_traj, self.trajectories_per_batch) < 1:
            raise ValueError("window, samples_per_traj and trajectories_per_batch must be >= 1")
        self.p = None
        if self.weights is not None:
            w = np.asarray(self.weights, dtype=np.float64)
            if w.shape != (len(self.lengths),) or (w < 0).any() or w.sum() <= 0:
                raise ValueError("weights must be one non-negative number per trajectory, not all 0")
            self.p = w / w.sum()
        self.rng = np.random.default_rng(self.seed)
        self.batches = 0

    def sample(self) -> tuple[np.ndarray, np.ndarray]:
        """(B,) trajectory ids (distinct when there are enough) and (B, K') sorted step indices."""
        n, b = len(self.lengths), self.trajectories_per_batch
        trajs = self.rng.choice(n, size=b, replace=b > n, p=self.p)
        steps = np.stack([temporal_indices(self.rng, self.lengths[t], self.window, self.samples_per_traj,
                                           self.early_steps, self.early_weight) for t in trajs])
        self.batches += 1
        return trajs, steps

    def state_dict(self) -> dict:
        return {"rng": self.rng.bit_generator.state, "batches": self.batches}

    def load_state_dict(self, state: dict) -> None:
        self.rng.bit_generator.state = state["rng"]
        self.batches = int(state["batches"])
