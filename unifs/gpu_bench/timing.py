"""The timed step and the cycle protocol: host in, host out, synchronised, after warm-up.

A timed step starts from what a robot's host holds, uint8 camera images, float proprio and the
instruction as a string, and ends with the action chunk in host memory: tokenisation, host ->
device copies, the due groups' compute and the device -> host copy of the chunk, with the device
synchronised before the clock starts and before it stops. Every cycle position reads its own
random frame (no input is served from a cache).
"""
from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import numpy as np
import torch

from unifs.model import InferenceEngine, Observation

from .machine import synchronize


@dataclass(frozen=True)
class Frame:
    images: torch.Tensor  # uint8 (n_cams, H, W, 3), host
    proprio: torch.Tensor  # float (proprio_dim,), host
    instruction: str


@dataclass(frozen=True)
class Protocol:
    warmup_cycles: int  # untimed whole cycles per engine first (captures happen in these)
    cycles: int  # timed whole cycles
    full_per_cycle: int  # full steps (every interval 1) interleaved among each timed cycle's steps


def random_frames(count: int, cams: int, size: int, proprio_dim: int, instruction: str, seed: int) -> list[Frame]:
    g = torch.Generator().manual_seed(seed)
    return [Frame(torch.randint(0, 256, (cams, size, size, 3), dtype=torch.uint8, generator=g),
                  torch.randn(proprio_dim, generator=g), instruction) for _ in range(count)]


def host_step(engine: InferenceEngine, frame: Frame) -> tuple[torch.Tensor, float]:
    """(chunk on the host, wall ms) of one step from the host frame."""
    device = engine.policy.device
    synchronize(device)
    start = time.perf_counter()
    ids = engine.policy.tokenize([frame.instruction])[0]
    chunk = engine.step(Observation(frame.images, frame.proprio, ids))  # ends with .cpu() and a device sync
    synchronize(device)
    return chunk, (time.perf_counter() - start) * 1e3


def full_positions(cycle: int, count: int) -> set[int]:
    """Cycle positions after which a full step is interleaved: `count` of them, evenly spread."""
    return {round(i * cycle / count) for i in range(count)} if count else set()


def run_cycles(cached: InferenceEngine, full: InferenceEngine | None, frames: list[Frame], cycle: int,
               protocol: Protocol) -> dict:
    """Warm-up cycles, then timed cycles of `cycle` steps of `cached` with `full` steps interleaved
    (so that both see the same clocks and background load). The chunks of the last cycle are kept,
    per position."""
    interleave = full_positions(cycle, protocol.full_per_cycle) if full is not None else set()
    cached.reset()
    if full is not None:
        full.reset()
    step_ms: list[float] = []
    full_ms: list[float] = []
    chunks: list[torch.Tensor] = []
    for c in range(protocol.warmup_cycles + protocol.cycles):
        timed = c >= protocol.warmup_cycles
        chunks = []
        for t in range(cycle):
            chunk, ms = host_step(cached, frames[t % len(frames)])
            chunks.append(chunk)
            if timed:
                step_ms.append(ms)
            if t in interleave:
                _, ms = host_step(full, frames[t % len(frames)])
                if timed:
                    full_ms.append(ms)
    return {"step_ms": step_ms, "full_ms": full_ms, "chunks": chunks,
            "groups_ran": [h["groups_ran"] for h in cached.history[:cycle]]}


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q))


def step_stats(step_ms: list[float], full_ms: list[float], cycle: int) -> dict:
    """full_ms: median full step; per cycle position the median over cycles, and mean / fastest /
    slowest_ms the mean, min and max of those medians; p50 / p90 over every timed step pooled."""
    medians = [statistics.median(step_ms[p::cycle]) for p in range(cycle)]
    full = full_ms or step_ms  # without interleaved full steps (baseline: every step is full)
    return {
        "full_ms": statistics.median(full), "full_p90_ms": percentile(full, 90),
        "mean_ms": statistics.fmean(medians), "fastest_ms": min(medians), "slowest_ms": max(medians),
        "p50_ms": percentile(step_ms, 50), "p90_ms": percentile(step_ms, 90),
        "per_position_median_ms": medians, "step_ms": step_ms, "full_step_ms": full_ms,
    }
