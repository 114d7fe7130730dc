"""eval.json's `refresh`: how often each group refreshed and why, and the FLOPs of the steps that ran.

Per group g, over every prediction step of every episode:
  - refresh_rate: the share of steps at which g ran; `why`: its refreshes by reason (every, start,
    schedule, drift, max, nested, random; unifs/model/refresh.py);
  - drift_share: the share of g's refreshes that its drift triggered;
  - comparisons: the steps at which g's refresh was decided by a drift comparison (or, in random mode,
    a draw); trigger_prob: the share of those that refreshed it (drift mode: what a random control sets
    as eval.refresh_probs[g] to refresh g about as often).
flops_per_step is the mean over steps of the FLOPs of the groups that ran (the per-group FLOPs are
counted once on an untrained copy, unifs.evaluate.provenance) plus the drift comparisons' own
(check_flops_per_step); speedup = the FLOPs of a full step over it.
"""
from __future__ import annotations

from unifs.config.schema import EvalConfig

TRIGGERS = ("drift", "random")  # the reasons a comparison or a draw gives


def group_summary(steps: list[dict], g: int) -> dict:
    ran = [s["why"][s["groups_ran"].index(g)] for s in steps if g in s["groups_ran"]]
    why = {reason: ran.count(reason) for reason in sorted(set(ran))}
    comparisons = sum(g in s["checked"] for s in steps)
    triggers = sum(why.get(reason, 0) for reason in TRIGGERS)
    return {
        "group": g, "refreshes": len(ran), "refresh_rate": len(ran) / len(steps) if steps else 0.0, "why": why,
        "drift_share": why.get("drift", 0) / len(ran) if ran else 0.0,
        "comparisons": comparisons, "trigger_prob": triggers / comparisons if comparisons else 0.0,
    }


def settings(ev: EvalConfig, intervals: list[int]) -> dict:
    """The knobs of the mode that ran (unifs/config/schema.py, EvalConfig)."""
    if ev.refresh == "fixed":
        return {"mode": "fixed", "intervals": list(intervals)}
    out = {"mode": ev.refresh, "max_intervals": list(ev.max_intervals)}
    if ev.refresh == "drift":
        return {**out, "drift_thresholds": list(ev.drift_thresholds)}
    return {**out, "refresh_probs": list(ev.refresh_probs), "refresh_seed": ev.refresh_seed}


def refresh_summary(steps: list[dict], group_flops: list[int], ev: EvalConfig, intervals: list[int]) -> dict:
    """`steps`: the episodes' step rows (unifs.evaluate.closed_loop.step_row); `group_flops`: per group."""
    n = len(steps)
    groups = [group_summary(steps, g) for g in range(len(group_flops))]
    ran = sum(sum(group_flops[g] for g in s["groups_ran"]) for s in steps)
    check = sum(s["check_flops"] for s in steps)
    slow = groups[1:]  # group 0 runs at every step
    slow_refreshes = sum(gs["refreshes"] for gs in slow)
    mean = (ran + check) / n if n else 0.0
    return {
        **settings(ev, intervals), "steps": n, "groups": groups,
        "drift_share": sum(gs["why"].get("drift", 0) for gs in slow) / slow_refreshes if slow_refreshes else 0.0,
        "flops_per_step": mean, "check_flops_per_step": check / n if n else 0.0,
        "full_step_flops": sum(group_flops), "speedup": sum(group_flops) / mean if mean else 0.0,
    }
