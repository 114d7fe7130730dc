"""From rows to jobs: one training per distinct training hash, one evaluation per row."""
from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

from unifs.config import Spec, load_spec, training_hash
from unifs.run_dirs import is_trained
from unifs.sweep.expand import Row, Sweep

NOT_EVAL_IDENTITY = {"workers", "videos", "label"}  # eval fields that do not change the numbers


@dataclass
class Job:
    kind: str  # "train" | "eval"
    name: str  # what the user reads in the plan
    command: list[str]
    run_dir: Path
    log: Path
    done: bool
    gpus: int = 1
    needs: str = ""  # training hash an evaluation waits for


def eval_hash(spec: Spec) -> str:
    fields = {k: v for k, v in asdict(spec.eval).items() if k not in NOT_EVAL_IDENTITY}
    fields["intervals"] = spec.inference_intervals()
    return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:6]


def eval_dir_of(spec: Spec, run_dir: Path) -> Path:
    from unifs.evaluate.runner import eval_label

    return run_dir / "eval" / f"{eval_label(spec)}-{eval_hash(spec)}"


@dataclass
class Planned:
    row: Row
    spec: Spec
    hash: str
    run_dir: Path
    eval_dir: Path


def plan_rows(sweep: Sweep, runs_root: Path) -> list[Planned]:
    """Load and validate every row's spec first: a bad row fails the sweep before anything runs."""
    out = []
    for row in sweep.rows:
        spec = load_spec(sweep.base, list(row.overrides))
        h = training_hash(spec)
        run_dir = runs_root / h
        out.append(Planned(row, spec, h, run_dir, eval_dir_of(spec, run_dir)))
    return out


def jobs_of(sweep: Sweep, planned: list[Planned]) -> tuple[list[Job], list[Job]]:
    trains: dict[str, Job] = {}
    evals = []
    for p in planned:
        if p.hash not in trains:
            trains[p.hash] = Job(
                kind="train", name=f"{p.row.label} ({p.hash})",
                command=[sys.executable, "-m", "unifs.train", str(sweep.base), *p.row.train_overrides, f"run.dir={p.run_dir}"],
                run_dir=p.run_dir, log=p.run_dir / "train.out", done=is_trained(p.run_dir), gpus=p.spec.train.gpus,
            )
        evals.append(Job(
            kind="eval", name=p.row.label,
            command=[sys.executable, "-m", "unifs.evaluate", str(p.run_dir), *p.row.eval_overrides,
                     f"eval.label={p.eval_dir.name}"],
            run_dir=p.run_dir, log=p.eval_dir / "eval.out", done=(p.eval_dir / "eval.json").is_file(), needs=p.hash,
        ))
    return list(trains.values()), evals


def describe(trains: list[Job], evals: list[Job]) -> str:
    lines = [f"plan: {sum(not j.done for j in trains)} to train, {sum(not j.done for j in evals)} to evaluate, "
             f"{sum(j.done for j in trains)} trained and {sum(j.done for j in evals)} evaluated already"]
    for j in trains + evals:
        state = "done" if j.done else ("train" if j.kind == "train" else "evaluate")
        lines.append(f"  [{state:>8}] {j.kind:5} {j.name}  -> {j.run_dir}")
    return "\n".join(lines)
