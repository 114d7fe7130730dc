"""python -m analysis.timing EVAL_DIR [--episode E ...] [--steps N] [--label L] [--out DIR]

Per-step latency over prediction steps (paper, timing analysis figure): one bar per prediction step,
coloured by which layer groups ran; horizontal lines mark the fastest pattern, the mean over the
plotted steps and the slowest pattern (fastest/slowest = the mean latency of the quickest/slowest
groups-ran pattern, so one noisy step does not set them). Reads latency.csv (and eval.json for the
title). Writes timing.{png,pdf} and timing.csv (latency per pattern over the plotted steps).
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Sequence

import numpy as np

from analysis.io import EPISODE_HELP, LABEL_HELP, OUT_HELP, InputError, Latency, cli, display_name, eval_dirs, eval_meta, \
    load_latency, out_dir
from analysis.style import announce, plt, write_figure_and_table

CSV_HEADER = ["pattern", "groups", "count", "mean_ms", "min_ms", "max_ms"]


def n_groups(pattern: str) -> int:
    return 0 if pattern in ("", "none") else pattern.count("+") + 1


def pattern_order(patterns: Sequence[str]) -> list[str]:
    """Distinct patterns, fewest groups first."""
    return sorted(set(patterns), key=lambda p: (n_groups(p), p))


def select(lat: Latency, episodes: Sequence[int] | None, steps: int | None) -> dict[int, np.ndarray]:
    """episode -> indices of its rows (in step order), first `steps` of them."""
    if steps is not None and steps < 1:
        raise InputError(f"--steps must be at least 1, not {steps}")
    available = list(dict.fromkeys(lat.episode.tolist()))
    chosen = list(episodes) if episodes else available[:1]
    missing = [e for e in chosen if e not in available]
    if missing:
        raise InputError(f"latency.csv has no episode {missing[0]} (it has {available[0]}..{available[-1]})")
    out = {}
    for e in chosen:
        idx = np.flatnonzero(lat.episode == e)
        out[e] = idx[np.argsort(lat.step[idx], kind="stable")][:steps]
    return out


def pattern_stats(ms: np.ndarray, patterns: Sequence[str]) -> dict[str, dict[str, float]]:
    pats = np.asarray(patterns)
    return {p: {"count": int((pats == p).sum()), "mean": float(ms[pats == p].mean()),
                "min": float(ms[pats == p].min()), "max": float(ms[pats == p].max())}
            for p in pattern_order(patterns)}


def marks(stats: dict[str, dict[str, float]], ms: np.ndarray) -> list[tuple[str, float, str]]:
    """(label, value, line style) for the fastest pattern, the mean and the slowest pattern."""
    fast = min(stats, key=lambda p: stats[p]["mean"])
    slow = max(stats, key=lambda p: stats[p]["mean"])
    return [(f"fastest ({fast}): {stats[fast]['mean']:.1f} ms", stats[fast]["mean"], ":"),
            (f"mean: {float(ms.mean()):.1f} ms", float(ms.mean()), "--"),
            (f"slowest ({slow}): {stats[slow]['mean']:.1f} ms", stats[slow]["mean"], "-.")]


def figure(lat: Latency, chosen: dict[int, np.ndarray], title: str) -> plt.Figure:
    rows = np.concatenate(list(chosen.values()))
    ms, pats = lat.ms[rows], [lat.pattern[i] for i in rows]
    order = pattern_order(pats)
    cmap = plt.get_cmap("viridis")
    color = {p: cmap(i / max(len(order) - 1, 1)) for i, p in enumerate(order)}
    n = len(chosen)
    width = min(16.0, 6.5 + 0.1 * max(len(v) for v in chosen.values()))
    fig, axes = plt.subplots(n, 1, figsize=(width, 2.6 * n + 0.8), squeeze=False, sharey=True)
    for ax, (ep, idx) in zip(axes[:, 0], chosen.items()):
        for p in order:
            sel = [i for i in idx if lat.pattern[i] == p]
            ax.bar(lat.step[sel], lat.ms[sel], width=0.8, color=color[p], label=f"groups {p}")
        for label, value, ls in marks(pattern_stats(ms, pats), ms):
            ax.axhline(value, color="black", ls=ls, lw=1, label=label)
        ax.set_ylabel("latency (ms)")
        ax.set_title(f"episode {ep}", fontsize=9, loc="left")
    axes[-1, 0].set_xlabel("prediction step t")
    axes[0, 0].legend(fontsize=7, ncol=1, loc="upper left", bbox_to_anchor=(1.01, 1.0), title="groups ran")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def csv_rows(lat: Latency, chosen: dict[int, np.ndarray]) -> list[list[object]]:
    rows = np.concatenate(list(chosen.values()))
    ms, pats = lat.ms[rows], [lat.pattern[i] for i in rows]
    out = [[p, n_groups(p), s["count"], f"{s['mean']:.4f}", f"{s['min']:.4f}", f"{s['max']:.4f}"]
           for p, s in pattern_stats(ms, pats).items()]
    return out + [["all", "", ms.size, f"{ms.mean():.4f}", f"{ms.min():.4f}", f"{ms.max():.4f}"]]


def one_eval_dir(path: Path, label: list[str] | None) -> Path:
    if label and len(label) > 1:
        raise InputError(f"--label {' --label '.join(label)}: timing draws one evaluation; give one --label")
    dirs = eval_dirs(path, label, needs="latency.csv")
    if len(dirs) > 1:
        raise InputError(f"{path} holds {len(dirs)} evaluations ({', '.join(d.name for d in dirs)}); "
                         "pass one eval directory or --label")
    return dirs[0]


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m analysis.timing", description=__doc__.split("\n\n")[1])
    p.add_argument("input", metavar="EVAL_DIR", help="RUN_DIR/eval/<label>/ (or a run dir with one evaluation)")
    p.add_argument("--episode", type=int, action="append", metavar="E", help=EPISODE_HELP)
    p.add_argument("--steps", type=int, help="plot only the first N prediction steps of each episode")
    p.add_argument("--label", action="append", metavar="LABEL", help=LABEL_HELP + ", when EVAL_DIR is a run directory")
    p.add_argument("--out", metavar="DIR", help=OUT_HELP.format("EVAL_DIR"))
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    d = one_eval_dir(Path(args.input), args.label)
    lat = load_latency(d)
    chosen = select(lat, args.episode, args.steps)
    meta = eval_meta(d)
    title = f"Per-step latency: {display_name(d, meta)}" + (f", {meta['task']}" if meta.get("task") else "")
    out = out_dir(args.out, Path(args.input))
    announce(write_figure_and_table(figure(lat, chosen, title), out, "timing", "timing.csv", CSV_HEADER, csv_rows(lat, chosen)))
    return 0


if __name__ == "__main__":
    cli(main)
