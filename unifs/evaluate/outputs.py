"""What an evaluation writes: eval.json, latency.csv, drift.npz, trace.npz, videos/."""
from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np

from unifs.atomic import atomic_write_bytes, atomic_write_text
from unifs.evaluate.closed_loop import ClosedLoopEpisode
from unifs.evaluate.latency import latency_summary, pattern_name


def write_latency_csv(path: Path, episodes: list[ClosedLoopEpisode]) -> None:
    """One row per prediction step: its latency, the groups that ran and why each did (in the same
    order: every, start, schedule, drift, max, nested, random; unifs/model/refresh.py), the drift each
    compared group read ("1=0.0123 2=0.0040"), the comparisons' FLOPs and the env steps that passed
    while it was computed (eval.delay; 0 when the world waits)."""
    lines = ["episode,step,ms,groups_ran,why,drift,check_flops,delay_steps"]
    for ep in episodes:
        lines += [f"{ep.index},{i},{s['ms']:.4f},{pattern_name(s['groups_ran'])},{'+'.join(s['why'])},"
                  f"{' '.join(f'{g}={v:.6g}' for g, v in sorted(s['drift'].items()))},{s['check_flops']},{s.get('delay', 0)}"
                  for i, s in enumerate(ep.steps)]
    atomic_write_text(path, "\n".join(lines) + "\n")


def npz_bytes(**arrays: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def write_drift(path: Path, episodes: list[ClosedLoopEpisode], num_groups: int) -> None:
    """drift (episodes, transitions, layers) padded with NaN: transition t is 1 - cos(h_t, h_{t+1});
    refresh_drift, the same shape: at a transition into a step where the layer's group ran, its drift
    against the layer's value at the group's previous run, else NaN; layer_groups (layers,) the group
    of each layer; groups_ran (episodes, steps, K) bool."""
    layers = next((ep.drift_layers for ep in episodes if ep.drift_layers), [])
    layer_groups = next((ep.drift_groups for ep in episodes if ep.drift_groups), [])
    max_t = max((len(ep.drift) for ep in episodes), default=0)
    max_s = max((len(ep.steps) for ep in episodes), default=0)
    drift = np.full((len(episodes), max_t, len(layers)), np.nan, dtype=np.float32)
    refresh = np.full_like(drift, np.nan)
    ran = np.zeros((len(episodes), max_s, num_groups), dtype=bool)
    for e, ep in enumerate(episodes):
        if ep.drift:
            drift[e, : len(ep.drift)] = np.asarray(ep.drift, dtype=np.float32)
        if ep.refresh_drift:
            refresh[e, : len(ep.refresh_drift)] = np.asarray(ep.refresh_drift, dtype=np.float32)
        for s, step in enumerate(ep.steps):
            ran[e, s, step["groups_ran"]] = True
    atomic_write_bytes(path, npz_bytes(
        drift=drift, layers=np.asarray(layers), transitions=np.asarray([len(ep.drift) for ep in episodes]),
        groups_ran=ran, success=np.asarray([ep.success for ep in episodes]),
        refresh_drift=refresh, layer_groups=np.asarray(layer_groups, dtype=np.int64),
    ))


def refresh_drift(ep: ClosedLoopEpisode, num_groups: int) -> np.ndarray:
    """(steps, K): the drift each group's refresh compared at each step (eval.refresh=drift), NaN where none."""
    out = np.full((len(ep.steps), num_groups), np.nan)
    for i, s in enumerate(ep.steps):
        for g, v in s["drift"].items():
            out[i, g] = v
    return out


def write_trace(path: Path, ep: ClosedLoopEpisode, cameras: list[str], num_groups: int,
                thresholds: list[float]) -> None:
    """Frames, executed chunks and groups of one episode, why each group ran and the drift its refresh
    compared against `thresholds` (eval.drift_thresholds; empty unless drift), for the Rerun drift viewer."""
    atomic_write_bytes(path, npz_bytes(
        frames=np.stack(ep.frames), chunks=np.stack(ep.chunks), cameras=np.asarray(cameras),
        ms=np.asarray([s["ms"] for s in ep.steps]),
        groups_ran=np.asarray([pattern_name(s["groups_ran"]) for s in ep.steps]),
        why=np.asarray(["+".join(s["why"]) for s in ep.steps]), refresh_drift=refresh_drift(ep, num_groups),
        refresh_thresholds=np.asarray(thresholds, dtype=np.float64).reshape(-1),
        drift=np.asarray(ep.drift, dtype=np.float32).reshape(len(ep.drift), len(ep.drift_layers)),
        layers=np.asarray(ep.drift_layers),
        success=np.asarray(ep.success), episode=np.asarray(ep.index),
    ))


def write_video(path: Path, ep: ClosedLoopEpisode) -> None:
    """The agentview frames at prediction steps (rendered anyway), success marked in the corner."""
    import cv2

    frames = [f[0] for f in ep.frames]
    h, w = frames[0].shape[:2]
    tmp = path.with_name(path.stem + ".tmp.mp4")  # cv2 picks the container from the extension
    writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), 5, (w, h))
    colour = (0, 200, 0) if ep.success else (0, 0, 220)
    for frame in frames:
        bgr = cv2.cvtColor(frame, cv2.COLOR_RGB2BGR)
        cv2.rectangle(bgr, (0, 0), (max(4, w // 10), max(4, h // 10)), colour, -1)
        writer.write(bgr)
    writer.release()
    tmp.replace(path)


def rate(successes: int, n: int) -> dict:
    """Success rate with its binomial standard error sqrt(p (1 - p) / n)."""
    p = successes / n if n else 0.0
    return {"success_rate": p, "se": math.sqrt(p * (1 - p) / n) if n else 0.0, "successes": successes, "episodes": n}


def per_task(episodes: list[ClosedLoopEpisode], tasks: list[str]) -> dict[str, dict]:
    """Success per task (± SE, n) in the suite's order (one entry for a single task); tasks without
    episodes are left out."""
    out = {}
    for name in tasks:
        wins = [bool(ep.success) for ep in episodes if ep.task == name]
        if wins:
            out[name] = rate(sum(wins), len(wins))
    return out


def task_mean(tasks: dict[str, dict]) -> tuple[float, float]:
    """The mean of the tasks' success rates (the paper's per-suite number) and its standard error."""
    if not tasks:
        return 0.0, 0.0
    k = len(tasks)
    return (sum(t["success_rate"] for t in tasks.values()) / k,
            math.sqrt(sum(t["se"] ** 2 for t in tasks.values())) / k)


def episode_row(ep: ClosedLoopEpisode, suite: bool, tasks: list[str], shared_scenes: bool) -> dict:
    row = {"episode": ep.index, "seed": ep.seed, "success": ep.success, "length": ep.length, "prediction_steps": len(ep.steps)}
    if suite:
        row["task"] = ep.task
    if ep.init_state is not None:
        row["init_state"] = ep.init_state
    if shared_scenes:
        row["achieved"] = None if ep.achieved is None else tasks[ep.achieved]
    if ep.milestones:
        row["milestones"] = ep.milestones
    return row


def share(hits: int, n: int) -> dict:
    """A phase's share of episodes with its binomial standard error."""
    p = hits / n if n else 0.0
    return {"rate": p, "se": (p * (1 - p) / n) ** 0.5 if n else 0.0, "hits": hits, "n": n}


def swap_phases(episodes: list[ClosedLoopEpisode]) -> dict:
    """Swap's phases (unifs.envs.swap_progress): (a) first cube placed, over all episodes; (b) the memory
    decision, the share of correct second picks among the episodes that made one (chance 50 %)."""
    picks = [ep.milestones["second_pick"] for ep in episodes if ep.milestones.get("second_pick")]
    return {
        "first_placed": share(sum(bool(ep.milestones["first_placed"]) for ep in episodes), len(episodes)),
        "memory_decision": share(picks.count("correct"), len(picks)),
    }


def stack_phases(episodes: list[ClosedLoopEpisode]) -> dict:
    """Stack's phases (unifs.envs.stack_progress): the red cube reached, grasped and lifted, over all
    episodes; stacked, among the episodes that lifted it."""
    n = len(episodes)
    lifted = [ep for ep in episodes if ep.milestones["lifted"]]
    return {
        "reached": share(sum(bool(ep.milestones["reached"]) for ep in episodes), n),
        "grasped": share(sum(bool(ep.milestones["grasped"]) for ep in episodes), n),
        "lifted": share(len(lifted), n),
        "stacked_after_lift": share(sum(bool(ep.success) for ep in lifted), len(lifted)),
    }


PHASES = {"swap": swap_phases, "stack": stack_phases}  # TaskInfo.phases -> its summary


def phase_summary(episodes: list[ClosedLoopEpisode], phases: str) -> dict | None:
    """eval.json's `phases` for a task that tracks them (TaskInfo.phases: Swap, Stack); None for others."""
    if not phases:
        return None
    return {**PHASES[phases](episodes), "success": share(sum(bool(ep.success) for ep in episodes), len(episodes))}


def eval_report(episodes: list[ClosedLoopEpisode], meta: dict, tasks: list[str], shared_scenes: bool = False,
                phases: str = "") -> dict:
    """eval.json: `meta`, then success over episodes and per task (± SE, n), their mean, the episodes,
    the latency and (Swap, Stack) the phases."""
    steps = [s for ep in episodes for s in ep.steps]
    n = len(episodes)
    per = per_task(episodes, tasks)
    mean, mean_se = task_mean(per)
    overall = rate(sum(bool(ep.success) for ep in episodes), n)
    return {
        **meta,
        "success_rate": overall["success_rate"],
        "success_rate_se": overall["se"],
        "mean_task_success_rate": mean,
        "mean_task_success_rate_se": mean_se,
        "episodes": n,
        "per_episode": [episode_row(ep, len(tasks) > 1, tasks, shared_scenes) for ep in episodes],
        "per_task": per,
        "latency_ms": latency_summary(steps),
        **({"phases": summary} if (summary := phase_summary(episodes, phases)) else {}),
    }


def write_eval_json(path: Path, report: dict) -> None:
    atomic_write_text(path, json.dumps(report, indent=2) + "\n")
