"""One bf16-autocast training step (forward with FFR, MLS loss, backward, AdamW) of a temporal batch.

fp32 weights, gradients and AdamW state; the forward and backward under torch.autocast(bfloat16).
The batch is random: uint8 images, proprio and target chunks of 1 trajectory x K' samples, already
on the device (the loader's cost is not in it).
"""
from __future__ import annotations

import math
import statistics
import time

import torch

from unifs.model import Observation, UniFSPolicy

from .machine import peak_memory_mib, reset_peak_memory, synchronize
from .timing import Frame


def temporal_batch(policy: UniFSPolicy, frames: list[Frame], device: torch.device) -> tuple[Observation, torch.Tensor]:
    """(Observation with leading dims (1, K'), target chunks (1, K', T, D)), on `device`."""
    ids = policy.tokenize([frames[0].instruction])
    images = torch.stack([f.images for f in frames])[None]
    proprio = torch.stack([f.proprio for f in frames])[None]
    obs = Observation(images, proprio, ids[:, None].expand(1, len(frames), -1).clone()).to(device)
    g = torch.Generator().manual_seed(len(frames))
    target = torch.randn(1, len(frames), policy.cfg.chunk_size, policy.cfg.action_dim, generator=g)
    return obs, target.to(device)


def one_step(policy: UniFSPolicy, optimizer: torch.optim.Optimizer, obs: Observation, target: torch.Tensor) -> tuple[float, float]:
    """(wall ms, loss) of one optimiser step, synchronised."""
    device = target.device
    synchronize(device)
    start = time.perf_counter()
    optimizer.zero_grad(set_to_none=True)
    with torch.autocast(device.type, dtype=torch.bfloat16):
        loss, _ = policy.loss(obs, target, sparse=True)
    loss.backward()
    optimizer.step()
    synchronize(device)
    return (time.perf_counter() - start) * 1e3, loss.item()


def train_step(policy: UniFSPolicy, frames: list[Frame], warmup: int, repeats: int) -> dict:
    """Median of `repeats` steps after `warmup`; peak memory over all of them. The weights change
    (AdamW steps): time inference before this, or on a fresh policy."""
    device = policy.device
    obs, target = temporal_batch(policy, frames, device)
    reset_peak_memory(device)
    optimizer = torch.optim.AdamW(policy.parameters(), lr=1e-5, fused=device.type == "cuda")
    policy.train()
    steps = [one_step(policy, optimizer, obs, target) for _ in range(warmup + repeats)]
    policy.eval()
    optimizer.zero_grad(set_to_none=True)
    timed = [ms for ms, _ in steps[warmup:]]
    losses = [loss for _, loss in steps]
    result = {
        "precision": "bf16 autocast, fp32 weights / grads / AdamW state", "ffr": "sparse",
        "batch": [1, len(frames)], "warmup": warmup, "repeats": repeats,
        "step_ms": statistics.median(timed), "step_ms_all": timed, "peak_memory_mib": peak_memory_mib(device),
        "losses": losses, "finite": all(math.isfinite(x) for x in losses),
    }
    del optimizer
    reset_peak_memory(device)
    return result
