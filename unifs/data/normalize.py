"""Action normalisation: per-dimension 1st/99th percentiles mapped to [-1, 1] (OpenVLA style).

The gripper dimension (already -1 / +1) is left as it is. Values outside [q01, q99] clip to ±1,
unless `clip=False`: OpenVLA clips because it bins actions into tokens, while an L1 regression can
take the tail as it is (on Lift the tail is the first frames of the demos that start far off).
A dimension with q01 == q99 (e.g. rotation, which the experts never command) maps to 0.
Statistics are JSON: stored in the demo file (`data` attribute `action_stats`) and copied to runs.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from unifs.atomic import atomic_write_json
from unifs.errors import SpecError

EPS = 1e-8


@dataclass
class ActionNormalizer:
    q01: np.ndarray
    q99: np.ndarray
    mask: np.ndarray  # True where a dimension is normalised

    @classmethod
    def fit(cls, actions: np.ndarray, keep: tuple[int, ...] = (6,)) -> "ActionNormalizer":
        actions = np.asarray(actions, dtype=np.float64)
        if actions.ndim != 2 or len(actions) == 0:
            raise ValueError(f"actions must be a non-empty (N, D) array, got shape {actions.shape}")
        mask = np.ones(actions.shape[1], dtype=bool)
        mask[list(keep)] = False
        return cls(np.quantile(actions, 0.01, axis=0), np.quantile(actions, 0.99, axis=0), mask)

    @classmethod
    def identity(cls, dim: int, keep: tuple[int, ...] = (6,)) -> "ActionNormalizer":
        """q01 = -1, q99 = +1 on every dimension: actions pass through unchanged (an untrained policy's)."""
        mask = np.ones(dim, dtype=bool)
        mask[[k for k in keep if k < dim]] = False
        return cls(-np.ones(dim), np.ones(dim), mask)

    def normalize(self, actions: np.ndarray, clip: bool = True) -> np.ndarray:
        a = np.asarray(actions, dtype=np.float32)
        span = (self.q99 - self.q01).astype(np.float32)
        scaled = np.where(span > EPS, 2 * (a - self.q01) / np.maximum(span, EPS) - 1, 0.0)
        return np.where(self.mask, np.clip(scaled, -1, 1) if clip else scaled, a).astype(np.float32)

    def unnormalize(self, actions: np.ndarray) -> np.ndarray:
        a = np.asarray(actions, dtype=np.float32)
        raw = (a + 1) / 2 * (self.q99 - self.q01) + self.q01
        return np.where(self.mask, raw, a).astype(np.float32)

    def to_dict(self) -> dict:
        return {"q01": self.q01.tolist(), "q99": self.q99.tolist(), "normalized": self.mask.tolist()}

    @classmethod
    def from_dict(cls, d: dict, where: str = "action stats") -> "ActionNormalizer":
        try:
            q01, q99, mask = (np.asarray(d[k], dtype=np.float64) for k in ("q01", "q99", "normalized"))
        except (KeyError, TypeError, ValueError) as err:
            raise SpecError(f"{where}: expected keys q01, q99, normalized with numeric lists ({err})") from None
        if not (q01.shape == q99.shape == mask.shape) or q01.ndim != 1:
            raise SpecError(f"{where}: q01, q99 and normalized must be lists of the same length")
        return cls(q01, q99, mask.astype(bool))

    def save(self, path: str | Path) -> None:
        atomic_write_json(path, self.to_dict())

    @classmethod
    def load(cls, path: str | Path) -> "ActionNormalizer":
        path = Path(path)
        if not path.is_file():
            raise SpecError(f"{path}: no such action statistics file")
        try:
            d = json.loads(path.read_text())
        except json.JSONDecodeError as err:
            raise SpecError(f"{path}: not valid JSON ({err})") from None
        return cls.from_dict(d, str(path))
