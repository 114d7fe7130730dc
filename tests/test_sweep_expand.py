"""Sweep files: grid and zip expansion, labels, eval-only overrides share one training."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from unifs.errors import SpecError
from unifs.sweep.expand import load_sweep
from unifs.sweep.plan import Job, jobs_of, plan_rows

ROOT = Path(__file__).resolve().parents[1]
BASE = str(ROOT / "experiments" / "unifs.yaml")


def sweep_file(tmp_path: Path, **data) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"base": BASE, **data}, sort_keys=False))
    return path


def test_grid_crosses_axes_in_order(tmp_path):
    s = load_sweep(sweep_file(tmp_path, overrides=["eval.episodes=3"], grid={
        "row": {"a": ["components.mls=false"], "b": []}, "task": {"lift": "task=lift", "stack": "task=stack"}}))
    assert [r.label for r in s.rows] == ["a/lift", "a/stack", "b/lift", "b/stack"]
    assert s.rows[0].overrides == ("eval.episodes=3", "components.mls=false", "task=lift")
    assert s.rows[3].axes == {"row": "b", "task": "stack"}


def test_zip_pairs_axes_and_combines_with_grid(tmp_path):
    s = load_sweep(sweep_file(tmp_path, grid={"task": {"lift": "task=lift", "stack": "task=stack"}},
                              zip={"seed": {"s0": "train.seed=0", "s1": "train.seed=1"},
                                   "lr": {"lo": "train.lr=1e-4", "hi": "train.lr=1e-3"}}))
    assert [r.label for r in s.rows] == ["lift/s0/lo", "lift/s1/hi", "stack/s0/lo", "stack/s1/hi"]


def test_zip_axes_of_unequal_length_are_refused(tmp_path):
    with pytest.raises(SpecError, match="same number of values"):
        load_sweep(sweep_file(tmp_path, zip={"a": {"x": "train.seed=0"}, "b": {"y": "train.seed=1", "z": "train.seed=2"}}))


def test_bad_sweep_files_name_the_problem(tmp_path):
    with pytest.raises(SpecError, match=r"unknown key\(s\) \['gird'\]"):
        load_sweep(sweep_file(tmp_path, gird={}))
    with pytest.raises(SpecError, match="expected an override string or a list"):
        load_sweep(sweep_file(tmp_path, grid={"a": {"x": 3}}))
    path = tmp_path / "nobase.yaml"
    path.write_text("grid: {}\n")
    with pytest.raises(SpecError, match="'base'.*is required"):
        load_sweep(path)


def test_bad_row_fails_the_plan_before_anything_runs(tmp_path):
    s = load_sweep(sweep_file(tmp_path, grid={"row": {"ok": [], "bad": "trainn.steps=3"}}))
    with pytest.raises(SpecError, match="did you mean 'train'"):
        plan_rows(s, tmp_path / "runs")


def test_eval_only_rows_share_one_training(tmp_path):
    s = load_sweep(ROOT / "sweeps" / "freq_ratio.yaml")
    planned = plan_rows(s, tmp_path / "runs")
    trains, evals = jobs_of(s, planned)
    assert len(trains) == 1 and len(evals) == 9
    assert len({p.eval_dir for p in planned}) == 9
    assert [p.spec.inference_intervals()[-1] for p in planned] == [1, 2, 4, 8, 16, 24, 32, 64, 128]
    assert not any(arg.startswith("eval.") for arg in trains[0].command)  # training never sees eval-only keys


def test_shipped_sweeps_expand_and_validate(tmp_path):
    counts = {"smoke": (2, 4), "ablation": (16, 16), "seeds": (36, 36), "freq_ratio": (1, 9)}
    for name, (n_train, n_eval) in counts.items():
        s = load_sweep(ROOT / "sweeps" / f"{name}.yaml")
        trains, evals = jobs_of(s, plan_rows(s, tmp_path / "runs"))
        assert (len(trains), len(evals)) == (n_train, n_eval), name


def test_progress_eta_times_each_kind_by_its_own_jobs(capsys):
    from unifs.sweep.__main__ import Progress
    from unifs.sweep.plan import Job

    def job(kind: str, name: str) -> Job:
        return Job(kind=kind, name=name, command=[], run_dir=Path("runs/x"), log=Path("runs/x/log"), done=False)

    jobs = [job("train", "a"), job("eval", "1"), job("eval", "2"), job("eval", "3")]
    progress = Progress(jobs)
    progress(jobs[0], 0, 1800.0)  # a 30-min training says nothing about how long an evaluation takes
    assert "ETA for the rest 0.0 min + 3 eval not yet timed" in capsys.readouterr().out
    progress(jobs[1], 0, 120.0)
    assert "[2/4] eval 1: ok in 120 s; ETA for the rest 4.0 min" in capsys.readouterr().out
    progress(jobs[2], 1, 60.0)
    out = capsys.readouterr().out
    assert "FAILED (exit 1)" in out and "ETA for the rest 1.5 min" in out and progress.failed == [jobs[2]]

    two_at_once = Progress(jobs, parallel=2)
    two_at_once(jobs[1], 0, 120.0)  # 2 evaluations and 1 training left, two at a time: one wave each
    assert "ETA for the rest 2.0 min + 1 train not yet timed" in capsys.readouterr().out


def test_analysis_follows_what_the_rows_vary(monkeypatch, tmp_path):
    """An ablation table only where rows differ in components; the frequency-ratio curve where only ratios do."""
    from unifs.sweep import __main__ as sweep_main

    ran = []
    monkeypatch.setattr(sweep_main.subprocess, "run", lambda cmd, **kw: ran.append(cmd[2]) or type("P", (), {"returncode": 0})())

    def row(label, fsa, ratio):
        return {"row": label, "task": "lift", "train_seed": 0, "fsa": fsa, "lvi": fsa, "mls": fsa, "ratio": ratio}

    sweep_main.run_analysis(tmp_path, [row(f"{r}x", "true", r) for r in (1, 2, 4)])  # freq_ratio: one training
    assert ran == ["analysis.freq_ratio", "analysis.paired"]
    ran.clear()
    sweep_main.run_analysis(tmp_path, [row("baseline", "false", 1), row("UniFS", "true", 16)])
    assert ran == ["analysis.ablation_table", "analysis.paired"]  # ratios differ too, but across methods: no curve


def test_jobs_ended_by_ctrl_c_or_sigterm_are_stopped_others_failed(tmp_path):
    from unifs.sweep.__main__ import outcome

    job = Job(kind="train", name="UniFS (abc)", command=["python"], run_dir=tmp_path, log=tmp_path / "train.out", done=False)
    assert outcome(job, 0) == "ok"
    for rc in (130, -2, -15):
        assert outcome(job, rc).startswith(f"stopped (exit {rc}), resumable")
    for rc in (1, 2, -9):
        assert outcome(job, rc) == f"FAILED (exit {rc}), log: {tmp_path / 'train.out'}"
