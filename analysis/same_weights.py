"""python -m analysis.same_weights --a LABEL --b LABEL --row NAME RUN_DIR [RUN_DIR ...] [--row ...] [--out DIR]

Two evaluations of the same weights, paired by episode seed: RUN_DIR/eval/A/ against RUN_DIR/eval/B/
(e.g. the cached 16x schedule against the same weights at 1x, every group recomputed at every step).
For each run: successes under A and under B, the episodes only A solved and only B solved, and the
exact two-sided McNemar p. For each --row (the trainings of one recipe, e.g. three training seeds): one
test combined over its runs, the exact stratified McNemar test (the pooled discordant episodes are
binomial under no difference), Holm-corrected over the rows. The two evaluations of a run must come
from one training (training hash) and one weights file and step. Writes same_weights.md, same_weights.csv
and same_weights_combined.csv.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from analysis.io import OUT_HELP, InputError, announce, cli, evaluate_cmd, load_json, out_dir, write_csv
from analysis.paired import discordant, holm, mcnemar_p, successes_by_seed
from unifs.atomic import atomic_write_text

CSV_HEADER = ["row", "run", "training_hash", "a", "b", "schedule_a", "schedule_b", "episodes",
              "a_successes", "b_successes", "only_a", "only_b", "mcnemar_p"]
COMBINED_HEADER = ["row", "runs", "episodes", "a_successes", "b_successes", "only_a", "only_b", "p", "holm_p"]


@dataclass
class RunPair:
    row: str
    run: Path
    training_hash: str
    schedule_a: str
    schedule_b: str
    episodes: int
    a_successes: int
    b_successes: int
    only_a: int            # episodes solved under A and not under B
    only_b: int

    @property
    def p(self) -> float:
        return mcnemar_p(self.only_a, self.only_b)


@dataclass
class RowTest:
    row: str
    pairs: list[RunPair]
    holm_p: float = 1.0

    def total(self, field: str) -> int:
        return sum(getattr(p, field) for p in self.pairs)

    @property
    def p(self) -> float:
        return mcnemar_p(self.total("only_a"), self.total("only_b"))


def evaluation(run: Path, label: str) -> tuple[Path, dict]:
    d = run / "eval" / label
    meta = load_json(d / "eval.json", evaluate_cmd(d))
    return d, meta


def same_training(run: Path, a: tuple[str, dict], b: tuple[str, dict]) -> None:
    """Refuse two evaluations that do not evaluate one set of weights."""
    for key in ("training_hash", "weights"):
        if a[1].get(key) != b[1].get(key):
            raise InputError(f"{run}: eval/{a[0]}/ and eval/{b[0]}/ differ in {key} ({a[1].get(key)!r} and "
                             f"{b[1].get(key)!r}), so they are not the same weights; evaluate both from one checkpoint")


def run_pair(row: str, run: Path, label_a: str, label_b: str) -> RunPair:
    (dir_a, meta_a), (dir_b, meta_b) = evaluation(run, label_a), evaluation(run, label_b)
    same_training(run, (label_a, meta_a), (label_b, meta_b))
    a, b = successes_by_seed(dir_a, meta_a), successes_by_seed(dir_b, meta_b)
    if a.keys() != b.keys():
        raise InputError(f"{run}: eval/{label_a}/ and eval/{label_b}/ were run on different episode seeds "
                         f"({len(a)} and {len(b)} episodes), so they are not paired; evaluate both with the same "
                         "eval.episodes and eval.seed")
    return RunPair(row, run, str(meta_a.get("training_hash")), schedule_name(meta_a), schedule_name(meta_b), len(a),
                   sum(a.values()), sum(b.values()), *discordant(a, b))


def schedule_name(meta: dict) -> str:
    schedule = meta.get("schedule")
    return str(schedule.get("name")) if isinstance(schedule, dict) else "?"


def row_tests(rows: list[list[str]], label_a: str, label_b: str) -> list[RowTest]:
    names = [r[0] for r in rows]
    if len(set(names)) != len(names):
        raise InputError(f"--row names repeat ({', '.join(names)}); give each recipe one --row")
    tests = [RowTest(name, [run_pair(name, Path(run), label_a, label_b) for run in runs]) for name, *runs in rows]
    for t, adjusted in zip(tests, holm([t.p for t in tests])):
        t.holm_p = adjusted
    return tests


def markdown(tests: list[RowTest], label_a: str, label_b: str) -> str:
    first = tests[0].pairs[0]
    lines = [f"The same weights evaluated two ways on the same episodes: A = eval/{label_a}/ ({first.schedule_a}), "
             f"B = eval/{label_b}/ ({first.schedule_b}); p: exact two-sided McNemar test.", "",
             "| row | run | A success | B success | only A | only B | p |", "|:--|:--|--:|--:|--:|--:|--:|"]
    for t in tests:
        for p in t.pairs:
            lines.append(f"| {t.row} | {p.run.name} | {p.a_successes}/{p.episodes} | {p.b_successes}/{p.episodes} | "
                         f"{p.only_a} | {p.only_b} | {p.p:.3g} |")
    lines += ["", "Combined over each row's runs: exact stratified McNemar test (pooled discordant episodes); "
              f"Holm-adjusted over these {len(tests)} rows.", "",
              "| row | runs | episodes | only A | only B | p | Holm p |", "|:--|--:|--:|--:|--:|--:|--:|"]
    for t in tests:
        lines.append(f"| {t.row} | {len(t.pairs)} | {t.total('episodes')} | {t.total('only_a')} | {t.total('only_b')} | "
                     f"{t.p:.3g} | {t.holm_p:.3g} |")
    return "\n".join(lines) + "\n"


def csv_rows(tests: list[RowTest], label_a: str, label_b: str) -> list[list[object]]:
    return [[t.row, str(p.run), p.training_hash, label_a, label_b, p.schedule_a, p.schedule_b, p.episodes,
             p.a_successes, p.b_successes, p.only_a, p.only_b, f"{p.p:.6g}"] for t in tests for p in t.pairs]


def combined_rows(tests: list[RowTest]) -> list[list[object]]:
    return [[t.row, " ".join(p.run.name for p in t.pairs), t.total("episodes"), t.total("a_successes"),
             t.total("b_successes"), t.total("only_a"), t.total("only_b"), f"{t.p:.6g}", f"{t.holm_p:.6g}"]
            for t in tests]


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m analysis.same_weights", description=__doc__.split("\n\n")[1])
    p.add_argument("--a", required=True, metavar="LABEL", help="the first evaluation, RUN_DIR/eval/LABEL/")
    p.add_argument("--b", required=True, metavar="LABEL", help="the second evaluation, RUN_DIR/eval/LABEL/")
    p.add_argument("--row", action="append", nargs="+", required=True, metavar="NAME_THEN_RUN_DIRS",
                   help="a recipe's name, then its run dirs (e.g. its training seeds); repeat for several")
    p.add_argument("--out", metavar="DIR", help=OUT_HELP.format("the first RUN_DIR"))
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if any(len(r) < 2 for r in args.row):
        raise InputError(f"--row {' '.join(next(r for r in args.row if len(r) < 2))} names no run dir; "
                         "give --row NAME RUN_DIR [RUN_DIR ...]")
    tests = row_tests(args.row, args.a, args.b)
    out = out_dir(args.out, Path(args.row[0][1]))
    md = out / "same_weights.md"
    atomic_write_text(md, markdown(tests, args.a, args.b))
    print(md.read_text(), end="")
    announce([md, write_csv(out / "same_weights.csv", CSV_HEADER, csv_rows(tests, args.a, args.b)),
              write_csv(out / "same_weights_combined.csv", COMBINED_HEADER, combined_rows(tests))])
    return 0


if __name__ == "__main__":
    cli(main)
