"""How far the engine's chunks are from the FFR training forward, and captured steps from eager ones."""
from __future__ import annotations

import torch

from unifs.model import InferenceEngine, UniFSPolicy

from .timing import Frame
from .training import temporal_batch


@torch.no_grad()
def engine_vs_ffr(policy: UniFSPolicy, frames: list[Frame]) -> float:
    """Max |engine chunk − FFR training forward (last MLS group)| over one temporal batch of the
    frames, with the training intervals: the invariant that makes cached inference exact."""
    obs, _ = temporal_batch(policy, frames, policy.device)
    chunks = policy.forward_train(obs)[-1][0].float().cpu()
    engine = InferenceEngine(policy, policy.intervals)
    return max((engine.step(obs[0, t]) - chunks[t]).abs().max().item() for t in range(len(frames)))


def max_chunk_diff(chunks: list[torch.Tensor], reference: list[torch.Tensor]) -> float:
    """Max |a − b| over two runs' chunks of the same cycle positions."""
    if len(chunks) != len(reference):
        raise ValueError(f"{len(chunks)} chunks against {len(reference)} reference chunks")
    return max((a - b).abs().max().item() for a, b in zip(chunks, reference))
