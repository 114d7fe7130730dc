"""python -m analysis.ablation_table SWEEP_OUT_DIR [--out DIR] [--suite-means]

The component ablation as paper Table 3: one row per component row of the sweep (FSA/LVI/MLS marks),
success rate (%) per task, average success over tasks, average latency (ms); mean ± standard error
over training seeds where a cell has several, and their number (n) after a cell with fewer seeds than
its column's others; the best value of each column in bold (highest success, lowest latency, compared as
printed, among the cells with the most seeds). A suite (lift_colors, a LIBERO suite) gets one column per task
and its mean over them, the paper's Table 1 number (--suite-means: only the mean); the average counts
a suite once, by its mean. Reads results.csv; writes ablation.md and ablation.tex.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from analysis.seed_stats import Estimate, estimate, first_seen, seed_key
from analysis.io import InputError, Result, announce, cli, load_results, out_dir, sweep_dir_parser, weighs_mls
from unifs.atomic import atomic_write_text

TASK_NAMES = {"libero_spatial": "Spatial", "libero_object": "Object", "libero_goal": "Goal", "libero_10": "Long",
              "libero_90": "LIBERO-90"}
NA = "n/a"
LONG_NAME = 20  # suite task names longer than this are shown as "<suite> <number>"
PHASED_MARK = "†"  # after the name of a row trained with train.ffr_phase=sampled


@dataclass
class Column:
    key: str                                  # the task, or "task/suite task"
    header: str
    task: str
    suite_task: str | None = None             # None: the task's success (a suite's mean over its tasks)


@dataclass
class Row:
    label: str
    marks: tuple[bool, bool, bool]            # fsa, lvi, mls
    mls_weight: float                         # components.mls_weight (1: the paper's mean over groups)
    ffr_phase: str                            # train.ffr_phase (zero: the paper's block starts)
    success: dict[str, Estimate | None]       # column key -> success % over seeds
    avg_success: Estimate | None              # per seed: mean over its tasks (a suite by its mean)
    avg_latency: Estimate | None              # per seed: mean of latency_mean_ms over its tasks


@dataclass
class Table:
    tasks: list[str]
    rows: list[Row]
    seeds: list[str]
    episodes: list[int]                       # distinct episode counts of the cells, sorted
    columns: list[Column]                     # the success columns, in order


def seed_means(results: list[Result], value: Callable[[Result], float]) -> Estimate | None:
    """For each seed, the mean over the tasks it has; then over seeds."""
    seeds = sorted({r.train_seed for r in results}, key=seed_key)
    per_seed = []
    for s in seeds:
        vals = [value(r) for r in results if r.train_seed == s]
        per_seed.append(sum(vals) / len(vals))
    return estimate(per_seed)


def check_unique(results: list[Result], path: Path) -> None:
    seen: dict[tuple[str, str, str], int] = {}
    for r in results:
        key = (r.row, r.task, r.train_seed)
        seen[key] = seen.get(key, 0) + 1
        if seen[key] == 2:
            raise InputError(f"{path}: row {r.row!r}, task {r.task!r}, train seed {r.train_seed} appears more than "
                             "once (several schedules?); ablation_table expects one result per row, task and seed")


def cell(results: list[Result], col: Column) -> Estimate | None:
    if col.suite_task is None:
        return estimate([100 * r.task_success for r in results if r.task == col.task])
    return estimate([100 * r.per_task[col.suite_task] for r in results
                     if r.task == col.task and col.suite_task in r.per_task])


def build_row(label: str, results: list[Result], columns: list[Column], path: Path) -> Row:
    settings = {(r.fsa, r.lvi, r.mls, r.mls_weight, r.ffr_phase) for r in results}
    if len(settings) != 1:
        raise InputError(f"{path}: row {label!r} has entries with different fsa/lvi/mls/mls_weight/ffr_phase settings")
    *marks, mls_weight, ffr_phase = settings.pop()
    success = {col.key: cell(results, col) for col in columns}
    return Row(label, tuple(marks), mls_weight, ffr_phase, success, seed_means(results, lambda r: 100 * r.task_success),
               seed_means(results, lambda r: r.latency_mean_ms))


def task_columns(results: list[Result], task: str, per_task: bool) -> list[Column]:
    """A single task's column; a suite's: one per suite task (with per_task), then its mean."""
    subs = first_seen([s for r in results if r.task == task for s in r.per_task])
    if not subs:
        return [Column(task, task_name(task), task)]
    shown = [Column(f"{task}/{s}", s if len(s) <= LONG_NAME else f"{task_name(task)} {i + 1}", task, s)
             for i, s in enumerate(subs)] if per_task else []
    return shown + [Column(task, f"{task_name(task)} mean" if per_task else task_name(task), task)]


def build_table(results: list[Result], path: Path, per_task: bool = True) -> Table:
    check_unique(results, path)
    tasks = first_seen([r.task for r in results])
    columns = [c for t in tasks for c in task_columns(results, t, per_task)]
    rows = [build_row(lab, [r for r in results if r.row == lab], columns, path)
            for lab in first_seen([r.row for r in results])]
    seeds = sorted({r.train_seed for r in results}, key=seed_key)
    return Table(tasks, rows, seeds, sorted({r.episodes for r in results}), columns)


# --- formatting ---------------------------------------------------------------------------------

def number(e: Estimate | None, pm: str) -> str:
    if e is None:
        return NA
    return f"{e.mean:.1f}" if e.se is None else f"{e.mean:.1f}{pm}{e.se:.1f}"


def most_seeds(cells: list[Estimate | None]) -> int:
    return max((e.n for e in cells if e is not None), default=0)


def best(cells: list[Estimate | None], higher: bool) -> float | None:
    """The best value as printed, among the cells with the most seeds (one seed's luck is not a mean's)."""
    full = most_seeds(cells)
    shown = [round(e.mean, 1) for e in cells if e is not None and e.n == full]
    if not shown:
        return None
    return max(shown) if higher else min(shown)


def fewer_seeds(e: Estimate | None, full: int) -> str:
    """' (n = k)' after a cell with fewer seeds than the most in its column (a sweep run in part)."""
    return f" (n = {e.n})" if e is not None and e.n < full else ""


def columns(table: Table) -> list[tuple[list[Estimate | None], bool]]:
    """Each numeric column's cells (row order) and whether higher is better."""
    cols = [([row.success[c.key] for row in table.rows], True) for c in table.columns]
    cols.append(([row.avg_success for row in table.rows], True))
    cols.append(([row.avg_latency for row in table.rows], False))
    return cols


def cell_texts(table: Table, pm: str, bold: Callable[[str], str]) -> list[list[str]]:
    """Formatted numeric cells, row-major, best of each column in bold."""
    out = [[] for _ in table.rows]
    for cells, higher in columns(table):
        top, full = best(cells, higher), most_seeds(cells)
        for i, e in enumerate(cells):
            text = number(e, pm)
            top_cell = e is not None and e.n == full and round(e.mean, 1) == top
            out[i].append((bold(text) if top_cell else text) + fewer_seeds(e, full))
    return out


def uneven_seeds(table: Table) -> bool:
    return any(fewer_seeds(e, most_seeds(cells)) for cells, _ in columns(table) for e in cells)


def episodes_text(episodes: list[int]) -> str:
    return f"{episodes[0]}" if len(episodes) == 1 else f"{episodes[0]}–{episodes[-1]}"


def caption(table: Table, pm: str) -> str:
    suites = [t for t in table.tasks if any(c.task == t and c.suite_task for c in table.columns)]
    head = ("Ablation of the UniFS components. Success rate (%) per task and averaged over tasks"
            + ("; a suite's mean is over its tasks, and counts once in the average" if suites else "")
            + "; latency is the mean per prediction step (ms), averaged over tasks.")
    eps = episodes_text(table.episodes)
    if len(table.seeds) == 1:
        tail = f"Training seed {table.seeds[0]}; {eps} evaluation episodes per cell."
    else:
        tail = (f"Mean{pm}standard error over {len(table.seeds)} training seeds ({', '.join(table.seeds)}) "
                f"where a cell has several; {eps} evaluation episodes per seed in each cell.")
    weighted = (" An MLS mark with a number: each earlier expert group's loss weighted by it against the last "
                "group's (the paper's mean: 1)." if any(weight_text(r) for r in table.rows) else "")
    phased = (f" {PHASED_MARK} trained with sampled FFR block phases (train.ffr_phase, beyond the paper)."
              if any(samples_phases(r) for r in table.rows) else "")
    if uneven_seeds(table):
        return (f"{head} {tail}{weighted}{phased} A cell with fewer seeds than its column's others gives their "
                "number (n); the best per column, in bold, is chosen among the cells with the most seeds.")
    return f"{head} {tail}{weighted}{phased} Best per column in bold."


def task_name(task: str) -> str:
    return TASK_NAMES.get(task, task)


def samples_phases(row: Row) -> bool:
    """Whether the row was trained with sampled FFR block phases (train.ffr_phase, neutral at zero)."""
    return row.ffr_phase != "zero"


def row_name(row: Row) -> str:
    """The row's label, marked where its training sampled FFR block phases."""
    return row.label + (f" {PHASED_MARK}" if samples_phases(row) else "")


def weight_text(row: Row) -> str:
    """' (0.1)' beside the MLS mark of a row that weights MLS down; nothing for the paper's mean."""
    return f" ({row.mls_weight:g})" if weighs_mls(row.marks[2], row.mls_weight) else ""


def markdown(table: Table) -> str:
    header = ["Row", "FSA", "LVI", "MLS"] + [c.header for c in table.columns] + ["Avg. success (%)",
                                                                                "Avg. latency (ms)"]
    align = [":--", ":-:", ":-:", ":-:"] + ["--:"] * (len(table.columns) + 2)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(align) + "|"]
    numbers = cell_texts(table, " ± ", lambda s: f"**{s}**")
    for row, nums in zip(table.rows, numbers):
        marks = ["✓" if m else "–" for m in row.marks]
        marks[2] += weight_text(row)
        lines.append("| " + " | ".join([row_name(row), *marks, *nums]) + " |")
    return "\n".join(lines) + "\n\nTable: " + caption(table, " ± ") + "\n"


TEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
               "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\^{}"}


def tex_escape(text: str) -> str:
    return "".join(TEX_SPECIAL.get(ch, ch) for ch in text)


def latex(table: Table) -> str:
    n = len(table.columns)
    spec = "ccc|" + "c" * n + "|c|c"
    numbers = cell_texts(table, r" $\pm$ ", lambda s: rf"\textbf{{{s}}}")
    body = []
    for row, nums in zip(table.rows, numbers):
        marks = [r"$\checkmark$" if m else r"$\times$" for m in row.marks]
        marks[2] += weight_text(row)
        body.append(" & ".join(marks + nums) + rf" \\ % {tex_escape(row_name(row))}")
    head = " & ".join([r"\textbf{FSA}", r"\textbf{LVI}", r"\textbf{MLS}"]
                      + [tex_escape(c.header) for c in table.columns] + ["Avg.", "Avg."]) + r" \\"
    cap = caption(table, r" $\pm$ ").replace("(%)", r"(\%)")
    return "\n".join([
        r"% needs \usepackage{booktabs,amssymb}",
        r"\begin{table}[t]", r"\centering", rf"\caption{{{cap}}}", r"\label{tab:ablation}",
        rf"\begin{{tabular}}{{{spec}}}", r"\toprule",
        rf"\multicolumn{{3}}{{c|}}{{\textbf{{Components}}}} & \multicolumn{{{n + 1}}}{{c|}}"
        r"{\textbf{Success Rate (\%)}} & \textbf{Latency (ms)} \\",
        rf"\cmidrule(lr){{1-3}} \cmidrule(lr){{4-{n + 4}}} \cmidrule(lr){{{n + 5}-{n + 5}}}",
        head, r"\midrule", *body, r"\bottomrule", r"\end{tabular}", r"\end{table}",
    ]) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = sweep_dir_parser("python -m analysis.ablation_table", __doc__)
    parser.add_argument("--suite-means", action="store_true",
                        help="a suite's mean over its tasks only, no column per task (the paper's Table 1 layout)")
    args = parser.parse_args(argv)
    sweep = Path(args.input)
    table = build_table(load_results(sweep), sweep / "results.csv", per_task=not args.suite_means)
    out = out_dir(args.out, sweep)
    atomic_write_text(out / "ablation.md", markdown(table))
    atomic_write_text(out / "ablation.tex", latex(table))
    announce([out / "ablation.md", out / "ablation.tex"])
    return 0


if __name__ == "__main__":
    cli(main)
