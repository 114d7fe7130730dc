"""Latency statistics of prediction steps, overall and per pattern of groups that ran."""
from __future__ import annotations

import numpy as np


def stats(ms: list[float]) -> dict[str, float]:
    a = np.asarray(ms, dtype=float)
    if a.size == 0:
        return {"count": 0}
    return {"count": int(a.size), "mean": float(a.mean()), "min": float(a.min()), "max": float(a.max()),
            "p50": float(np.percentile(a, 50)), "p95": float(np.percentile(a, 95))}


def pattern_name(groups_ran: list[int]) -> str:
    return "+".join(str(g) for g in sorted(groups_ran)) or "none"


def latency_summary(steps: list[dict]) -> dict:
    """`steps`: dicts with 'ms' and 'groups_ran'. The first step of each episode is a full step too."""
    by_pattern: dict[str, list[float]] = {}
    for s in steps:
        by_pattern.setdefault(pattern_name(s["groups_ran"]), []).append(s["ms"])
    return {**stats([s["ms"] for s in steps]), "by_pattern": {k: stats(v) for k, v in sorted(by_pattern.items())}}
