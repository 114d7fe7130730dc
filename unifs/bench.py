"""Latency of the cached inference engine against the full step, FFR overhead, train/infer exactness.

    python -m unifs.bench experiments/unifs.yaml --json bench.json [--steps N] [--warmup N]

Timing: after warm-up, the cached engine (inference schedule) runs whole cycles, and steps of the
full engine (every interval 1) are interleaved among them, so both see the same background load.
full_ms is the median full step; per cycle position the median over cycles is taken, and
mean/fastest/slowest_ms are the mean, min and max of those medians (step_ms keeps every raw step
time). The default is 128 steps (at least two cycles); --steps may ask for fewer (one cycle of the
paper-size model on CPU takes minutes). cpu_* repeat the statistics on process CPU time.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Sequence

import torch

from unifs.cli import run_main, spec_parser
from unifs.config import load_spec
from unifs.device import pick_device
from unifs.machine import processor
from unifs.model import InferenceEngine, Observation, build_policy
from unifs.model.flops import group_flops, step_flops, theoretical_speedup, unit_flops


def device_label(device: torch.device) -> str:
    if device.type == "cuda":
        return f"cuda: {torch.cuda.get_device_name(device)}"
    return f"cpu: {processor()}, {torch.get_num_threads()} torch threads"


def random_episode(policy, steps: int, cams: int, size: int, text: str, batch: int = 1) -> Observation:
    """Random uint8 images and proprio over `steps` positions: leading dims (batch, steps)."""
    ids = policy.tokenize([text])[0]
    images = torch.randint(0, 256, (batch, steps, cams, size, size, 3), dtype=torch.uint8)
    proprio = torch.randn(batch, steps, policy.cfg.proprio_dim)
    return Observation(images, proprio, ids.expand(batch, steps, -1).clone())


def time_cycles(full: InferenceEngine, cached: InferenceEngine, episode: Observation, cycle: int,
                cycles: int, warmup: int, full_steps: int) -> tuple[list[dict], list[dict]]:
    """Cached steps over whole cycles, with `full_steps` full steps per cycle interleaved among them
    (evenly), so that both see the same background load on a shared machine."""
    length = episode.leading_shape[1]
    for engine in (full, cached):
        engine.reset()
        for t in range(warmup):
            engine.step(episode[0, t % length])
    full.reset()
    cached.reset()
    every = max(1, cycle // full_steps)
    for t in range(cycles * cycle):
        if t % every == 0 and (t % cycle) // every < full_steps:
            full.step(episode[0, t % length])
        cached.step(episode[0, t % length])
    return full.history, cached.history


def train_step_ms(policy, batch: Observation, target: torch.Tensor, intervals: list[int], *,
                  sparse: bool) -> tuple[float, float]:
    """(wall ms, process CPU ms) of one forward + loss + backward."""
    start, cpu_start = time.perf_counter(), time.process_time()
    policy.zero_grad(set_to_none=True)
    loss, _ = policy.loss(batch, target, intervals, sparse=sparse)
    loss.backward()
    if target.device.type == "cuda":
        torch.cuda.synchronize(target.device)
    return (time.perf_counter() - start) * 1e3, (time.process_time() - cpu_start) * 1e3


def ffr_overhead(policy, spec, device, repeats: int) -> dict:
    """Train step (forward, loss, backward) with the training schedule's dense FFR over every
    interval 1 (the cost of FFR's bookkeeping), and sparse FFR (what training runs) over the same."""
    b, k = spec.train.trajectories_per_batch, spec.data.samples_per_traj
    batch = random_episode(policy, k, len(spec.task.cameras), spec.task.camera_size, "lift", b).to(device)
    target = torch.randn(b, k, policy.cfg.chunk_size, policy.cfg.action_dim, device=device)
    ones = [1] * policy.schedule.num_groups
    policy.train()
    for intervals in (ones, policy.intervals):  # warm-up
        train_step_ms(policy, batch, target, intervals, sparse=False)
    train_step_ms(policy, batch, target, policy.intervals, sparse=True)
    with_ffr, without, sparse = [], [], []
    for _ in range(repeats):
        with_ffr.append(train_step_ms(policy, batch, target, policy.intervals, sparse=False))
        without.append(train_step_ms(policy, batch, target, ones, sparse=False))
        sparse.append(train_step_ms(policy, batch, target, policy.intervals, sparse=True))
    policy.eval()
    policy.zero_grad(set_to_none=True)
    ratio = lambda runs, i: statistics.median(w[i] for w in runs) / statistics.median(w[i] for w in without)
    return {"ffr_overhead": ratio(with_ffr, 0), "ffr_overhead_cpu": ratio(with_ffr, 1),
            "sparse_ffr_ratio": ratio(sparse, 0), "train_ms_ffr": [w[0] for w in with_ffr],
            "train_ms_no_fsa": [w[0] for w in without], "train_ms_sparse_ffr": [w[0] for w in sparse],
            "train_batch": [b, k]}


@torch.no_grad()
def exactness(policy, episode: Observation) -> float:
    """Max |engine chunk - FFR training forward (last group)| over one temporal batch."""
    chunks = policy.forward_train(episode)[-1][0]
    engine = InferenceEngine(policy, policy.intervals)
    return max((engine.step(episode[0, t]) - chunks[t].cpu()).abs().max().item() for t in range(chunks.shape[0]))


def main(argv: Sequence[str] | None = None) -> int:
    parser = spec_parser("python -m unifs.bench", "Latency, speedup, FFR overhead and exactness of the UniFS engine")
    parser.add_argument("--json", default="bench.json", metavar="FILE", help="the JSON file to write (default: bench.json)")
    # --out names an output directory in every other command; the bench writes one file
    parser.add_argument("--out", help=argparse.SUPPRESS)
    parser.add_argument("--steps", type=int, default=0, help="timed cached steps, rounded up to whole cycles (default: at least 2 cycles and 128 steps)")
    parser.add_argument("--full-steps", type=int, default=0, help="timed full steps per cycle (default: one cycle's worth)")
    parser.add_argument("--warmup", type=int, default=-1, help="untimed steps per engine first (default: one cycle)")
    parser.add_argument("--train-repeats", type=int, default=10, help="train steps timed per variant for ffr_overhead")
    parser.add_argument("--skip-train", action="store_true", help="skip ffr_overhead (e.g. paper size on CPU)")
    parser.add_argument("--positions", type=int, default=0, help="temporal batch length for max_abs_diff (default: data.samples_per_traj)")
    parser.add_argument("--threads", type=int, default=0, help="torch CPU threads (default: torch's own choice)")
    args = parser.parse_intermixed_args(argv)
    if args.out is not None:
        parser.error(f"--out {args.out}: the bench writes one file, named with --json FILE (--out is an output directory "
                     "in the other commands)")
    spec = load_spec(args.experiment, args.overrides)
    if args.threads:
        torch.set_num_threads(args.threads)
    device = pick_device(spec.train.device)
    torch.manual_seed(spec.train.seed)
    policy = build_policy(spec).to(device).eval()
    intervals = spec.inference_intervals()
    cycle = max(intervals)
    cycles = -(-args.steps // cycle) if args.steps else max(2, -(-128 // cycle))
    warmup = cycle if args.warmup < 0 else args.warmup
    positions = args.positions or spec.data.samples_per_traj
    cams, size = len(spec.task.cameras), spec.task.camera_size
    episode = random_episode(policy, max(cycle, positions), cams, size, spec.task.instruction or "lift the cube")

    counts = unit_flops(policy, episode[0, 0])
    per_group = group_flops(policy, counts)
    full = InferenceEngine(policy, [1] * len(intervals))
    cached = InferenceEngine(policy, intervals)
    full_hist, hist = time_cycles(full, cached, episode, cycle, cycles, warmup, args.full_steps or cycle)
    full_steps, steps = [h["ms"] for h in full_hist], [h["ms"] for h in hist]
    medians = [statistics.median(steps[p::cycle]) for p in range(cycle)]
    full_ms, mean_ms = statistics.median(full_steps), statistics.fmean(medians)
    theory = theoretical_speedup(per_group, intervals)
    # the same statistics on process CPU time: robust to other processes taking the cores
    cpu_full = statistics.median([h["cpu_ms"] for h in full_hist])
    cpu_mean = statistics.fmean([statistics.median([h["cpu_ms"] for h in hist][p::cycle]) for p in range(cycle)])
    result = {
        "command": " ".join(["python -m unifs.bench", *(argv if argv is not None else sys.argv[1:])]),
        "experiment": args.experiment, "overrides": list(args.overrides), "device": device_label(device),
        "torch": torch.__version__, "threads": torch.get_num_threads(), "seed": spec.train.seed,
        "model": spec.model.name, "components": vars(spec.components), "intervals": intervals,
        "training_intervals": spec.training_intervals(), "image_size_in": size, "cameras": cams,
        "parameters": sum(p.numel() for p in policy.parameters()),
        "full_ms": full_ms, "mean_ms": mean_ms, "fastest_ms": min(medians), "slowest_ms": max(medians),
        "step_ms": steps, "step_ms_median_per_position": medians, "full_step_ms": full_steps,
        "groups_ran": [h["groups_ran"] for h in cached.history[:cycle]],
        "measured_speedup": full_ms / mean_ms, "theoretical_speedup": theory, "efficiency": full_ms / mean_ms / theory,
        "group_flops": per_group, "cycle_step_flops": step_flops(per_group, intervals),
        "cpu_full_ms": cpu_full, "cpu_mean_ms": cpu_mean, "cpu_measured_speedup": cpu_full / cpu_mean,
        "cpu_efficiency": cpu_full / cpu_mean / theory, "load_average": list(os.getloadavg()),
    }
    if not args.skip_train:
        result.update(ffr_overhead(policy, spec, device, args.train_repeats))
    result["max_abs_diff"] = exactness(policy, episode[:, :positions].to(device))
    result["exactness_positions"] = positions
    Path(args.json).write_text(json.dumps(result, indent=1))
    keys = ("full_ms", "mean_ms", "fastest_ms", "slowest_ms", "measured_speedup", "theoretical_speedup",
            "efficiency", "cpu_measured_speedup", "cpu_efficiency", "ffr_overhead", "ffr_overhead_cpu", "sparse_ffr_ratio",
            "max_abs_diff")
    print(json.dumps({k: result.get(k) for k in keys}, indent=1))
    return 0


if __name__ == "__main__":
    run_main(main)
