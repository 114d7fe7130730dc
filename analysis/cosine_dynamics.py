"""python -m analysis.cosine_dynamics RUN_OR_EVAL_DIR [--compare OTHER_DIR ...] [--label L ...] [--episode E ...]
                                      [--out DIR] [--rerun] [--spawn | --serve]

Layer-wise temporal dynamics (paper Fig. 2 and the appendix figure): 1 - cos(h_t, h_{t+1}) per hidden
state, as curves over one episode coloured shallow (blue) -> deep (red), and as per-layer box plots
over every transition of every episode; for an evaluation with cached layers also the drift of each
layer between its consecutive refreshes. Each evaluation is labelled by its measure, read from its
eval.json schedule: "fresh (1x)" (every group recomputed every step) or "cached (schedule)". Reads
drift.npz (and eval.json, trace.npz for --rerun) from each evaluation directory. Writes
cosine_dynamics.{png,pdf}, drift_stats.csv and, with --rerun, drift.rrd (see analysis.drift_rerun).
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.cm import ScalarMappable

from analysis.io import EPISODE_HELP, LABEL_HELP, OUT_HELP, Drift, InputError, cli, component_count, display_name, \
    eval_dirs, eval_meta, evaluate_cmd, load_drift, load_trace, out_dir
from analysis.style import DEPTH_CMAP, announce, depth_colors, depth_norm, plt, write_figure_and_table

MAX_LABELS = 16
STATS_HEADER = ["source", "eval_dir", "measure", "schedule", "layer", "depth", "group", "interval", "n",
                "median", "q1", "q3", "iqr", "mean"]
# the `measure` column: per-step drift of a fresh (every group every step) or a cached evaluation, per-step
# drift of an evaluation whose schedule is unknown, and a cached evaluation's drift between refreshes
FRESH, CACHED, PER_STEP, BETWEEN = "fresh", "cached", "per-step", "between-refreshes"


@dataclass
class Schedule:
    name: str                    # eval.json's schedule name ("" when unknown)
    intervals: list[int] | None  # one per group; None when unknown
    cached: bool = False         # intervals unknown, but groups_ran shows a group skipping steps

    @property
    def fresh(self) -> bool | None:
        """Every group recomputed at every step (1x), or None when the schedule is unknown."""
        if self.intervals is None:
            return False if self.cached else None
        return all(n == 1 for n in self.intervals)

    @property
    def text(self) -> str:
        """'ratio_16x[1-2-4-8-16]', like the sweeps' schedule column."""
        return self.name + (f"[{'-'.join(map(str, self.intervals))}]" if self.intervals is not None else "")

    @property
    def measure(self) -> str:
        return PER_STEP if self.fresh is None else (FRESH if self.fresh else CACHED)

    @property
    def label(self) -> str:
        """How the figure names the evaluation's per-step drift: 'fresh (1x)' or 'cached (schedule)'."""
        return {FRESH: "fresh (1x)", CACHED: f"cached ({self.text})"}.get(self.measure, "schedule unknown")


def schedule_of(meta: dict, d: Drift) -> Schedule:
    """The evaluation's schedule: eval.json's, else what groups_ran shows (every group at every step:
    1x; some group skipped a step: cached, intervals unknown), else unknown."""
    sched = meta.get("schedule")
    if isinstance(sched, dict) and isinstance(sched.get("intervals"), list) and sched["intervals"]:
        return Schedule(str(sched.get("name", "")), [int(n) for n in sched["intervals"]])
    ran = d.groups_ran
    if ran is None or ran.ndim != 3 or not ran.any():
        return Schedule("", None)
    steps = [ran[e, : int(n) + 1] for e, n in enumerate(d.transitions)]
    if all(r.all() for r in steps):
        return Schedule("groups_ran", [1] * ran.shape[2])
    return Schedule("groups_ran", None, cached=True)


@dataclass
class Source:
    path: Path
    name: str
    drift: Drift
    order: int
    schedule: Schedule = field(default_factory=lambda: Schedule("", None))

    def measures(self) -> list[tuple[str, list[np.ndarray]]]:
        """(measure, per-layer values): the per-step drift, then, for a cached evaluation whose drift.npz
        records it, the drift between refreshes."""
        out = [(self.schedule.measure, layer_values(self.drift))]
        if self.schedule.measure != FRESH and self.drift.refresh_drift is not None:
            out.append((BETWEEN, between_refresh_values(self.drift, self.path)))
        return out

    def interval(self, depth: int) -> int | None:
        d, intervals = self.drift, self.schedule.intervals
        if d.layer_groups is None or intervals is None or int(d.layer_groups.max(initial=0)) >= len(intervals):
            return None
        return intervals[int(d.layer_groups[depth])]


def layer_values(d: Drift) -> list[np.ndarray]:
    """Every finite drift value of each layer, over all episodes and transitions."""
    flat = d.drift.reshape(-1, d.drift.shape[2])
    return [col[np.isfinite(col)] for col in flat.T]


def refresh_mask(d: Drift) -> np.ndarray:
    """(episodes, transitions, layers): transition t ends at a step where the layer's group ran, i.e. at
    one of the layer's refreshes (from groups_ran and layer_groups)."""
    e, t, _ = d.drift.shape
    ran_next = d.groups_ran[:, 1: t + 1][:, :, d.layer_groups]  # step t + 1 of transition t
    valid = np.arange(t)[None, :] < np.asarray(d.transitions)[:, None]
    return ran_next & valid[:, :, None]


def between_refresh_values(d: Drift, eval_dir: Path | None = None) -> list[np.ndarray]:
    """Per layer, 1 - cos between the layer's output at each refresh and at its previous refresh: the
    refresh_drift values at the transitions that end in one of the layer's refreshes (the refresh at
    step 0 has no previous one). The recorder writes NaN everywhere else; a file where the two
    disagree is refused."""
    mask = refresh_mask(d)
    finite = np.isfinite(d.refresh_drift)
    if (finite != mask).any():
        e, t, layer = np.argwhere(finite != mask)[0]
        where = "drift.npz" if eval_dir is None else eval_dir / "drift.npz"
        producer = evaluate_cmd(eval_dir) if eval_dir is not None else "`python -m unifs.evaluate RUN_DIR`"
        raise InputError(f"{where}: refresh_drift of {d.layers[layer]} at episode {e}, transition {t} "
                         f"{'has a value' if finite[e, t, layer] else 'lacks one'} where groups_ran says its group "
                         f"{'did not run' if finite[e, t, layer] else 'ran'}; rewrite it with {producer}")
    return [d.refresh_drift[:, :, i][mask[:, :, i]] for i in range(len(d.layers))]


def layer_stats(d: Drift, values: list[np.ndarray] | None = None) -> list[dict]:
    """Per layer in depth order: n, median, q1, q3 (linear percentiles), iqr, mean (of `values`, default
    the per-step drift)."""
    rows = []
    for depth, (layer, v) in enumerate(zip(d.layers, layer_values(d) if values is None else values)):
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


def plot_boxes(ax: plt.Axes, layers: list[str], values: list[np.ndarray]) -> None:
    colors = depth_colors(len(values))
    box = ax.boxplot(values, positions=range(len(values)), widths=0.6, patch_artist=True,
                     medianprops={"color": "black"}, flierprops={"markersize": 2, "alpha": 0.4})
    for patch, c in zip(box["boxes"], colors):
        patch.set_facecolor(c)
        patch.set_alpha(0.75)
    step = -(-len(values) // MAX_LABELS)  # label every step-th layer when there are many
    ax.set_xticks(range(0, len(values), step))
    ax.set_xticklabels(layers[::step], rotation=45, ha="right", fontsize=7)
    ax.set_xlabel("layer (shallow → deep)")
    ax.set_ylabel("cosine distance")


BOX_TITLES = {
    FRESH: "fresh (1x): every step, {n} episode(s)",
    CACHED: "cached: every step (0 between a layer's refreshes), {n} episode(s)",
    PER_STEP: "every step (schedule unknown), {n} episode(s)",
    BETWEEN: "between refreshes: each layer from refresh to refresh, {n} episode(s)",
}


def figure(sources: list[Source], episodes: Sequence[int]) -> plt.Figure:
    """One column per evaluation, headed by its name and measure: a row of curves per episode in
    `episodes`, the box plots of the per-step drift, and (when any evaluation is cached) the box plots
    of the drift between refreshes."""
    measures = [dict(s.measures()) for s in sources]
    between = any(BETWEEN in m for m in measures)
    n, rows = len(sources), len(episodes) + 1 + between
    fig, axes = plt.subplots(rows, n, figsize=(5.2 * n, 3.2 * rows), squeeze=False, sharey="row")
    for col, (s, m) in enumerate(zip(sources, measures)):
        head = f"{s.name}\n{s.schedule.label}\n"
        for r, episode in enumerate(episodes):
            plot_curves(axes[r, col], episode_curves(s.drift, episode))
            ok = "success" if s.drift.success[episode] else "failure"
            axes[r, col].set_title((head if r == 0 else "") + f"episode {episode} ({ok}), every step")
            depth_colorbar(fig, axes[r, col], s.drift.layers)
        r = len(episodes)
        plot_boxes(axes[r, col], s.drift.layers, m[s.schedule.measure])
        episodes_n = s.drift.drift.shape[0]
        axes[r, col].set_title((head if r == 0 else "") + BOX_TITLES[s.schedule.measure].format(n=episodes_n))
        if between:
            ax = axes[r + 1, col]
            if BETWEEN in m:
                plot_boxes(ax, s.drift.layers, m[BETWEEN])
                ax.set_ylabel("cosine distance, refresh to refresh")
                ax.set_title(BOX_TITLES[BETWEEN].format(n=episodes_n))
            else:
                ax.axis("off")
                why = ("fresh: every layer refreshes every step,\nso its drift between refreshes is the one above"
                       if s.schedule.measure == FRESH else "drift.npz records no drift between refreshes\n"
                       "(written before it did, or schedule unknown)")
                ax.text(0.5, 0.5, why, ha="center", va="center", transform=ax.transAxes, fontsize=8)
    for row in axes:  # the first drawn panel of a row carries its y scale and label
        first, *rest = [ax for ax in row if ax.axison]
        first.set_ylim(bottom=0)
        first.tick_params(labelleft=True)
        for ax in rest:
            ax.set_ylabel("")
    fig.tight_layout()
    return fig


def stats_rows(sources: list[Source]) -> list[list[object]]:
    rows = []
    for s in sources:
        groups = s.drift.layer_groups
        for measure, values in s.measures():
            for r in layer_stats(s.drift, values):
                depth = r["depth"]
                interval = s.interval(depth)
                rows.append([s.name, str(s.path), measure, s.schedule.text, r["layer"], depth,
                             "" if groups is None else int(groups[depth]), "" if interval is None else interval, r["n"]]
                            + [f"{r[k]:.9g}" for k in ("median", "q1", "q3", "iqr", "mean")])
    return rows


def load_sources(args: argparse.Namespace) -> list[Source]:
    dirs = eval_dirs(Path(args.input), args.label)
    for other in args.compare or []:
        dirs += eval_dirs(Path(other), args.label if args.compare_label is None else args.compare_label)
    sources = []
    for d in dirs:
        meta = eval_meta(d)
        drift = load_drift(d)
        source = Source(d, display_name(d, meta), drift, component_count(meta), schedule_of(meta, drift))
        source.measures()  # a refresh_drift that contradicts groups_ran fails here, before anything is written
        sources.append(source)
    # baseline (fewest components) left, UniFS right; of one row, fresh (1x) before cached
    return sorted(sources, key=lambda s: (s.order, s.schedule.fresh is not True))


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m analysis.cosine_dynamics", description=__doc__.split("\n\n")[1])
    p.add_argument("input", metavar="RUN_OR_EVAL_DIR", help="an eval dir, or a run dir (every eval/*/ in it)")
    p.add_argument("--compare", action="append", metavar="OTHER_DIR",
                   help="another run/eval dir, shown side by side; repeat for several")
    p.add_argument("--label", action="append", metavar="LABEL",
                   help=LABEL_HELP + "; repeat for several (default: every eval/*/ with a drift.npz)")
    p.add_argument("--compare-label", action="append", metavar="LABEL",
                   help="--label within each --compare dir (default: --label)")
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
