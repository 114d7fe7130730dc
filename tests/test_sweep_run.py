"""The sweep runner for real, at micro size: resume after a kill, failures reported, results written."""
from __future__ import annotations

import csv
import os
import re
import signal
from pathlib import Path

import pytest

from model_helpers import sigint_delivered  # noqa: F401  (fixture)
from proc_helpers import PYTHON, finish, run, start, wait_for
import yaml

from analysis.io import load_results
from unifs.collect import ensure_dataset
from unifs.config import load_spec

ROOT = Path(__file__).resolve().parents[1]
MICRO = ["model=micro", "data.num_demos=0", "task.camera_size=16", "collect.episodes=2", "data.samples_per_traj=8",
         "train.trajectories_per_batch=2", "train.steps=2", "train.device=cpu", "eval.episodes=1", "eval.max_steps=8"]


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("data") / "lift16.hdf5"
    ensure_dataset(load_spec(ROOT / "experiments/unifs.yaml", MICRO + [f"data.path={path}"]))
    return path


def write_sweep(tmp_path: Path, demos: Path, rows: dict) -> Path:
    path = tmp_path / "mini.yaml"
    path.write_text(yaml.safe_dump({"name": "mini", "base": str(ROOT / "experiments/unifs.yaml"),
                                    "overrides": MICRO + [f"data.path={demos}"], "grid": {"row": rows}}, sort_keys=False))
    return path


def sweep_cmd(sweep: Path, tmp_path: Path) -> list[str]:
    return [PYTHON, "-m", "unifs.sweep", str(sweep), "--runs-dir", str(tmp_path / "runs"),
            "--out", str(tmp_path / "out" / "mini")]


def commands_run(runs: Path) -> int:
    """How many train/eval commands the runner started, from the '$ ...' lines of the job logs."""
    return sum(p.read_text().count("\n$ ") for p in runs.rglob("*.out"))


ROWS = {"baseline": ["components.fsa=false", "components.lvi=false", "components.mls=false"], "UniFS": []}


@pytest.mark.usefixtures("sigint_delivered")
def test_killed_sweep_restarts_without_redoing_finished_runs(demos, tmp_path):
    # the second training is long enough to be still running when the first one's trained.json is
    # seen, however loaded the machine: the kill always leaves work for the restart
    sweep = write_sweep(tmp_path, demos, {"baseline": ROWS["baseline"], "UniFS": ["train.steps=60"]})
    proc = start(sweep_cmd(sweep, tmp_path), merge=True)
    # the event itself: the first training has finished and the second one has started (its log
    # opens before the job); the bound only guards against a hang
    started = lambda: len(list((tmp_path / "runs").glob("*/train.out"))) == 2  # noqa: E731
    wait_for(lambda: bool(list((tmp_path / "runs").glob("*/trained.json"))) and started(),
             "the first training done and the second started", proc)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the runner and its running job
    stopped = finish(proc, timeout=120)
    stopped_output = stopped.stdout
    assert proc.returncode == 130, stopped_output[-3000:]
    finished = [p.parent.name for p in (tmp_path / "runs").glob("*/trained.json")]
    assert len(finished) == 1, stopped_output[-3000:]
    # Ctrl-C in its handler (130), in its imports (-2), or before it started (-15): stopped, not failed
    assert re.search(r"train UniFS \(\w+\): stopped \(exit (130|-2|-15)\), resumable", stopped_output), stopped_output
    assert "FAILED" not in stopped_output
    # a stopped sweep still writes its results: the finished training was evaluated before the next one started
    assert (tmp_path / "out" / "mini" / "results.md").read_text().startswith("1 of 2 rows evaluated.")
    before = commands_run(tmp_path / "runs")
    done = run(sweep_cmd(sweep, tmp_path), timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert f"{len(finished)} trained" in done.stdout
    for h in finished:  # finished trainings were not started again
        assert (tmp_path / "runs" / h / "train.out").read_text().count("\n$ ") == 1
    with open(tmp_path / "out" / "mini" / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["row"] for r in rows] == ["baseline", "UniFS"]
    assert all(r["episodes"] == "1" for r in rows)
    assert [r.row for r in load_results(tmp_path / "out" / "mini")] == ["baseline", "UniFS"]  # analysis reads it
    assert all(float(r["train_minutes"]) >= 0 and float(r["eval_minutes"]) > 0 for r in rows)  # measured, not blank
    assert "Measured compute: " in (tmp_path / "out" / "mini" / "results.md").read_text()
    after = commands_run(tmp_path / "runs")
    assert after > before
    again = run(sweep_cmd(sweep, tmp_path), timeout=300)
    assert again.returncode == 0 and "0 to train, 0 to evaluate" in again.stdout
    assert commands_run(tmp_path / "runs") == after  # everything done: nothing started


def test_a_failing_run_does_not_stop_the_others_and_fails_the_sweep(demos, tmp_path):
    sweep = write_sweep(tmp_path, demos, {"broken": ["data.num_demos=99"], "fine": []})  # the file has 2 demos
    proc = run(sweep_cmd(sweep, tmp_path), timeout=600)
    assert proc.returncode == 1, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "FAILED" in proc.stdout and "train.out" in proc.stderr
    with open(tmp_path / "out" / "mini" / "results.csv") as f:
        assert [r["row"] for r in csv.DictReader(f)] == ["fine"]


def test_dry_run_prints_the_plan_and_runs_nothing(demos, tmp_path):
    sweep = write_sweep(tmp_path, demos, ROWS)
    proc = run(sweep_cmd(sweep, tmp_path) + ["--dry-run"], timeout=120)
    assert proc.returncode == 0 and "2 to train, 2 to evaluate" in proc.stdout
    assert not (tmp_path / "runs").exists()


def fake_planned(tmp_path: Path, label: str, experiment: str, components: dict):
    """A sweep row of `experiment` with an eval.json as unifs.evaluate writes it: 1 of 2 episodes solved."""
    import json

    from unifs.config import training_hash
    from unifs.sweep.expand import Row
    from unifs.sweep.plan import Planned

    spec = load_spec(ROOT / experiment)
    out = tmp_path / label / "eval"
    out.mkdir(parents=True)
    (out / "eval.json").write_text(json.dumps({
        "task": "lift", "components": components, "schedule": {"name": "ratio_16x", "intervals": [1, 2, 4, 8, 16]},
        "exec_horizon": 4, "episodes": 2, "per_episode": [{"success": True}, {"success": False}], "success_rate": 0.5,
        "latency_ms": dict.fromkeys(("mean", "min", "max", "p50", "p95"), 10.0), "theoretical_speedup": 2.46,
        "weights": {}}))
    return Planned(Row(label, {"row": label}, (), ROOT / experiment), spec, training_hash(spec), tmp_path / label, out)


def test_results_carry_the_mls_weight_and_read_old_evaluations_as_the_mean(tmp_path: Path) -> None:
    """results.csv's mls_weight column from eval.json's components; an eval.json from before the knob
    (no mls_weight) trained the paper's mean, 1."""
    from unifs.sweep.results import write_results

    planned = [fake_planned(tmp_path, "w", "experiments/unifs_mls_w01.yaml",
                            {"fsa": True, "lvi": True, "mls": True, "mls_weight": 0.1}),
               fake_planned(tmp_path, "old", "experiments/unifs_mls_w01.yaml", {"fsa": True, "lvi": True, "mls": True})]
    rows = write_results(tmp_path, planned)
    assert [r["mls_weight"] for r in rows] == [0.1, 1.0]
    with open(tmp_path / "results.csv") as f:
        assert [r["mls_weight"] for r in csv.DictReader(f)] == ["0.1", "1.0"]
    assert [r.mls_weight for r in load_results(tmp_path)] == [0.1, 1.0]


def test_results_carry_the_ffr_phase_of_each_row_and_read_old_files_as_zero(tmp_path: Path) -> None:
    """results.csv's ffr_phase column from the row's resolved spec; a file without the column reads as zero."""
    from unifs.sweep.results import write_results

    components = {"fsa": True, "lvi": True, "mls": True, "mls_weight": 0.1}
    planned = [fake_planned(tmp_path, "phase", "experiments/unifs_mls_w01_phase.yaml", components),
               fake_planned(tmp_path, "zero", "experiments/unifs_mls_w01.yaml", components)]
    write_results(tmp_path, planned)
    with open(tmp_path / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["ffr_phase"] for r in rows] == ["sampled", "zero"]
    assert [r.ffr_phase for r in load_results(tmp_path)] == ["sampled", "zero"]
    with open(tmp_path / "results.csv", "w") as f:
        writer = csv.DictWriter(f, [k for k in rows[0] if k != "ffr_phase"], extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    assert [r.ffr_phase for r in load_results(tmp_path)] == ["zero", "zero"]
