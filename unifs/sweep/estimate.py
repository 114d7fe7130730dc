"""How long a sweep's plan will take, from the job times measured by runs already on disk.

A training is timed by trained runs of the same shape (model, components, training schedule, batch,
cameras, device: what sets the time of a step) as their `train_seconds` over their steps, or, when
it resumes, by its own train_log.csv. An evaluation is timed by evaluations of the same model, task,
episode length and exec horizon, as their `eval_seconds` per episode and worker. Jobs with nothing
like them measured are counted as untimed, never guessed.
"""
from __future__ import annotations

import csv
import dataclasses
import json
import statistics
from dataclasses import dataclass, field
from pathlib import Path

from unifs.config import Spec, load_spec
from unifs.errors import SpecError
from unifs.run_dirs import CONFIG, TRAIN_LOG, TRAINED
from unifs.sweep.plan import Job


def train_shape(spec: Spec) -> str:
    """What decides the time of a training step."""
    return json.dumps({"model": dataclasses.asdict(spec.model), "components": dataclasses.asdict(spec.components),
                       "intervals": spec.training_intervals(), "batch": spec.train.trajectories_per_batch,
                       "samples": spec.data.samples_per_traj, "ffr": spec.train.ffr, "cameras": spec.task.cameras,
                       "interval1_steps": spec.train.interval1_steps, "ffr_phase": spec.train.ffr_phase,
                       "camera_size": spec.task.camera_size, "device": spec.train.device, "processes": spec.train.processes},
                      sort_keys=True)


def eval_shape(spec: Spec) -> str:
    """What decides the time of an evaluation episode (beside how often the policy succeeds)."""
    return json.dumps({"model": dataclasses.asdict(spec.model), "task": spec.task.name,
                       "max_steps": spec.eval.max_steps or spec.task.horizon, "exec_horizon": spec.eval.exec_horizon,
                       "device": spec.train.device}, sort_keys=True)


@dataclass
class Measurements:
    """Seconds per training step and per evaluation episode (one worker), by shape, with where each came from."""

    step_seconds: dict[str, list[tuple[float, str]]] = field(default_factory=dict)
    episode_seconds: dict[str, list[tuple[float, str]]] = field(default_factory=dict)


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def measure(runs_root: Path) -> Measurements:
    """Every timed training and evaluation under runs_root."""
    found = Measurements()
    for run_dir in sorted(runs_root.glob("*/")) if runs_root.is_dir() else []:
        if not (run_dir / CONFIG).is_file():
            continue
        try:
            spec = load_spec(run_dir)
        except SpecError:  # a run from an older schema: not comparable
            continue
        trained = read_json(run_dir / TRAINED) or {}
        if trained.get("train_seconds") and trained.get("step"):
            found.step_seconds.setdefault(train_shape(spec), []).append(
                (trained["train_seconds"] / trained["step"], str(run_dir)))
        for ev_path in sorted(run_dir.glob("eval/*/eval.json")):
            ev = read_json(ev_path) or {}
            episodes = len(ev.get("per_episode") or [])
            if ev.get("eval_seconds") and episodes and not ev.get("untrained"):
                per_episode = ev["eval_seconds"] * max(1, int(ev.get("workers") or 1)) / episodes
                found.episode_seconds.setdefault(eval_shape(spec), []).append((per_episode, str(ev_path.parent)))
    return found


def own_progress(run_dir: Path) -> tuple[int, float] | None:
    """(last logged step, median seconds per step) of a training that has started, from its train_log.csv."""
    try:
        with open(run_dir / TRAIN_LOG, newline="") as f:
            rows = [r for r in csv.DictReader(f) if r.get("step") and r.get("step_s")]
    except OSError:
        return None
    if not rows:
        return None
    return int(rows[-1]["step"]), statistics.median(float(r["step_s"]) for r in rows)


def sources(items: list[tuple[float, str]]) -> str:
    names = [Path(s).name if Path(s).parent.name != "eval" else f"{Path(s).parent.parent.name}/eval/{Path(s).name}"
             for _, s in items]
    return ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")


def job_seconds(job: Job, found: Measurements) -> tuple[float | None, str]:
    """(expected seconds or None, how it was estimated) of a job not done yet."""
    spec = job.spec
    if job.kind == "train":
        progress = own_progress(job.run_dir)
        if progress:
            step, per_step = progress
            left = max(0, spec.train.steps - step)
            return left * per_step, f"{per_step:.3f} s/step x {left} steps left, from its own {TRAIN_LOG} (resumes at step {step})"
        same = found.step_seconds.get(train_shape(spec), [])
        if same:
            per_step = statistics.mean(s for s, _ in same)
            return per_step * spec.train.steps, (f"{per_step:.3f} s/step x {spec.train.steps} steps, measured by "
                                                 f"{len(same)} trained run(s) of the same shape: {sources(same)}")
        return None, "not timed: no trained run of its shape (model, components, schedule, batch) measured yet"
    same = found.episode_seconds.get(eval_shape(spec), [])
    if same:
        per_episode = statistics.mean(s for s, _ in same)
        workers = max(1, spec.eval.workers)
        return per_episode * spec.eval.episodes / workers, (
            f"{per_episode:.1f} s/episode x {spec.eval.episodes} episodes / {workers} worker(s), measured by "
            f"{len(same)} evaluation(s) of the same model, task and episode length: {sources(same)}")
    return None, "not timed: no evaluation of its model, task and episode length measured yet"


def minutes(seconds: float) -> str:
    return f"{seconds / 60:.1f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"


def collections(trains: list[Job]) -> list[str]:
    """The demo files the trainings to run will collect first: one line per missing file."""
    from unifs.collect.settings import dataset_path  # the demo file's name only: nothing of the simulator

    files: dict[Path, list[Job]] = {}
    for job in trains:
        if not job.done and not (job.run_dir / TRAIN_LOG).is_file():
            path = dataset_path(job.spec)
            if not path.exists():
                files.setdefault(path, []).append(job)
    return [f"  {path}: {jobs[0].spec.collect.episodes} scripted {jobs[0].spec.task.name} demos, collected by the "
            f"first training that needs them ({len(jobs)} training(s) train on them)" for path, jobs in files.items()]


def forecast(trains: list[Job], evals: list[Job], parallel: int, runs_root: Path) -> tuple[dict[int, str], str]:
    """(per-job estimate lines by id(job), the summary: demo collections and the expected wall time)."""
    found = measure(runs_root)
    per_job, totals = {}, {"train": [], "eval": []}
    untimed = {"train": 0, "eval": 0}
    for job in [j for j in trains + evals if not j.done]:
        seconds, how = job_seconds(job, found)
        per_job[id(job)] = (f"~ {minutes(seconds)}: " if seconds is not None else "") + how
        if seconds is None:
            untimed[job.kind] += 1
        else:
            totals[job.kind].append(seconds)
    lines = []
    demos = collections(trains)
    if demos:
        lines += ["demos to collect first (collection times are not recorded by any file; docs/benchmarks.md "
                  "has measured rates per task):", *demos]
    phases = []
    for kind, word in (("train", "training"), ("eval", "evaluation")):
        todo = len(totals[kind]) + untimed[kind]
        if not todo:
            continue
        spread = (max(totals[kind], default=0.0) if parallel == 0 else sum(totals[kind]) / parallel)
        phases.append((spread, f"{minutes(spread)} of {word} ({len(totals[kind])} of {todo} jobs timed)"))
    if not any(totals.values()) and any(untimed.values()):
        lines.append(f"estimate: unknown: none of the {sum(untimed.values())} job(s) to run has a measured job like it "
                     "under this runs directory" + ("; plus the demo collections" if demos else ""))
    elif phases:
        at_once = "every job at once" if parallel == 0 else f"{parallel} job(s) at a time"
        text = " + ".join(p for _, p in phases)
        missing = sum(untimed.values())
        lines.append(f"estimate: ~ {minutes(sum(s for s, _ in phases))} wall with {at_once}: {text}"
                     + (f"; {missing} job(s) untimed, not counted" if missing else "")
                     + ("; plus the demo collections" if demos else ""))
    else:
        lines.append("estimate: nothing to run")
    return per_job, "\n".join(lines)
