"""The GPU bench run: UniFS and the baseline, in each dtype, eager and captured, into OUT_DIR.

    python -m unifs.gpu_bench OUT_DIR [--cpu-smoke] [--capture graphs,compile] [overrides...]

Order per model (random weights, seed `--seed`): build in fp32 on the device, count FLOPs, (UniFS)
max |engine − FFR| in fp32, the fp32 runs, (UniFS) the bf16-autocast training step, then the weights
cast to bf16 and the bf16 runs. One model is on the device at a time; peak memory is read per run.
"""
from __future__ import annotations

import argparse
import gc
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Sequence

import torch

from unifs.atomic import atomic_write_json, atomic_write_text
from unifs.cli import RunFailed
from unifs.config import load_spec
from unifs.model import InferenceEngine, UniFSPolicy, build_policy
from unifs.model.flops import example_observation, group_flops, theoretical_speedup, unit_flops

from .exactness import engine_vs_ffr, max_chunk_diff
from .machine import REPO, device_name, machine_facts, peak_memory_mib, reset_peak_memory, strict_fp32
from .report import PAPER, markdown, run_key, targets
from .timing import Frame, Protocol, random_frames, run_cycles, step_stats
from .training import train_step

STEP = ("uint8 images, proprio and the instruction string on the host -> tokenisation, host-to-device copies, "
        "the due groups' compute, the action chunk copied back to the host; device synchronised at both ends")
DTYPES = ("bf16", "fp32")
CAPTURED = ("compile", "graphs")
SPECS = {"unifs": "experiments/unifs.yaml", "baseline": "experiments/baseline.yaml"}


@dataclass(frozen=True)
class Settings:
    out: Path
    mode: str  # "gpu" | "cpu" | "cpu-smoke"
    device: torch.device
    model: str
    overrides: list[str]
    dtypes: list[str]
    captures: list[str]
    capture_on: list[str]  # "unifs-fp32", ...: the runs that also run captured
    protocol: Protocol
    train_repeats: int
    seed: int


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m unifs.gpu_bench", description=(
        "Latency of UniFS and the baseline (FSA off) at batch 1, eager and captured, on one device; writes "
        "OUT_DIR/gpu_bench.json and OUT_DIR/gpu_bench.md (docs/benchmarks.md, 'GPU bench: protocol')"))
    p.add_argument("out", metavar="OUT_DIR", help="directory for gpu_bench.json and gpu_bench.md (created)")
    p.add_argument("overrides", nargs="*", help="spec overrides for both models, e.g. schedule=ratio_32x")
    p.add_argument("--cpu-smoke", action="store_true", help="the CI check: micro model on the CPU, 1 timed cycle, "
                   "UniFS in fp32 also compiled (each default below can still be set)")
    p.add_argument("--model", help="model group (experiments/model/NAME.yaml); default paper, micro with --cpu-smoke")
    p.add_argument("--device", choices=("cuda", "cpu"), help="default cuda, cpu with --cpu-smoke")
    p.add_argument("--dtypes", default="bf16,fp32", help="comma list of bf16, fp32 (default both)")
    p.add_argument("--capture", help="comma list of compile, graphs, or none; default graphs on cuda, compile on cpu")
    p.add_argument("--capture-on", help="comma list of MODEL-DTYPE runs that also run captured (unifs-bf16, unifs-fp32, "
                   "baseline-bf16, baseline-fp32); default every model in every --dtypes, unifs-fp32 with --cpu-smoke")
    p.add_argument("--cycles", type=int, help="timed cycles per run (default 10, 1 with --cpu-smoke)")
    p.add_argument("--warmup-cycles", type=int, default=2, help="untimed cycles per run first, captures included (default 2)")
    p.add_argument("--full-per-cycle", type=int, default=4, help="full steps interleaved per timed cycle (default 4)")
    p.add_argument("--train-repeats", type=int, help="timed training steps after one warm-up (default 5, 1 with "
                   "--cpu-smoke; 0 = no training step)")
    p.add_argument("--seed", type=int, default=0, help="seed of the weights and the random frames (default 0)")
    return p


def comma_list(p: argparse.ArgumentParser, flag: str, value: str, valid: Sequence[str]) -> list[str]:
    items = [v for v in value.split(",") if v]
    bad = [v for v in items if v not in valid]
    if bad or not items:
        p.error(f"{flag}={value!r}: expected a comma list of {', '.join(valid)}")
    return items


def settings(argv: Sequence[str] | None) -> Settings:
    p = parser()
    args = p.parse_intermixed_args(argv)
    smoke = args.cpu_smoke
    device = torch.device(args.device or ("cpu" if smoke else "cuda"))
    if device.type == "cuda" and not torch.cuda.is_available():
        p.error(f"--device=cuda: torch {torch.__version__} sees no CUDA device; the CPU check is --cpu-smoke")
    dtypes = comma_list(p, "--dtypes", args.dtypes, DTYPES)
    capture = args.capture or ("compile" if device.type == "cpu" else "graphs")
    captures = [] if capture == "none" else comma_list(p, "--capture", capture, CAPTURED)
    if "graphs" in captures and device.type != "cuda":
        p.error(f"--capture={capture}: CUDA graphs need --device=cuda")
    pairs = [f"{model}-{dtype}" for model in SPECS for dtype in dtypes]
    capture_on = comma_list(p, "--capture-on", args.capture_on or ("unifs-fp32" if smoke else ",".join(pairs)), pairs)
    cycles = args.cycles if args.cycles is not None else (1 if smoke else 10)
    train_repeats = args.train_repeats if args.train_repeats is not None else (1 if smoke else 5)
    for flag, value, low in (("--cycles", cycles, 1), ("--warmup-cycles", args.warmup_cycles, 0),
                             ("--full-per-cycle", args.full_per_cycle, 0), ("--train-repeats", train_repeats, 0)):
        if value < low:
            p.error(f"{flag}={value}: must be >= {low}")
    return Settings(
        out=Path(args.out), mode="cpu-smoke" if smoke else ("gpu" if device.type == "cuda" else "cpu"), device=device,
        model=args.model or ("micro" if smoke else "paper"), overrides=list(args.overrides), dtypes=dtypes,
        captures=captures, capture_on=capture_on,
        protocol=Protocol(args.warmup_cycles, cycles, args.full_per_cycle), train_repeats=train_repeats, seed=args.seed,
    )


class Clock:
    def __init__(self):
        self.start = time.perf_counter()

    def log(self, message: str) -> None:
        print(f"[{time.perf_counter() - self.start:7.1f} s] {message}", file=sys.stderr, flush=True)


def build_on(spec, device: torch.device, seed: int):
    """The spec's policy with random weights, initialised on `device` directly (no host copy)."""
    torch.manual_seed(seed)
    with device:
        policy = build_policy(spec)
    return policy.eval()


def release(device: torch.device) -> None:
    gc.collect()
    reset_peak_memory(device)


@dataclass
class Subject:
    """One model under test and what all its runs share."""
    name: str  # unifs | baseline
    policy: UniFSPolicy
    intervals: list[int]  # inference intervals
    cycle: int  # steps per timed cycle
    frames: list[Frame]
    flops: dict


def measure(m: Subject, capture: str, s: Settings) -> tuple[dict, list]:
    """One run: the cached engine over the protocol, full steps interleaved; (statistics, last-cycle chunks)."""
    release(m.policy.device)
    if capture == "compile":
        torch._dynamo.reset()  # compiled patterns of earlier runs would count towards dynamo's recompile limit
    cached = InferenceEngine(m.policy, m.intervals, capture)
    every_step_full = all(n == 1 for n in m.intervals)
    full = None if every_step_full else InferenceEngine(m.policy, [1] * len(m.intervals), capture)
    raw = run_cycles(cached, full, m.frames, m.cycle, s.protocol)
    stats = step_stats(raw["step_ms"], raw["full_ms"], m.cycle)
    measured, theory = stats["full_ms"] / stats["mean_ms"], m.flops["theoretical_speedup"]
    return {
        "capture": capture, "dtype": str(next(m.policy.parameters()).dtype).removeprefix("torch."), **stats,
        "measured_speedup": measured, "theoretical_speedup": theory, "efficiency": measured / theory,
        "full_tflops": m.flops["full_step_flops"] / stats["full_ms"] / 1e9,
        "peak_memory_mib": peak_memory_mib(m.policy.device), "groups_ran": raw["groups_ran"],
    }, raw["chunks"]


def count_flops(policy: UniFSPolicy, intervals: list[int], cams: int) -> dict:
    per_group = group_flops(policy, unit_flops(policy, example_observation(policy, cams=cams, device=policy.device)))
    return {"group_flops": per_group, "full_step_flops": sum(per_group),
            "theoretical_speedup": theoretical_speedup(per_group, intervals)}


def run_dtype(m: Subject, dtype: str, s: Settings, clock: Clock, runs: dict) -> None:
    """The eager run of the policy as it is (fp32 or bf16), then each capture, compared with eager."""
    key = run_key(m.name, dtype, "none")
    runs[key], eager_chunks = measure(m, "none", s)
    log_run(clock, key, runs[key])
    for capture in s.captures if f"{m.name}-{dtype}" in s.capture_on else []:
        key = run_key(m.name, dtype, capture)
        try:
            runs[key], chunks = measure(m, capture, s)
        except Exception as err:  # recorded in the JSON and the table, logged, and main exits 1: never hidden
            runs[key] = {"capture": capture, "error": f"{type(err).__name__}: {err}"}
            clock.log(f"{key} FAILED: {runs[key]['error']}")
            continue
        runs[key]["max_abs_diff_vs_eager"] = max_chunk_diff(chunks, eager_chunks)
        log_run(clock, key, runs[key])


def log_run(clock: Clock, key: str, run: dict) -> None:
    diff = run.get("max_abs_diff_vs_eager")
    clock.log(f"{key}: full {run['full_ms']:.2f} ms, mean {run['mean_ms']:.2f} ms, efficiency {run['efficiency']:.2f}"
              + ("" if diff is None else f", max |captured − eager| {diff:.1e}"))


def subject(name: str, s: Settings, clock: Clock) -> tuple[Subject, object]:
    """The model `name` built on the device in fp32, its frames and FLOPs; (subject, spec)."""
    spec = load_spec(REPO / SPECS[name], [f"model={s.model}", *s.overrides])
    intervals, cams = spec.inference_intervals(), len(spec.task.cameras)
    cycle = max(intervals + spec.schedule.intervals)  # the baseline (every interval 1) times as many steps
    frames = random_frames(max(cycle, spec.data.samples_per_traj), cams, spec.model.image_size, spec.model.proprio_dim,
                           spec.task.instruction or "lift the cube", s.seed)
    clock.log(f"{name}: building model={s.model} on {s.device}")
    policy = build_on(spec, s.device, s.seed)
    return Subject(name, policy, intervals, cycle, frames, count_flops(policy, intervals, cams)), spec


def bench_model(name: str, s: Settings, clock: Clock, result: dict) -> None:
    m, spec = subject(name, s, clock)
    positions = spec.data.samples_per_traj
    result["models"][name] = {"spec": SPECS[name], "intervals": m.intervals, "components": vars(spec.components),
                              "parameters": sum(p.numel() for p in m.policy.parameters()), **m.flops}
    if name == "unifs":
        diff = engine_vs_ffr(m.policy, m.frames[:positions])
        result["exactness"] = {"positions": positions, "max_abs_diff_engine_ffr_fp32": diff}
        clock.log(f"unifs: max |engine − FFR| in fp32 = {diff:.2e}")
    if "fp32" in s.dtypes:
        run_dtype(m, "fp32", s, clock, result["runs"])
    if name == "unifs" and s.train_repeats:  # on the fp32 weights, before the bf16 cast
        result["train"] = train_step(m.policy, m.frames[:positions], warmup=1, repeats=s.train_repeats)
        clock.log(f"unifs: bf16-autocast training step {result['train']['step_ms']:.1f} ms")
    if "bf16" in s.dtypes:
        m.policy.to(torch.bfloat16)
        run_dtype(m, "bf16", s, clock, result["runs"])
    del m
    release(s.device)


def cycle_patterns(runs: dict) -> list[list[int]]:
    """Groups that ran at each position of UniFS's cycle (from its first eager run)."""
    first = next(r for k, r in runs.items() if k.startswith("unifs-") and r["capture"] == "none")
    return first["groups_ran"]


def new_result(s: Settings, facts: dict, argv: Sequence[str] | None) -> dict:
    return {
        "bench": "unifs.gpu_bench", "mode": s.mode, "started_utc": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "command": " ".join(["python -m unifs.gpu_bench", *(argv if argv is not None else sys.argv[1:])]),
        "device_name": device_name(facts), "machine": facts, "model": s.model, "overrides": s.overrides,
        "protocol": {"step": STEP, "warmup_cycles": s.protocol.warmup_cycles, "cycles": s.protocol.cycles,
                     "full_per_cycle": s.protocol.full_per_cycle, "batch": 1, "fp32": "TF32 off",
                     "weights": f"random, seed {s.seed}", "dtypes": s.dtypes, "captures": s.captures,
                     "capture_on": s.capture_on},
        "paper": PAPER, "models": {}, "runs": {}, "exactness": {}, "train": None, "complete": False,
    }


def finish(result: dict, s: Settings, clock: Clock) -> str:
    """Patterns, targets and wall time into `result`; the JSON and the Markdown written; the Markdown."""
    groups_ran = cycle_patterns(result["runs"])
    result.update(intervals=result["models"]["unifs"]["intervals"], groups_ran=groups_ran,
                  patterns=len({tuple(g) for g in groups_ran}), targets=targets(result["runs"], gpu=s.device.type == "cuda"),
                  wall_s=time.perf_counter() - clock.start, complete=True)
    atomic_write_json(s.out / "gpu_bench.json", result)
    text = markdown(result)
    atomic_write_text(s.out / "gpu_bench.md", text)
    clock.log(f"wrote {s.out / 'gpu_bench.json'} and {s.out / 'gpu_bench.md'}")
    return text


def main(argv: Sequence[str] | None = None) -> int:
    s = settings(argv)
    clock = Clock()
    strict_fp32()
    s.out.mkdir(parents=True, exist_ok=True)
    facts = machine_facts(s.device)
    clock.log(f"{device_name(facts)}; torch {facts['torch']}, transformers {facts['transformers']}")
    result = new_result(s, facts, argv)
    try:
        for name in SPECS:
            bench_model(name, s, clock, result)
    except BaseException as err:  # keep what was measured (a device's minutes are scarce), then stop as before
        result.update(error=f"{type(err).__name__}: {err}", wall_s=time.perf_counter() - clock.start)
        atomic_write_json(s.out / "gpu_bench.json", result)
        clock.log(f"stopped by {result['error']}; the runs measured so far are in {s.out / 'gpu_bench.json'}")
        raise
    print(finish(result, s, clock))
    failed = [k for k, r in result["runs"].items() if "error" in r]
    if failed:
        raise RunFailed(f"captured runs failed: {', '.join(failed)} (their errors are in gpu_bench.json)")
    return 0
