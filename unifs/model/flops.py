"""FLOPs per frequency group and the theoretical speedup of a schedule.

FLOPs are counted by torch's FlopCounterMode while each unit runs once on one observation
(matrix multiplications, convolutions, attention; elementwise work is not counted). Works on the
meta device too, so the paper-size model can be counted without allocating it.
theoretical speedup = full-step FLOPs / mean FLOPs per step over one cycle (max interval steps).
"""
from __future__ import annotations

import torch
from torch.utils.flop_counter import FlopCounterMode

from .inputs import Observation
from .policy import UniFSPolicy
from .schedule import due_groups


def unit_flops(policy: UniFSPolicy, obs: Observation) -> dict[str, int]:
    """FLOPs of every unit for one observation (no leading dims). Runs with autograd on: under
    no_grad FlopCounterMode's module tracker trips over parameters expanded without a graph."""
    state = obs.to(policy.device).flat()
    counts: dict[str, int] = {}
    for unit in policy.units:
        with FlopCounterMode(display=False) as counter:
            out = unit.fn(state)
        out = out if isinstance(out, dict) else {unit.name: out}
        state.update({k: v.detach() for k, v in out.items()})
        counts[unit.name] = counter.get_total_flops()
    return counts


def group_flops(policy: UniFSPolicy, counts: dict[str, int]) -> list[int]:
    per_group = [0] * policy.schedule.num_groups
    for unit in policy.units:
        per_group[unit.group] += counts[unit.name]
    return per_group


def step_flops(per_group: list[int], intervals: list[int]) -> list[int]:
    """FLOPs of each step of one cycle of the schedule."""
    return [sum(per_group[g] for g in due_groups(intervals, t)) for t in range(max(intervals))]


def theoretical_speedup(per_group: list[int], intervals: list[int]) -> float:
    steps = step_flops(per_group, intervals)
    return sum(per_group) / (sum(steps) / len(steps))


def example_observation(policy: UniFSPolicy, text: str = "lift the cube", cams: int = 2, size: int | None = None,
                        device: torch.device | str = "cpu") -> Observation:
    """A random single observation of the policy's input shape (for counting and benchmarks)."""
    size = size or policy.cfg.image_size
    ids = policy.tokenize([text])[0]
    images = torch.randint(0, 256, (cams, size, size, 3), dtype=torch.uint8)
    return Observation(images, torch.randn(policy.cfg.proprio_dim), ids).to(device)
