"""python -m analysis.freq_ratio SWEEP_OUT_DIR [--out DIR]

The frequency-ratio study (paper, ablation on sampling frequency configurations): success rate and
mean latency against the max/min interval ratio of the schedule, on a log2 axis (ticks 1, 2, 4, ...,
128 and 24), one line per task; mean ± standard error over the results that share a task and ratio
(training seeds, or several schedules of one ratio). All results must share their components (FSA,
LVI, MLS): the curve is one method at several schedules. Reads results.csv; writes freq_ratio.{png,pdf}
and freq_ratio.csv.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from matplotlib.ticker import FixedLocator, NullLocator

from analysis.seed_stats import Estimate, estimate, first_seen
from analysis.io import InputError, Result, cli, weighs_mls
from analysis.style import plt, sweep_figure_main

BASE_TICKS = [1, 2, 4, 8, 16, 24, 32, 64, 128]
CSV_HEADER = ["task", "ratio", "results", "episodes", "success_rate", "success_se", "latency_mean_ms",
              "latency_se_ms", "theoretical_speedup", "schedules"]


@dataclass
class Point:
    task: str
    ratio: int
    results: list[Result]
    success: Estimate            # success rate in [0, 1]
    latency: Estimate | None     # ms


def points(results: list[Result]) -> list[Point]:
    """One point per (task, ratio), tasks in first-seen order, ratios ascending."""
    bad = [r for r in results if r.ratio < 1]
    if bad:
        raise InputError(f"results.csv row {bad[0].row!r} ({bad[0].schedule}) has ratio {bad[0].ratio}; "
                         "a ratio is max/min interval, at least 1")
    methods = first_seen([components(r) for r in results])
    if len(methods) > 1:  # averaging them at one ratio would mix methods, not schedules or seeds
        examples = ", ".join(f"{next(r.row for r in results if components(r) == m)!r} ({m})" for m in methods)
        raise InputError(f"results.csv rows differ in components: {examples}; the frequency-ratio curve is one "
                         "method evaluated at several schedules (the ablation's rows: analysis.ablation_table)")
    out = []
    for task in first_seen([r.task for r in results]):
        mine = [r for r in results if r.task == task]
        for ratio in sorted({r.ratio for r in mine}):
            group = [r for r in mine if r.ratio == ratio]
            out.append(Point(task, ratio, group, estimate([r.success_rate for r in group]),
                             estimate([r.latency_mean_ms for r in group])))
    return out


def components(r: Result) -> str:
    marks = " ".join(f"{name}={'on' if on else 'off'}" for name, on in (("fsa", r.fsa), ("lvi", r.lvi), ("mls", r.mls)))
    return marks + (f" mls_weight={r.mls_weight:g}" if weighs_mls(r.mls, r.mls_weight) else "")


def ticks(ratios: Sequence[int]) -> list[int]:
    lo, hi = min(ratios), max(ratios)
    return sorted({t for t in BASE_TICKS if lo <= t <= hi} | set(ratios))


def err(e: Estimate | None, scale: float = 1.0) -> float:
    return 0.0 if e is None or e.se is None else e.se * scale


def draw(ax: plt.Axes, pts: list[Point], attr: str, scale: float, color, label: str) -> None:
    xs = [p.ratio for p in pts]
    ests = [getattr(p, attr) for p in pts]
    ys = [np.nan if e is None else e.mean * scale for e in ests]
    ax.errorbar(xs, ys, yerr=[err(e, scale) for e in ests], marker="o", ms=4, lw=1.4, capsize=3,
                color=color, label=label)


def figure(pts: list[Point]) -> plt.Figure:
    tasks = first_seen([p.task for p in pts])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.0, 5.6), sharex=True)
    colors = plt.get_cmap("tab10")
    for i, task in enumerate(tasks):
        mine = [p for p in pts if p.task == task]
        draw(top, mine, "success", 100.0, colors(i % 10), task)
        draw(bottom, mine, "latency", 1.0, colors(i % 10), task)
    top.set_ylabel("success rate (%)")
    bottom.set_ylabel("mean latency (ms)")
    bottom.set_xscale("log", base=2)
    tick = ticks([p.ratio for p in pts])
    bottom.xaxis.set_major_locator(FixedLocator(tick))
    bottom.xaxis.set_minor_locator(NullLocator())
    bottom.set_xticklabels([f"{t}×" for t in tick])
    bottom.set_xlabel("max / min update interval ratio")
    if len(tasks) > 1:
        top.legend(fontsize=8)
    top.set_title("Frequency-ratio ablation" + (f" ({tasks[0]})" if len(tasks) == 1 else ""))
    fig.tight_layout()
    return fig


def csv_rows(pts: list[Point]) -> list[list[object]]:
    rows = []
    for p in pts:
        lat = p.latency
        rows.append([p.task, p.ratio, len(p.results), sum(r.episodes for r in p.results), f"{p.success.mean:.6g}",
                     "" if p.success.se is None else f"{p.success.se:.6g}",
                     "" if lat is None else f"{lat.mean:.6g}", "" if lat is None or lat.se is None else f"{lat.se:.6g}",
                     f"{np.nanmean([r.theoretical_speedup for r in p.results]):.6g}",
                     " ".join(first_seen([f"{r.schedule}[{r.intervals}]" for r in p.results]))])
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    return sweep_figure_main("python -m analysis.freq_ratio", __doc__, argv, "freq_ratio", CSV_HEADER, points, figure, csv_rows)


if __name__ == "__main__":
    cli(main)
