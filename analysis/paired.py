"""python -m analysis.paired SWEEP_OUT_DIR [--reference ROW] [--out DIR]

Paired comparison of a sweep's rows on the same evaluation episodes (the runner gives every row the
same episode seeds): for each task and training seed, each row against the reference row (default:
the first row of results.csv) — episodes only the row solved, episodes only the reference solved,
and the exact two-sided McNemar p-value (a binomial test on those discordant episodes). Then, per
task and row, one test combined over the training seeds: the exact stratified McNemar test (the
Cochran-Mantel-Haenszel test for matched pairs, in its exact form: under no difference every
discordant episode of every seed goes either way with 1/2, so the pooled counts are binomial), with
Holm's correction over all the combined comparisons of the file. Reads results.csv and each row's
eval.json; writes paired.md, paired.csv and paired_combined.csv.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from analysis.seed_stats import first_seen
from analysis.io import (InputError, Result, announce, cli, evaluate_cmd, load_json, load_results, out_dir,
                         sweep_dir_parser, write_csv)
from unifs.atomic import atomic_write_text

CSV_HEADER = ["task", "train_seed", "row", "reference", "episodes", "row_successes", "reference_successes",
              "only_row", "only_reference", "mcnemar_p"]
COMBINED_HEADER = ["task", "row", "reference", "seeds", "episodes", "only_row", "only_reference", "p", "holm_p"]


@dataclass
class Pair:
    task: str
    seed: str
    row: str
    reference: str
    episodes: int
    row_successes: int
    reference_successes: int
    only_row: int          # episodes the row solved and the reference did not
    only_reference: int
    p: float               # exact two-sided McNemar p-value


def mcnemar_p(only_a: int, only_b: int) -> float:
    """Exact two-sided McNemar test: under equal methods each discordant episode goes either way with 1/2."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = math.fsum(math.comb(n, i) for i in range(min(only_a, only_b) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


def successes_by_seed(eval_dir: str | Path, meta: dict | None = None) -> dict[int, bool]:
    """Episode seed -> success, from the evaluation's eval.json (`meta`: that file, where already read)."""
    path = Path(eval_dir) / "eval.json"
    episodes = (meta if meta is not None else load_json(path, evaluate_cmd(path.parent))).get("per_episode")
    if not isinstance(episodes, list) or not all("seed" in e and "success" in e for e in episodes):
        raise InputError(f"{path} has no per_episode list of seed and success; rewrite it with {evaluate_cmd(path.parent)}")
    return {int(e["seed"]): bool(e["success"]) for e in episodes}


def discordant(a: dict[int, bool], b: dict[int, bool]) -> tuple[int, int]:
    """Episodes only `a` solved and only `b` solved, over the episode seeds both share (the callers check they match)."""
    return sum(a[s] and not b[s] for s in a), sum(b[s] and not a[s] for s in a)


def pair(r: Result, ref: Result, names: dict[int, str]) -> Pair:
    mine, theirs = successes_by_seed(r.eval_dir), successes_by_seed(ref.eval_dir)
    if mine.keys() != theirs.keys():
        raise InputError(f"rows {r.row!r} and {ref.row!r} ({r.task}, seed {r.train_seed}) were evaluated on "
                         f"different episode seeds ({len(mine)} and {len(theirs)} episodes), so they are not paired; "
                         "evaluate both with the same eval.episodes and eval.seed")
    only_row, only_ref = discordant(mine, theirs)
    return Pair(r.task, r.train_seed, names[id(r)], names[id(ref)], len(mine), sum(mine.values()), sum(theirs.values()),
                only_row, only_ref, mcnemar_p(only_row, only_ref))


def display_names(results: list[Result]) -> dict[int, str]:
    """id(result) -> its row, or its label where a row has several results of one task and seed
    (the smoke sweep evaluates each row at 16x and 128x: UniFS/16x, UniFS/128x)."""
    cell = lambda r: (r.row, r.task, r.train_seed)  # noqa: E731
    repeated = Counter(cell(r) for r in results)
    return {id(r): r.label if repeated[cell(r)] > 1 else r.row for r in results}


def pairs(results: list[Result], reference: str | None) -> list[Pair]:
    rows = first_seen([r.row for r in results])
    reference = reference or rows[0]
    if reference not in rows:
        raise InputError(f"--reference {reference!r} is not a row of results.csv; rows: {', '.join(rows)}")
    names = display_names(results)
    out = []
    for r in results:
        ref = [x for x in results if x.row == reference and x.task == r.task and x.train_seed == r.train_seed]
        if r.row != reference and ref:
            out.append(pair(r, ref[0], names))  # a reference with several schedules: its first
    if not out:
        raise InputError(f"no row shares a task and training seed with the reference row {reference!r}")
    return out


@dataclass
class Combined:
    task: str
    row: str
    reference: str
    seeds: list[str]
    episodes: int          # paired episodes over all seeds
    only_row: int
    only_reference: int
    p: float               # exact stratified McNemar (pooled discordant episodes)
    holm_p: float = 1.0    # Holm-adjusted over the file's combined comparisons


def holm(ps: list[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the input order (monotone, capped at 1)."""
    order = sorted(range(len(ps)), key=lambda i: ps[i])
    adjusted, running = [1.0] * len(ps), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(ps) - rank) * ps[i]))
        adjusted[i] = running
    return adjusted


def combined(ps: list[Pair]) -> list[Combined]:
    """One comparison per task and row over its seeds, Holm-corrected over all of them."""
    cells: dict[tuple[str, str, str], list[Pair]] = {}
    for p in ps:
        cells.setdefault((p.task, p.row, p.reference), []).append(p)
    out = []
    for (task, row, ref), group in cells.items():
        only_row, only_ref = sum(p.only_row for p in group), sum(p.only_reference for p in group)
        out.append(Combined(task, row, ref, [p.seed for p in group], sum(p.episodes for p in group),
                            only_row, only_ref, mcnemar_p(only_row, only_ref)))
    for c, adjusted in zip(out, holm([c.p for c in out])):
        c.holm_p = adjusted
    return out


def markdown(ps: list[Pair], cs: list[Combined]) -> str:
    lines = [f"Paired against {ps[0].reference!r} on the same episodes; p: exact two-sided McNemar test.", "",
             "| task | train seed | row | row success | reference success | only row | only reference | p |",
             "|:--|--:|:--|--:|--:|--:|--:|--:|"]
    for p in ps:
        lines.append(f"| {p.task} | {p.seed} | {p.row} | {p.row_successes}/{p.episodes} | "
                     f"{p.reference_successes}/{p.episodes} | {p.only_row} | {p.only_reference} | {p.p:.3g} |")
    lines += ["", "Combined over training seeds: exact stratified McNemar test (pooled discordant episodes); "
              f"Holm-adjusted over these {len(cs)} comparisons.", "",
              "| task | row | seeds | episodes | only row | only reference | p | Holm p |",
              "|:--|:--|--:|--:|--:|--:|--:|--:|"]
    for c in cs:
        lines.append(f"| {c.task} | {c.row} | {len(c.seeds)} | {c.episodes} | {c.only_row} | {c.only_reference} | "
                     f"{c.p:.3g} | {c.holm_p:.3g} |")
    return "\n".join(lines) + "\n"


def csv_rows(ps: list[Pair]) -> list[list[object]]:
    return [[p.task, p.seed, p.row, p.reference, p.episodes, p.row_successes, p.reference_successes,
             p.only_row, p.only_reference, f"{p.p:.6g}"] for p in ps]


def combined_rows(cs: list[Combined]) -> list[list[object]]:
    return [[c.task, c.row, c.reference, " ".join(map(str, c.seeds)), c.episodes, c.only_row, c.only_reference,
             f"{c.p:.6g}", f"{c.holm_p:.6g}"] for c in cs]


def main(argv: Sequence[str] | None = None) -> int:
    parser = sweep_dir_parser("python -m analysis.paired", __doc__)
    parser.add_argument("--reference", help="the row every other row is compared with (default: the first)")
    args = parser.parse_args(argv)
    sweep = Path(args.input)
    ps = pairs(load_results(sweep), args.reference)
    cs = combined(ps)
    out = out_dir(args.out, sweep)
    atomic_write_text(out / "paired.md", markdown(ps, cs))
    announce([out / "paired.md", write_csv(out / "paired.csv", CSV_HEADER, csv_rows(ps)),
              write_csv(out / "paired_combined.csv", COMBINED_HEADER, combined_rows(cs))])
    return 0


if __name__ == "__main__":
    cli(main)
