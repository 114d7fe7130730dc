"""Frequency Feature Replacement (paper Algorithm 2).

H'[t] = H[floor(t / n) * n] along the temporal dimension: every position reuses the value computed
at the start of its block, which is what a group updated every n steps holds in cached inference.
`index_select` is differentiable: the gradient of every copy flows back into its block start.

With a phase p (beyond the paper, `train.ffr_phase`), blocks start at position 0 and wherever
(t + p) % n == 0: the temporal batch begins p steps into a block, as cached inference sees a window
that does not start at a refresh, but with position 0 computed fresh since nothing comes before it.
One phase for every group keeps the nesting: a slower group's block starts are a faster group's too.
"""
from __future__ import annotations

import torch


def ffr_index(length: int, interval: int, device: torch.device | str | None = None, phase: int = 0) -> torch.Tensor:
    """Block-start position of each of `length` positions: [0,..,0, n,..,n, 2n, ...]; with a phase p,
    max(0, floor((t + p) / n) * n - p)."""
    if interval < 1:
        raise ValueError(f"interval must be >= 1, got {interval}")
    if phase < 0:
        raise ValueError(f"phase must be >= 0, got {phase}")
    t = torch.arange(length, device=device)
    return ((t + phase) // interval * interval - phase).clamp(min=0)


def ffr(h: torch.Tensor, interval: int, dim: int = 1, phase: int = 0) -> torch.Tensor:
    """Replace position t of `h` along `dim` by the start of its block (`ffr_index`)."""
    if interval == 1:
        return h
    return h.index_select(dim, ffr_index(h.shape[dim], interval, h.device, phase))


def ffr_blocks(length: int, interval: int, device: torch.device | str | None = None,
               phase: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    """(block starts, block number of each position): the positions sparse FFR computes, and which
    of them each of the `length` positions copies."""
    block_start = ffr_index(length, interval, device, phase)
    starts = torch.unique(block_start)  # sorted
    return starts, torch.searchsorted(starts, block_start)
