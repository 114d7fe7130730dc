"""python -m analysis.paired SWEEP_OUT_DIR [--reference ROW] [--out DIR]

Paired comparison of a sweep's rows on the same evaluation episodes (the runner gives every row the
same episode seeds): for each task and training seed, each row against the reference row (default:
the first row of results.csv) — episodes only the row solved, episodes only the reference solved,
and the exact two-sided McNemar p-value (a binomial test on those discordant episodes). Reads
results.csv and each row's eval.json; writes paired.md and paired.csv.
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


def successes_by_seed(r: Result) -> dict[int, bool]:
    """Episode seed -> success, from the row's eval.json."""
    path = Path(r.eval_dir) / "eval.json"
    episodes = load_json(path, evaluate_cmd(path.parent)).get("per_episode")
    if not isinstance(episodes, list) or not all("seed" in e and "success" in e for e in episodes):
        raise InputError(f"{path} has no per_episode list of seed and success; rewrite it with {evaluate_cmd(path.parent)}")
    return {int(e["seed"]): bool(e["success"]) for e in episodes}


def pair(r: Result, ref: Result, names: dict[int, str]) -> Pair:
    mine, theirs = successes_by_seed(r), successes_by_seed(ref)
    if mine.keys() != theirs.keys():
        raise InputError(f"rows {r.row!r} and {ref.row!r} ({r.task}, seed {r.train_seed}) were evaluated on "
                         f"different episode seeds ({len(mine)} and {len(theirs)} episodes), so they are not paired; "
                         "evaluate both with the same eval.episodes and eval.seed")
    only_row = sum(mine[s] and not theirs[s] for s in mine)
    only_ref = sum(theirs[s] and not mine[s] for s in mine)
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


def markdown(ps: list[Pair]) -> str:
    lines = [f"Paired against {ps[0].reference!r} on the same episodes; p: exact two-sided McNemar test.", "",
             "| task | train seed | row | row success | reference success | only row | only reference | p |",
             "|:--|--:|:--|--:|--:|--:|--:|--:|"]
    for p in ps:
        lines.append(f"| {p.task} | {p.seed} | {p.row} | {p.row_successes}/{p.episodes} | "
                     f"{p.reference_successes}/{p.episodes} | {p.only_row} | {p.only_reference} | {p.p:.3g} |")
    return "\n".join(lines) + "\n"


def csv_rows(ps: list[Pair]) -> list[list[object]]:
    return [[p.task, p.seed, p.row, p.reference, p.episodes, p.row_successes, p.reference_successes,
             p.only_row, p.only_reference, f"{p.p:.6g}"] for p in ps]


def main(argv: Sequence[str] | None = None) -> int:
    parser = sweep_dir_parser("python -m analysis.paired", __doc__)
    parser.add_argument("--reference", help="the row every other row is compared with (default: the first)")
    args = parser.parse_args(argv)
    sweep = Path(args.input)
    ps = pairs(load_results(sweep), args.reference)
    out = out_dir(args.out, sweep)
    atomic_write_text(out / "paired.md", markdown(ps))
    announce([out / "paired.md", write_csv(out / "paired.csv", CSV_HEADER, csv_rows(ps))])
    return 0


if __name__ == "__main__":
    cli(main)
