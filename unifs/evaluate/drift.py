"""Per-layer drift between consecutive prediction steps: 1 - cos(h_t, h_{t+1}), mean over tokens."""
from __future__ import annotations

import torch


def cosine_drift(prev: torch.Tensor, cur: torch.Tensor) -> float:
    """Mean over tokens of 1 - cos between two (..., tokens, channels) hidden states."""
    cos = torch.nn.functional.cosine_similarity(prev.float(), cur.float(), dim=-1, eps=1e-8)
    return float((1 - cos).mean())


class DriftRecorder:
    """Feed one step's hidden states (name -> tensor) at a time; keeps one row of drifts per transition."""

    def __init__(self) -> None:
        self.names: list[str] | None = None
        self.prev: dict[str, torch.Tensor] | None = None
        self.rows: list[list[float]] = []

    def add(self, hidden: dict[str, torch.Tensor]) -> None:
        if self.names is None:
            self.names = list(hidden)
        if self.prev is not None:
            self.rows.append([cosine_drift(self.prev[n], hidden[n]) for n in self.names])
        self.prev = {n: hidden[n].detach().clone() for n in self.names}
