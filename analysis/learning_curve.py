"""python -m analysis.learning_curve RUN_DIR [RUN_DIR ...] [--label L ...] [--x minutes|steps] [--out DIR]

Success rate against training time: one point per evaluated weight file of a run (the snapshots
evaluated by `python -m unifs.evaluate.snapshots RUN_DIR`, and the final checkpoint), at the training
minutes stored with those weights; error bars are the binomial standard error over the episodes.
One line per run, evaluation setting (the eval label without its "-step_N" suffix) and episode count: a
final checkpoint evaluated on more episodes than its snapshots is a point of its own, not the end of the
snapshots' line. Writes
learning_curve.{png,pdf} and learning_curve.csv (default: into the first RUN_DIR's analysis/).
"""
from __future__ import annotations

import argparse
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from analysis.io import OUT_HELP, InputError, cli, eval_dirs, evaluate_cmd, load_json, out_dir
from analysis.style import announce, plt, write_figure_and_table

CSV_HEADER = ["run", "setting", "weights", "step", "train_minutes", "episodes", "successes", "success_rate", "success_se"]
STEP_SUFFIX = re.compile(r"-step_\d+$")


@dataclass(frozen=True)
class Point:
    run: str
    setting: str      # eval label without the weights suffix: same episodes and schedule
    weights: str
    step: int
    minutes: float
    episodes: int
    successes: int

    @property
    def rate(self) -> float:
        return self.successes / self.episodes

    @property
    def se(self) -> float:
        return math.sqrt(self.rate * (1 - self.rate) / self.episodes)


def point(run_dir: Path, d: Path) -> Point | None:
    """The point of one eval dir, or None when its weights carry no training time (older runs)."""
    meta = load_json(d / "eval.json", evaluate_cmd(d))
    w = meta.get("weights") or {}
    if w.get("train_seconds") is None or w.get("step") is None:
        return None
    episodes = meta["per_episode"]
    return Point(run_dir.name, STEP_SUFFIX.sub("", meta["label"]), w["file"], int(w["step"]), w["train_seconds"] / 60,
                 len(episodes), sum(bool(e["success"]) for e in episodes))


def points(run_dirs: Sequence[Path]) -> list[Point]:
    pts = [p for r in run_dirs for d in eval_dirs(r, needs="eval.json") if (p := point(r, d))]
    if not pts:
        raise InputError(f"no evaluation in {', '.join(map(str, run_dirs))} records its training time; evaluate the "
                         "snapshots of a run trained with train.snapshot_every=N: python -m unifs.evaluate.snapshots RUN_DIR")
    # the final checkpoint and the last snapshot are the same weights: on the same episodes, keep the checkpoint's
    unique = {(p.run, p.setting, p.episodes, p.step): p for p in sorted(pts, key=lambda p: p.weights == "checkpoint.pt")}
    return sorted(unique.values(), key=lambda p: (p.run, p.setting, p.episodes, p.step))


def only_settings(pts: list[Point], labels: Sequence[str]) -> list[Point]:
    """The points of the evaluations labelled `labels` (a label without its -step_N suffix)."""
    if not labels:
        return pts
    kept = [p for p in pts if p.setting in labels]
    if not kept:
        found = ", ".join(sorted({p.setting for p in pts}))
        raise InputError(f"--label {' --label '.join(labels)}: no evaluation has that label; the runs have: {found}")
    return kept


X_AXES = {"minutes": ("training time (minutes)", lambda p: p.minutes), "steps": ("training step", lambda p: p.step)}


def episodes_text(pts: list[Point]) -> str:
    counts = sorted({p.episodes for p in pts})
    return f"{counts[0]} episodes per point" if len(counts) == 1 else f"{counts[0]} – {counts[-1]} episodes per point"


def figure(pts: list[Point], x: str = "minutes") -> plt.Figure:
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    xlabel, x_of = X_AXES[x]
    lines = sorted({(p.run, p.setting, p.episodes) for p in pts})
    for run, setting, n in lines:
        mine = [p for p in pts if (p.run, p.setting, p.episodes) == (run, setting, n)]
        ax.errorbar([x_of(p) for p in mine], [100 * p.rate for p in mine], yerr=[100 * p.se for p in mine],
                    marker="o", ms=4, lw=1.4, capsize=3, label=f"{run} ({setting}, n={n})")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(-3, 103)
    ax.set_title(f"Learning curve, {episodes_text(pts)}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def csv_rows(pts: list[Point]) -> list[list[object]]:
    return [[p.run, p.setting, p.weights, p.step, f"{p.minutes:.2f}", p.episodes, p.successes, f"{p.rate:.4g}",
             f"{p.se:.4g}"] for p in pts]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m analysis.learning_curve", description=__doc__.split("\n\n")[1])
    parser.add_argument("runs", nargs="+", metavar="RUN_DIR")
    parser.add_argument("--label", action="append", default=[], metavar="LABEL",
                        help="the evaluations RUN_DIR/eval/LABEL/ and LABEL-step_N/ of its snapshots; repeat for several "
                             "(default: every label)")
    parser.add_argument("--x", choices=sorted(X_AXES), default="minutes",
                        help="x axis: the training minutes stored with the weights (default), or the training step, "
                             "for runs whose minutes were measured beside other jobs")
    parser.add_argument("--out", metavar="DIR", help=OUT_HELP.format("the first RUN_DIR"))
    args = parser.parse_args(argv)
    run_dirs = [Path(r) for r in args.runs]
    pts = only_settings(points(run_dirs), args.label)
    out = out_dir(args.out, run_dirs[0])
    announce(write_figure_and_table(figure(pts, args.x), out, "learning_curve", "learning_curve.csv", CSV_HEADER, csv_rows(pts)))
    return 0


if __name__ == "__main__":
    cli(main)
