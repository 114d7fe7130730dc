"""From rows to jobs: one training per distinct training hash, one evaluation per row."""
from __future__ import annotations

import fnmatch
import hashlib
import json
import sys
from dataclasses import asdict, dataclass
from dataclasses import fields as dataclass_fields
from pathlib import Path

import yaml

from unifs.config import Spec, load_spec, training_hash
from unifs.config.fields import at_neutral
from unifs.errors import SpecError
from unifs.run_dirs import find_run_dir, is_trained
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
    processes: int = 1  # training processes under torchrun
    needs: str = ""  # training hash an evaluation waits for
    detail: str = ""  # what the job trains or evaluates, for the plan
    spec: Spec | None = None


def eval_hash(spec: Spec) -> str:
    """The evaluation's identity: its eval knobs, less those at their neutral value (as in the training
    hash), so that a knob added later leaves earlier evaluations' directories where they are."""
    fields = {f.name: getattr(spec.eval, f.name) for f in dataclass_fields(spec.eval)
              if f.name not in NOT_EVAL_IDENTITY and not at_neutral(f, getattr(spec.eval, f.name))}
    fields["intervals"] = spec.inference_intervals()
    return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:6]


def eval_section(spec: Spec) -> str:
    """The row's whole eval section as one override. `python -m unifs.evaluate RUN_DIR` starts from the spec
    the training saved, which keeps the eval.* its training command was given (`unifs.run ... eval.seed=S`);
    stating every knob makes the evaluation the row's, whatever command trained the run."""
    values = asdict(spec.eval)
    del values["label"]
    return "eval=" + yaml.safe_dump(values, default_flow_style=True, width=float("inf")).strip()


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
        spec = load_spec(row.experiment, list(row.overrides))
        h = training_hash(spec)
        run_dir = find_run_dir(runs_root, h)
        out.append(Planned(row, spec, h, run_dir, eval_dir_of(spec, run_dir)))
    return out


def select_rows(planned: list[Planned], patterns: list[str]) -> list[Planned]:
    """The rows whose label matches any of the glob patterns (e.g. 'baseline/lift/*'), in sweep order;
    no patterns: every row. A pattern that matches no row is an error, so that a typo runs nothing."""
    if not patterns:
        return planned
    labels = [p.row.label for p in planned]
    unmatched = [pat for pat in patterns if not any(fnmatch.fnmatchcase(label, pat) for label in labels)]
    if unmatched:
        raise SpecError(f"--rows {' '.join(unmatched)} matches no row of this sweep; its rows: {', '.join(labels)}")
    return [p for p in planned if any(fnmatch.fnmatchcase(p.row.label, pat) for pat in patterns)]


def schedule_text(intervals: list[int], name: str) -> str:
    return f"{name} [{', '.join(map(str, intervals))}]" if name and name != "custom" else f"[{', '.join(map(str, intervals))}]"


def training_detail(spec: Spec) -> str:
    """What a training trains, read off its spec (not off the row labels, which may name eval settings)."""
    c = spec.components
    parts = [name for name, on in (("FSA", c.fsa), ("LVI", c.lvi), ("MLS", c.mls)) if on]
    schedule = schedule_text(spec.training_intervals(), spec.schedule.name) if c.fsa else "every interval 1 (FSA off)"
    return (f"{spec.task.name}, model {spec.model.name}, {'+'.join(parts) or 'baseline'}, trains at {schedule}, "
            f"{spec.train.steps} steps, seed {spec.train.seed}")


def eval_detail(spec: Spec) -> str:
    from unifs.evaluate.runner import refresh_tag

    name = spec.eval.schedule or ("custom" if spec.eval.intervals else spec.schedule.name)
    schedule = schedule_text(spec.inference_intervals(), name) if spec.components.fsa else "every interval 1 (FSA off)"
    if spec.eval.refresh != "fixed":
        schedule = f"{spec.eval.refresh} refresh ({refresh_tag(spec)})"
    return f"{spec.eval.episodes} episodes at {schedule}, exec horizon {spec.eval.exec_horizon}"


def jobs_of(sweep: Sweep, planned: list[Planned]) -> tuple[list[Job], list[Job]]:
    trains: dict[str, Job] = {}
    evals = []
    for p in planned:
        if p.hash not in trains:
            trains[p.hash] = Job(
                kind="train", name=f"{p.row.train_label} ({p.hash})",
                command=[sys.executable, "-m", "unifs.train", str(p.row.experiment), *p.row.train_overrides, f"run.dir={p.run_dir}"],
                run_dir=p.run_dir, log=p.run_dir / "train.out", done=is_trained(p.run_dir), processes=p.spec.train.processes,
                detail=training_detail(p.spec), spec=p.spec,
            )
        evals.append(Job(
            kind="eval", name=p.row.label,
            command=[sys.executable, "-m", "unifs.evaluate", str(p.run_dir), eval_section(p.spec),
                     f"eval.label={p.eval_dir.name}"],
            run_dir=p.run_dir, log=p.eval_dir / "eval.out", done=(p.eval_dir / "eval.json").is_file(), needs=p.hash,
            detail=eval_detail(p.spec), spec=p.spec,
        ))
    return list(trains.values()), evals


def describe(trains: list[Job], evals: list[Job], estimates: dict[int, str] | None = None) -> str:
    """The plan, one line per job: state, kind, name, what it does, where; `estimates` (id(job) -> text)
    adds each job's expected time."""
    estimates = estimates or {}
    lines = [f"plan: {sum(not j.done for j in trains)} to train, {sum(not j.done for j in evals)} to evaluate, "
             f"{sum(j.done for j in trains)} trained and {sum(j.done for j in evals)} evaluated already"]
    for j in trains + evals:
        state = "done" if j.done else ("train" if j.kind == "train" else "evaluate")
        where = j.run_dir if j.kind == "train" else j.log.parent
        lines.append(f"  [{state:>8}] {j.kind:5} {j.name}: {j.detail}  -> {where}")
        if id(j) in estimates:
            lines.append(f"             {estimates[id(j)]}")
    return "\n".join(lines)
