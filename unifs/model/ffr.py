"""Frequency Feature Replacement (paper Algorithm 2).

H'[t] = H[floor(t / n) * n] along the temporal dimension: every position reuses the value computed
at the start of its block, which is what a group updated every n steps holds in cached inference.
`index_select` is differentiable: the gradient of every copy flows back into its block start.
"""
from __future__ import annotations

import torch


def ffr_index(length: int, interval: int, device: torch.device | str | None = None) -> torch.Tensor:
    """Block-start position of each of `length` positions: [0,..,0, n,..,n, 2n, ...]."""
    if interval < 1:
        raise ValueError(f"interval must be >= 1, got {interval}")
    return torch.arange(length, device=device) // interval * interval


def ffr(h: torch.Tensor, interval: int, dim: int = 1) -> torch.Tensor:
    """Replace position t of `h` along `dim` by position floor(t / interval) * interval."""
    if interval == 1:
        return h
    return h.index_select(dim, ffr_index(h.shape[dim], interval, h.device))
