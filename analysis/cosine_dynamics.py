"""python -m analysis.cosine_dynamics RUN_OR_EVAL_DIR [--compare OTHER_DIR] [--label L ...] [--episode E ...]
                                      [--out DIR] [--rerun] [--spawn | --serve]

Layer-wise temporal dynamics (paper Fig. 2 and the appendix figure): 1 - cos(h_t, h_{t+1}) per hidden
state, as curves over one episode coloured shallow (blue) -> deep (red), and as per-layer box plots
over every transition of every episode. Reads drift.npz (and eval.json for titles, trace.npz for
--rerun) from each evaluation directory. Writes cosine_dynamics.{png,pdf}, drift_stats.csv and, with
--rerun, drift.rrd (see analysis.drift_rerun).
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.cm import ScalarMappable

from analysis.io import EPISODE_HELP, LABEL_HELP, OUT_HELP, Drift, InputError, cli, component_count, display_name, \
    eval_dirs, eval_meta, load_drift, load_trace, out_dir
from analysis.style import DEPTH_CMAP, announce, depth_colors, depth_norm, plt, write_figure_and_table

MAX_LABELS = 16
STATS_HEADER = ["source", "eval_dir", "layer", "depth", "n", "median", "q1", "q3", "iqr", "mean"]


@dataclass
class Source:
    path: Path
    name: str
    drift: Drift
    order: int


def layer_values(d: Drift) -> list[np.ndarray]:
    """Every finite drift value of each layer, over all episodes and transitions."""
    flat = d.drift.reshape(-1, d.drift.shape[2])
    return [col[np.isfinite(col)] for col in flat.T]


def layer_stats(d: Drift) -> list[dict]:
    """Per layer in depth order: n, median, q1, q3 (linear percentiles), iqr, mean."""
    rows = []
    for depth, (layer, v) in enumerate(zip(d.layers, layer_values(d))):
        if v.size == 0:
            q = dict(median=np.nan, q1=np.nan, q3=np.nan, iqr=np.nan, mean=np.nan)
        else:
            q1, med, q3 = np.percentile(v, [25, 50, 75])
            q = dict(median=float(med), q1=float(q1), q3=float(q3), iqr=float(q3 - q1), mean=float(v.mean()))
        rows.append({"layer": layer, "depth": depth, "n": int(v.size), **q})
    return rows


def episode_curves(d: Drift, episode: int) -> np.ndarray:
    """(transitions, layers) drift of one episode, padding removed."""
    if not 0 <= episode < d.drift.shape[0]:
        raise InputError(f"--episode {episode} is out of range: the evaluation has {d.drift.shape[0]} episode(s)")
    n = int(d.transitions[episode])
    if n == 0:
        raise InputError(f"episode {episode} has no transitions (one prediction step); pick another --episode")
    return d.drift[episode, :n]


def plot_curves(ax: plt.Axes, curves: np.ndarray) -> None:
    colors = depth_colors(curves.shape[1])
    t = np.arange(curves.shape[0])
    for layer in range(curves.shape[1]):
        ax.plot(t, curves[:, layer], color=colors[layer], lw=1.1, alpha=0.9)
    ax.set_xlabel("time step t")
    ax.set_ylabel(r"$1-\cos(h_t, h_{t+1})$")


def depth_colorbar(fig: plt.Figure, ax: plt.Axes, layers: list[str]) -> None:
    sm = ScalarMappable(norm=depth_norm(len(layers)), cmap=DEPTH_CMAP)
    step = -(-len(layers) // 9)
    ticks = list(range(0, len(layers), step))
    bar = fig.colorbar(sm, ax=ax, ticks=ticks, pad=0.02)
    bar.ax.set_yticklabels([layers[i] for i in ticks], fontsize=7)
    bar.set_label("layer depth (shallow → deep)")


def plot_boxes(ax: plt.Axes, d: Drift) -> None:
    values = layer_values(d)
    colors = depth_colors(len(values))
    box = ax.boxplot(values, positions=range(len(values)), widths=0.6, patch_artist=True,
                     medianprops={"color": "black"}, flierprops={"markersize": 2, "alpha": 0.4})
    for patch, c in zip(box["boxes"], colors):
        patch.set_facecolor(c)
        patch.set_alpha(0.75)
    step = -(-len(values) // MAX_LABELS)  # label every step-th layer when there are many
    ax.set_xticks(range(0, len(values), step))
    ax.set_xticklabels(d.layers[::step], rotation=45, ha="right", fontsize=7)
    ax.set_xlabel("layer (shallow → deep)")
    ax.set_ylabel("cosine distance")


def figure(sources: list[Source], episodes: Sequence[int]) -> plt.Figure:
    """One column per evaluation: a row (a) per episode in `episodes`, then (b) the box plots."""
    n, rows = len(sources), len(episodes) + 1
    fig, axes = plt.subplots(rows, n, figsize=(5.2 * n, 3.2 * rows), squeeze=False, sharey="row")
    for col, s in enumerate(sources):
        for r, episode in enumerate(episodes):
            plot_curves(axes[r, col], episode_curves(s.drift, episode))
            ok = "success" if s.drift.success[episode] else "failure"
            axes[r, col].set_title((f"{s.name}\n" if r == 0 else "") + f"(a) episode {episode} ({ok})")
            depth_colorbar(fig, axes[r, col], s.drift.layers)
        plot_boxes(axes[-1, col], s.drift)
        axes[-1, col].set_title(f"(b) all transitions, {s.drift.drift.shape[0]} episode(s)")
    for row in axes:
        row[0].set_ylim(bottom=0)
        for ax in row[1:]:
            ax.set_ylabel("")
    fig.tight_layout()
    return fig


def stats_rows(sources: list[Source]) -> list[list[object]]:
    rows = []
    for s in sources:
        for r in layer_stats(s.drift):
            rows.append([s.name, str(s.path), r["layer"], r["depth"], r["n"]]
                        + [f"{r[k]:.9g}" for k in ("median", "q1", "q3", "iqr", "mean")])
    return rows


def load_sources(args: argparse.Namespace) -> list[Source]:
    dirs = eval_dirs(Path(args.input), args.label)
    if args.compare:
        dirs += eval_dirs(Path(args.compare), args.label if args.compare_label is None else args.compare_label)
    sources = []
    for d in dirs:
        meta = eval_meta(d)
        sources.append(Source(d, display_name(d, meta), load_drift(d), component_count(meta)))
    return sorted(sources, key=lambda s: s.order)  # baseline (fewest components) left, UniFS right


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m analysis.cosine_dynamics", description=__doc__.split("\n\n")[1])
    p.add_argument("input", metavar="RUN_OR_EVAL_DIR", help="an eval dir, or a run dir (every eval/*/ in it)")
    p.add_argument("--compare", metavar="OTHER_DIR", help="another run/eval dir, shown side by side")
    p.add_argument("--label", action="append", metavar="LABEL",
                   help=LABEL_HELP + "; repeat for several (default: every eval/*/ with a drift.npz)")
    p.add_argument("--compare-label", action="append", metavar="LABEL", help="--label within --compare (default: --label)")
    p.add_argument("--episode", type=int, action="append", metavar="E", help=EPISODE_HELP)
    p.add_argument("--out", metavar="DIR", help=OUT_HELP.format("RUN_OR_EVAL_DIR"))
    p.add_argument("--rerun", action="store_true", help="also write drift.rrd from trace.npz")
    view = p.add_mutually_exclusive_group()
    view.add_argument("--spawn", action="store_true", help="open the recording in the Rerun viewer on this display "
                      "(implies --rerun)")
    view.add_argument("--serve", action="store_true", help="serve the recording to the Rerun web viewer over HTTP, "
                      "for a browser here or through an SSH port forward; prints the URL and serves until Ctrl-C "
                      "(implies --rerun)")
    p.add_argument("--web-port", type=int, default=9090, metavar="PORT",
                   help="--serve: the web viewer's HTTP port (default 9090; 0 = any free port)")
    p.add_argument("--grpc-port", type=int, default=9876, metavar="PORT",
                   help="--serve: the port the viewer reads the recording from (default 9876; 0 = any free port)")
    return p


def write_recordings(sources: list[Source], traces: list[dict], out: Path, spawn: bool) -> list[Path]:
    from analysis import drift_rerun  # imports rerun-sdk, which only --rerun needs

    paths = drift_rerun.write_all([s.path for s in sources], traces, [s.name for s in sources], out)
    for path in paths if spawn else []:
        print(drift_rerun.open_viewer(path))
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    sources = load_sources(args)
    rerun = args.rerun or args.spawn or args.serve
    traces = [load_trace(s.path) for s in sources] if rerun else []  # fail before writing anything
    fig = figure(sources, args.episode or [0])
    out = out_dir(args.out, Path(args.input))
    written = write_figure_and_table(fig, out, "cosine_dynamics", "drift_stats.csv", STATS_HEADER, stats_rows(sources))
    if rerun:
        written += write_recordings(sources, traces, out, args.spawn)
    announce(written)
    if args.serve:
        from analysis import drift_rerun

        (web, grpc), streams = drift_rerun.serve(traces, [s.name for s in sources], args.web_port, args.grpc_port)
        drift_rerun.serve_until_stopped(web, grpc, len(streams))
    return 0


if __name__ == "__main__":
    cli(main)
