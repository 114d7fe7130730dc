"""Evaluate a trained run: the task's episodes (optionally in worker processes), then the result files.

One path for single tasks and suites: the task's protocol (unifs.envs.protocol) says which suite
task, seed and initial state each episode plays, which episodes share a process (a LIBERO suite
runs each task in a fresh one), the step budget and the simulator's versions. The weights come
from unifs.evaluate.weights (`eval.untrained`: random ones, a wiring check), the provenance
(git, versions, FLOPs) from unifs.evaluate.provenance.
"""
from __future__ import annotations

import time
from multiprocessing import get_context
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from unifs.config import Spec, training_hash
from unifs.device import pick_device
from unifs.envs import EpisodeSlot, protocol_of
from unifs.evaluate.closed_loop import ClosedLoopEpisode, run_episode
from unifs.evaluate.delay import delay_of_spec, delay_summary
from unifs.evaluate.outputs import eval_report, write_drift, write_eval_json, write_latency_csv, write_trace, write_video
from unifs.evaluate.provenance import provenance
from unifs.evaluate.refresh_report import refresh_summary
from unifs.evaluate.weights import load_trained, weights_info
from unifs.signals import sigterm_interrupts


def refresh_tag(spec: Spec) -> str:
    """A drift or random refresh's settings in a label, e.g. drift-t0.02-0.02-inf-inf-m2-8-32-128
    (group 0's entries, always 0 or 1, left out)."""
    ev = spec.eval
    values = ev.drift_thresholds if ev.refresh == "drift" else ev.refresh_probs
    tag = f"{ev.refresh}-{'t' if ev.refresh == 'drift' else 'p'}" + "-".join(f"{v:g}" for v in values[1:])
    tag += "-m" + "-".join(map(str, ev.max_intervals[1:])) if ev.max_intervals else ""
    return tag + (f"-s{ev.refresh_seed}" if ev.refresh == "random" and ev.refresh_seed else "")


def eval_label(spec: Spec) -> str:
    if spec.eval.label:
        return spec.eval.label
    if spec.eval.refresh != "fixed":
        schedule = refresh_tag(spec)
    elif spec.eval.intervals and spec.eval.schedule in ("", "custom"):
        schedule = "n" + "-".join(map(str, spec.eval.intervals))
    else:
        schedule = spec.eval.schedule or ("train" if spec.components.fsa else "full")
    weights = f"-{Path(spec.eval.weights).stem}" if spec.eval.weights else ""
    untrained = "-untrained" if spec.eval.untrained else ""
    return f"{schedule}-h{spec.eval.exec_horizon}{delay_tag(spec)}{weights}{untrained}"


def delay_tag(spec: Spec) -> str:
    """-dmeasured, -dmodel-12.3-5-5-5-5, or nothing for synchronous evaluation."""
    ev = spec.eval
    if ev.delay == "none":
        return ""
    return f"-d{ev.delay}" + "".join(f"-{ms:g}" for ms in ev.group_ms)


def evaluate_episodes(spec: Spec, run_dir: Path, slots: list[EpisodeSlot], threads: int = 0,
                      until_achieved: bool = False) -> list[ClosedLoopEpisode]:
    """The episodes of `slots` in this process: one env, one engine (worker entry point). Each episode
    plays its slot's task with that task's instruction, or with the slot's own when it has one."""
    from unifs.envs import make_env
    from unifs.model import InferenceEngine
    from unifs.model.refresh import refresh_of_spec

    if threads:
        torch.set_num_threads(threads)
    device = pick_device(spec.train.device)
    policy, normalizer = load_trained(spec, run_dir, device)
    engine = InferenceEngine(policy, spec.inference_intervals(), capture=spec.eval.capture,
                             refresh=refresh_of_spec(policy, spec))
    max_steps = protocol_of(spec.task).max_steps(spec.eval.max_steps)
    delay = delay_of_spec(spec)
    env = make_env(spec.task, slots[0].task)
    tokens: dict[str, torch.Tensor] = {}
    episodes = []
    try:
        for slot in slots:
            env.select(slot.task)
            text = env.instruction if slot.instruction is None else slot.instruction
            text_ids = tokens.setdefault(text, policy.tokenize([text])[0])
            make_obs = lambda obs, ids=text_ids: to_observation(obs, spec.task.cameras, ids)  # noqa: E731
            episodes.append(run_episode(env, engine, normalizer, make_obs, cameras=spec.task.cameras, slot=slot,
                                        max_steps=max_steps, exec_horizon=spec.eval.exec_horizon,
                                        keep_frames=slot.index == 0 or slot.index < spec.eval.videos,
                                        until_achieved=until_achieved, delay=delay))
        return episodes
    finally:
        env.close()


def to_observation(obs: dict, cameras: list[str], text_ids: torch.Tensor):
    """An env observation dict as the policy's single (no leading dims) Observation."""
    from unifs.model.inputs import Observation

    images = torch.from_numpy(np.stack([obs[c] for c in cameras]))
    return Observation(images, torch.from_numpy(obs["proprio"]), text_ids)


def run_all(spec: Spec, run_dir: Path, slots: list[EpisodeSlot] | None = None,
            until_achieved: bool = False) -> list[ClosedLoopEpisode]:
    """The protocol's eval.episodes episodes (or `slots`), in order. The protocol's shards run in this
    process when there is one and it needs no fresh process, else each in a fresh spawned process,
    up to eval.workers at a time (an episode is a function of its slot: the split changes nothing)."""
    protocol = protocol_of(spec.task)
    slots = protocol.episodes(spec.eval.episodes, spec.eval.seed) if slots is None else slots
    shards = protocol.shards(slots, spec.eval.workers)
    if len(shards) == 1 and not protocol.process_per_task:
        return evaluate_episodes(spec, run_dir, shards[0], 0, until_achieved)
    workers = max(1, min(spec.eval.workers, len(shards)))
    threads = max(1, torch.get_num_threads() // workers)
    parts = starmap_in_processes(evaluate_episodes, [(spec, run_dir, shard, threads, until_achieved) for shard in shards],
                                 workers)
    return sorted((ep for part in parts for ep in part), key=lambda ep: ep.index)


def starmap_in_processes(fn: Callable, arglists: list[tuple], workers: int) -> list:
    """fn(*args) for each args, each in a fresh spawned process (one env per process), up to `workers` at once.
    SIGTERM leaves the pool through KeyboardInterrupt, which terminates the workers: killed by Python's
    default handler instead, this process would leave them running on, orphaned."""
    with sigterm_interrupts(), get_context("spawn").Pool(workers, maxtasksperchild=1) as pool:
        return pool.starmap(fn, arglists, chunksize=1)


def schedule_name(spec: Spec) -> str:
    if not spec.components.fsa:
        return "none (FSA off)"
    if spec.eval.refresh != "fixed":
        return refresh_tag(spec)
    return spec.eval.schedule or ("custom" if spec.eval.intervals else spec.schedule.name)  # eval.intervals: no name


def evaluate(spec: Spec, run_dir: Path) -> Path:
    """Run spec.eval.episodes episodes and write RUN_DIR/eval/<label>/."""
    out = run_dir / "eval" / eval_label(spec)
    protocol = protocol_of(spec.task)
    weights = weights_info(spec, run_dir)
    start = time.perf_counter()
    episodes = run_all(spec, run_dir)
    seconds = time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)  # only now: a failed evaluation leaves no empty directory
    intervals = spec.inference_intervals()
    origin = provenance(spec, protocol, intervals)
    refresh = refresh_summary([s for ep in episodes for s in ep.steps], origin["group_flops"], spec.eval, intervals)
    if spec.eval.refresh != "fixed":  # no fixed cycle: the schedule is the maxima, the speedup the steps that ran
        intervals = list(spec.eval.max_intervals)
        origin["theoretical_speedup"] = refresh["speedup"]
    meta = {
        "label": out.name, "run_dir": str(run_dir), "training_hash": training_hash(spec), "task": spec.task.name,
        "schedule": {"name": schedule_name(spec), "intervals": intervals},
        "weights": weights, "untrained": spec.eval.untrained, "capture": spec.eval.capture,
        "eval_seconds": round(seconds, 1), "workers": spec.eval.workers,
        "exec_horizon": spec.eval.exec_horizon, "seed": spec.eval.seed, "max_steps": protocol.max_steps(spec.eval.max_steps),
        "components": {"fsa": spec.components.fsa, "lvi": spec.components.lvi, "mls": spec.components.mls,
                       "mls_weight": spec.components.mls_weight},
        **origin, "refresh": refresh, "protocol": protocol.summary(),
        "delay": delay_summary(delay_of_spec(spec), [s for ep in episodes for s in ep.steps]),
    }
    write_latency_csv(out / "latency.csv", episodes)
    write_drift(out / "drift.npz", episodes, len(intervals))
    write_trace(out / "trace.npz", episodes[0], spec.task.cameras, len(origin["group_flops"]), spec.eval.drift_thresholds)
    for ep in episodes[: spec.eval.videos]:
        (out / "videos").mkdir(exist_ok=True)
        write_video(out / "videos" / f"episode_{ep.index:03d}_{'success' if ep.success else 'failure'}.mp4", ep)
    tasks = [t.name for t in protocol.tasks]
    write_eval_json(out / "eval.json", eval_report(episodes, meta, tasks, protocol.shared_scenes, protocol.phases))
    return out
