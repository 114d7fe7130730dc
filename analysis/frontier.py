"""python -m analysis.frontier SWEEP_OUT_DIR [--out DIR]

Drift-triggered refresh against the fixed schedules (sweeps/adaptive.yaml): the success rate (± its
binomial standard error) of every setting against its cost, given two ways: the mean FLOPs per step of
the groups that actually ran, with the drift comparisons' (machine-independent; eval.json's
refresh.flops_per_step), and the measured mean latency per step (meaningful with 1 worker and nothing
else running). Fixed schedules are dots with their Pareto front drawn as a line (each front point has a
higher success than every cheaper fixed schedule); drift-triggered settings and the random controls are
separate curves, one per set of maxima (eval.max_intervals). Reads results.csv, and each drift row's
eval.json for its per-group trigger probabilities; writes frontier.{png,pdf} and frontier.csv.

frontier.csv has one row per setting. front_success_flops / front_success_latency: the best success of a
fixed schedule at no more cost (blank: none is that cheap). flops_saving: 1 - this setting's FLOPs over
those of the cheapest fixed schedule whose success is at least this setting's minus its SE (blank: none
is). matched_random_probs: for a drift row, the eval.refresh_probs of the random control that refreshes
each group as often per comparison as this setting did (its eval.json's refresh.groups[g].trigger_prob).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from analysis.io import InputError, Result, cli, load_json
from analysis.seed_stats import first_seen
from analysis.style import plt, sweep_figure_main

MODES = ("fixed", "drift", "random")
CSV_HEADER = ["label", "refresh", "task", "intervals", "episodes", "success_rate", "success_se", "flops_per_step",
              "latency_mean_ms", "drift_share", "on_fixed_front_flops", "on_fixed_front_latency",
              "front_success_flops", "front_success_latency", "flops_saving", "matched_random_probs"]


@dataclass
class Point:
    result: Result
    mode: str
    success: float
    se: float
    flops: float
    latency: float  # NaN where not measured
    probs: list[float] | None = None  # a drift row's matched random control

    @property
    def cost(self) -> dict[str, float]:
        return {"flops": self.flops, "latency": self.latency}


def binomial_se(p: float, n: int) -> float:
    return math.sqrt(p * (1 - p) / n) if n else 0.0


def trigger_probs(r: Result) -> list[float] | None:
    """A drift row's per-group trigger probabilities (group 0: 1), from its eval.json; None without one."""
    path = Path(r.eval_dir) / "eval.json"
    if not path.is_file():
        return None
    groups = load_json(path, f"`python -m unifs.evaluate` (eval.label={path.parent.name})").get("refresh", {}).get("groups")
    return [1.0] + [round(g["trigger_prob"], 4) for g in groups[1:]] if groups else None


def point(r: Result) -> Point:
    if r.refresh not in MODES or r.flops_per_step is None:
        raise InputError(f"results.csv row {r.label!r} has no refresh mode or flops_per_step (refresh={r.refresh!r}); "
                         "it was evaluated before eval.refresh existed: rerun the sweep to re-evaluate it")
    return Point(r, r.refresh, r.success_rate, binomial_se(r.success_rate, r.episodes), r.flops_per_step,
                 r.latency_mean_ms, trigger_probs(r) if r.refresh == "drift" else None)


def points(results: list[Result]) -> list[Point]:
    tasks = first_seen([r.task for r in results])
    if len(tasks) > 1:
        raise InputError(f"results.csv holds several tasks ({', '.join(tasks)}); the frontier compares settings on "
                         "one task: one sweep per task")
    return [point(r) for r in results]


def front(pts: list[Point], axis: str) -> list[Point]:
    """The fixed schedules that beat every cheaper fixed schedule, cheapest first."""
    best, out = -1.0, []
    for p in sorted((p for p in pts if p.mode == "fixed" and not math.isnan(p.cost[axis])),
                    key=lambda p: (p.cost[axis], -p.success)):
        if p.success > best:
            best = p.success
            out.append(p)
    return out


def front_success(fixed_front: list[Point], cost: float, axis: str) -> float | None:
    """The best fixed success at no more than `cost`."""
    cheaper = [p.success for p in fixed_front if p.cost[axis] <= cost]
    return max(cheaper) if cheaper else None


def flops_saving(pts: list[Point], p: Point) -> float | None:
    """1 - p's FLOPs / the cheapest fixed schedule with success >= p's minus its SE."""
    matching = [q.flops for q in pts if q.mode == "fixed" and q.success >= p.success - p.se]
    return 1 - p.flops / min(matching) if matching else None


def text(v: float | None) -> str:
    return "" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.10g}"


def csv_rows(pts: list[Point]) -> list[list[object]]:
    fronts = {axis: front(pts, axis) for axis in ("flops", "latency")}
    rows = []
    for p in sorted(pts, key=lambda p: (MODES.index(p.mode), p.flops)):
        r = p.result
        rows.append([r.label, p.mode, r.task, r.intervals, r.episodes, text(p.success), text(p.se), text(p.flops),
                     text(p.latency), text(r.drift_share), str(p in fronts["flops"]).lower(),
                     str(p in fronts["latency"]).lower(), text(front_success(fronts["flops"], p.flops, "flops")),
                     text(front_success(fronts["latency"], p.latency, "latency")), text(flops_saving(pts, p)),
                     "" if p.probs is None else "[" + ",".join(f"{v:g}" for v in p.probs) + "]"])
    return rows


def draw(ax: plt.Axes, pts: list[Point], axis: str) -> None:
    def errorbar(sel: list[Point], **style) -> None:
        sel = sorted((p for p in sel if not math.isnan(p.cost[axis])), key=lambda p: p.cost[axis])
        if sel:
            ax.errorbar([p.cost[axis] for p in sel], [100 * p.success for p in sel], yerr=[100 * p.se for p in sel],
                        capsize=2, ms=4, **style)

    errorbar([p for p in pts if p.mode == "fixed"], fmt="o", color="0.6", alpha=0.6, label="fixed schedules")
    errorbar(front(pts, axis), fmt="-", color="0.2", lw=1.4, label="fixed Pareto front")
    colors = {"drift": plt.get_cmap("tab10")(3), "random": plt.get_cmap("tab10")(0)}
    for mode, marker in (("drift", "s"), ("random", "^")):
        for i, maxima in enumerate(first_seen([p.result.intervals for p in pts if p.mode == mode])):
            mine = [p for p in pts if p.mode == mode and p.result.intervals == maxima]
            errorbar(mine, fmt=marker + ("-" if i == 0 else "--"), color=colors[mode], lw=1.2,
                     label=f"{mode} (max {maxima})")


def figure(pts: list[Point]) -> plt.Figure:
    fig, (left, right) = plt.subplots(1, 2, figsize=(10.0, 4.2), sharey=True)
    draw(left, pts, "flops")
    left.set_xscale("log")
    left.set_xlabel("FLOPs per step (groups that ran + drift checks)")
    left.set_ylabel("success rate (%)")
    draw(right, pts, "latency")
    right.set_xlabel("mean latency per step (ms)")
    left.legend(fontsize=7)
    fig.suptitle(f"Refresh settings against the fixed-schedule front ({pts[0].result.task})")
    fig.tight_layout()
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    return sweep_figure_main("python -m analysis.frontier", __doc__, argv, "frontier", CSV_HEADER, points, figure, csv_rows)


if __name__ == "__main__":
    cli(main)
