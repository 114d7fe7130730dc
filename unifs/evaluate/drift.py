"""Per-layer drift: 1 - cos(h_t, h_{t+1}), mean over tokens, between consecutive prediction steps and
between a layer's consecutive refreshes.

Under the cached engine a layer of a slow group keeps its output between refreshes, so its drift
between consecutive steps is zero there by construction; `refresh_rows` holds, at each step where
the layer's group ran, its drift against its value at the group's previous run (NaN elsewhere).
"""
from __future__ import annotations

import math
from typing import Sequence

import torch


def cosine_drift(prev: torch.Tensor, cur: torch.Tensor) -> float:
    """Mean over tokens of 1 - cos between two (..., tokens, channels) hidden states."""
    cos = torch.nn.functional.cosine_similarity(prev.float(), cur.float(), dim=-1, eps=1e-8)
    return float((1 - cos).mean())


class DriftRecorder:
    """Feed one step's hidden states (name -> tensor) at a time, with the groups that ran at that step;
    keeps one row of drifts per transition (`rows`: against the previous step; `refresh_rows`: against
    the layer's previous refresh, NaN where its group did not run).

    `groups` (name -> frequency group, e.g. InferenceEngine.hidden_groups) may come with the first
    step; without it, or without `groups_ran`, every layer counts as refreshed at every step."""

    def __init__(self, groups: dict[str, int] | None = None) -> None:
        self.names: list[str] | None = None
        self.groups = groups
        self.prev: dict[str, torch.Tensor] | None = None
        self.last_refresh: dict[str, torch.Tensor] = {}
        self.rows: list[list[float]] = []
        self.refresh_rows: list[list[float]] = []

    def add(self, hidden: dict[str, torch.Tensor], groups_ran: Sequence[int] | None = None,
            groups: dict[str, int] | None = None) -> None:
        if groups is not None:
            self.groups = groups
        if self.names is None:
            self.names = list(hidden)
        ran = None if groups_ran is None or self.groups is None else set(groups_ran)
        refreshed = [ran is None or self.groups[n] in ran for n in self.names]
        if self.prev is not None:
            self.rows.append([cosine_drift(self.prev[n], hidden[n]) for n in self.names])
            self.refresh_rows.append([cosine_drift(self.last_refresh[n], hidden[n]) if fresh else math.nan
                                      for n, fresh in zip(self.names, refreshed)])
        self.prev = {n: hidden[n].detach().clone() for n in self.names}
        for n, fresh in zip(self.names, refreshed):
            if fresh or n not in self.last_refresh:
                self.last_refresh[n] = self.prev[n]  # never written in place: a new clone every step

    @property
    def layer_groups(self) -> list[int]:
        """The group of each recorded layer (in `names` order); [] when no groups were given."""
        return [self.groups[n] for n in self.names or []] if self.groups is not None else []
