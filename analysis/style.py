"""Figure style and saving: Agg backend, depth colours (shallow blue -> deep red), PNG + PDF."""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (re-exported: import plt from here, after Agg is set)
from matplotlib.colors import LinearSegmentedColormap, Normalize  # noqa: E402

# announce is re-exported for the figure commands
from analysis.io import announce, load_results, out_dir, sweep_dir_parser, write_csv  # noqa: E402, F401
from unifs.atomic import atomic_path  # noqa: E402

DEPTH_CMAP = LinearSegmentedColormap.from_list("depth", ["#1f5fbf", "#7b4fa8", "#d62728"])

plt.rcParams.update({
    "figure.dpi": 100, "savefig.dpi": 150, "font.size": 9, "axes.titlesize": 10,
    "axes.spines.top": False, "axes.spines.right": False, "axes.grid": True, "grid.alpha": 0.25,
})


def depth_norm(n_layers: int) -> Normalize:
    return Normalize(vmin=0, vmax=max(n_layers - 1, 1))


def depth_colors(n_layers: int) -> list[tuple[float, float, float, float]]:
    norm = depth_norm(n_layers)
    return [DEPTH_CMAP(norm(i)) for i in range(n_layers)]


def save_figure(fig: plt.Figure, out: Path, stem: str) -> list[Path]:
    """Write out/stem.png and out/stem.pdf atomically, close the figure, return the paths."""
    paths = []
    for fmt in ("png", "pdf"):
        path = out / f"{stem}.{fmt}"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=fmt, bbox_inches="tight")
        paths.append(path)
    plt.close(fig)
    return paths


def write_figure_and_table(fig: plt.Figure, out: Path, stem: str, table: str, header: Sequence[str],
                           rows: Sequence[Sequence[object]]) -> list[Path]:
    """The outputs of an analysis command: out/stem.png, out/stem.pdf and out/<table> (CSV)."""
    return save_figure(fig, out, stem) + [write_csv(out / table, header, rows)]


def sweep_figure_main(prog: str, doc: str, argv: Sequence[str] | None, stem: str, header: Sequence[str],
                      points: Callable, figure: Callable, csv_rows: Callable) -> int:
    """The whole command of a sweep's one-figure analysis (`prog SWEEP_OUT [--out DIR]`): the points of the
    sweep's results.csv, drawn to DIR/stem.png and .pdf with their table DIR/stem.csv."""
    args = sweep_dir_parser(prog, doc).parse_args(argv)
    sweep = Path(args.input)
    pts = points(load_results(sweep))
    announce(write_figure_and_table(figure(pts), out_dir(args.out, sweep), stem, f"{stem}.csv", header, csv_rows(pts)))
    return 0
