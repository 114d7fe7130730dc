"""Sweep files: grid and zip expansion, labels, eval-only overrides share one training."""
from __future__ import annotations

from pathlib import Path
from subprocess import CompletedProcess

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


def test_command_line_overrides_apply_to_every_row_last(tmp_path, capsys):
    from unifs.sweep.__main__ import main

    path = sweep_file(tmp_path, overrides=["eval.episodes=3"], grid={"row": {"a": ["eval.seed=5"], "b": []}})
    s = load_sweep(path, ["eval.seed=110000", "train.seed=2"])
    assert [r.overrides[-2:] for r in s.rows] == [("eval.seed=110000", "train.seed=2")] * 2
    assert [p.spec.eval.seed for p in plan_rows(s, tmp_path / "runs")] == [110000, 110000]
    assert main([str(path), "eval.episodes=7", "--dry-run", "--runs-dir", str(tmp_path / "runs")]) == 0
    assert "eval  a: 7 episodes" in capsys.readouterr().out
    with pytest.raises(SpecError, match="did you mean 'train'"):
        plan_rows(load_sweep(path, ["trainn.seed=2"]), tmp_path / "runs")


def test_rows_option_runs_a_segment_of_the_sweep_and_refuses_a_pattern_matching_nothing(tmp_path, capsys):
    from unifs.sweep.__main__ import main

    path = sweep_file(tmp_path, grid={"row": {"a": ["components.mls=false"], "b": []},
                                      "seed": {"s0": "train.seed=0", "s1": "train.seed=1"}})
    dry = ["--dry-run", "--runs-dir", str(tmp_path / "runs")]
    assert main([str(path), "--rows", "a/*", "--rows", "b/s1", *dry]) == 0
    out = capsys.readouterr().out
    assert "4 rows, 3 chosen by --rows" in out and "3 to train, 3 to evaluate" in out
    assert "eval  a/s0" in out and "eval  a/s1" in out and "eval  b/s1" in out and "eval  b/s0" not in out
    with pytest.raises(SpecError, match=r"--rows c/\* matches no row of this sweep; its rows: a/s0, a/s1, b/s0, b/s1"):
        main([str(path), "--rows", "a/s0", "--rows", "c/*", *dry])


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


def test_an_evaluation_is_its_row_whatever_eval_knobs_the_run_was_trained_with(tmp_path):
    """unifs.evaluate starts from the run's saved spec, which keeps a training command's eval.* (here a
    seed, workers and episodes); the sweep's command must still give every row exactly its own eval section."""
    from dataclasses import replace

    from unifs.config import load_spec
    from unifs.config.load import dump_spec
    from unifs.evaluate.eval_spec import load_eval_spec

    s = load_sweep(sweep_file(tmp_path, overrides=["eval.episodes=3"], grid={"setting": {
        "fixed": ["eval.intervals=[1,1,1,1,1]"],
        "drift": ["eval.refresh=drift", "eval.drift_thresholds=[0,0.1,0.1,.inf,.inf]", "eval.max_intervals=[1,2,4,8,16]"]}}))
    planned = plan_rows(s, tmp_path / "runs")
    run_dir = planned[0].run_dir
    run_dir.mkdir(parents=True)
    (run_dir / "config.yaml").write_text(dump_spec(load_spec(BASE, ["eval.seed=777", "eval.workers=3", "eval.episodes=9"])))
    _, evals = jobs_of(s, planned)
    for job, p in zip(evals, planned):
        got = load_eval_spec(run_dir, job.command[4:])
        assert replace(got.eval, label="") == replace(p.spec.eval, label=""), p.row.label
        assert got.eval.seed == 1000 and got.eval.episodes == 3 and got.eval.label == p.eval_dir.name


def test_exclude_drops_the_combinations_that_match_an_entry(tmp_path):
    grid = {"row": {"a": [], "b": [], "c": []}, "task": {"lift": "task=lift", "stack": "task=stack"}}
    s = load_sweep(sweep_file(tmp_path, grid=grid, exclude=[{"row": "b", "task": "stack"}, {"row": "c"}]))
    assert [r.label for r in s.rows] == ["a/lift", "a/stack", "b/lift"]
    for bad, says in (([{"rows": "b"}], "names the axis 'rows'; axes: row, task"),
                      ([{"row": "d"}], "names row='d'; its values: a, b, c"), ({"row": "b"}, "expected a list")):
        with pytest.raises(SpecError, match=says):
            load_sweep(sweep_file(tmp_path, grid=grid, exclude=bad))


def test_an_axis_value_can_start_its_rows_from_another_experiment(tmp_path):
    from unifs.config import load_spec

    colors = str(ROOT / "experiments" / "unifs_lift_colors_grasp_w01_phase.yaml")
    no_mls = ["components.mls=false", "components.mls_weight=1.0"]
    s = load_sweep(sweep_file(tmp_path, grid={"row": {"base": no_mls, "UniFS": []},
                                              "task": {"lift": "task=lift", "colors": [f"base={colors}"]}}))
    assert [r.experiment for r in s.rows] == [Path(BASE), Path(colors)] * 2
    planned = plan_rows(s, tmp_path / "runs")
    assert planned[1].spec == load_spec(colors, no_mls)
    assert planned[3].spec == load_spec(colors)
    trains, _ = jobs_of(s, planned)
    assert trains[1].command[3] == colors and not any(a.startswith("base=") for a in trains[1].command)
    for grid, says in (({"a": {"x": "base=nowhere.yaml"}}, "a.x: base nowhere.yaml does not exist"),
                       ({"a": {"x": f"base={colors}"}, "b": {"y": f"base={colors}"}}, "a.x and b.y both set base=")):
        with pytest.raises(SpecError, match=says):
            load_sweep(sweep_file(tmp_path, grid=grid))


def test_shipped_sweeps_expand_and_validate(tmp_path):
    counts = {"smoke": (2, 4), "ablation": (16, 16), "seeds": (33, 33), "freq_ratio": (1, 9), "adaptive": (1, 353),
              "delay": (2, 10), "adaptive_lift_colors": (1, 17),
              "adaptive_phase": (1, 12)}
    for name, (n_train, n_eval) in counts.items():
        s = load_sweep(ROOT / "sweeps" / f"{name}.yaml")
        trains, evals = jobs_of(s, plan_rows(s, tmp_path / "runs"))
        assert (len(trains), len(evals)) == (n_train, n_eval), name


def nested_power_of_two_schedules(groups: int, top: int) -> set[tuple[int, ...]]:
    """Every [1, a1, ..., aK-1] with powers of two up to `top`, each dividing the next."""
    out = {(1,)}
    for _ in range(groups - 1):
        out = {s + (s[-1] * 2 ** k,) for s in out for k in range(top.bit_length()) if s[-1] * 2 ** k <= top}
    return out


def test_adaptive_sweep_is_every_fixed_schedule_the_drift_grid_and_random_controls(tmp_path):
    s = load_sweep(ROOT / "sweeps" / "adaptive.yaml")
    planned = plan_rows(s, tmp_path / "runs")
    trains, evals = jobs_of(s, planned)
    assert len(trains) == 1 and len(evals) == len(planned) == len({p.eval_dir for p in planned})
    by_mode: dict[str, list] = {}
    for p in planned:
        by_mode.setdefault(p.spec.eval.refresh, []).append(p)
    fixed = [tuple(p.spec.inference_intervals()) for p in by_mode["fixed"]]
    assert len(fixed) == len(set(fixed))
    powers = nested_power_of_two_schedules(5, 128)
    assert len(powers) == 330 and powers <= set(fixed)  # every one, from 1x to 128x
    named = {tuple(yaml.safe_load(f.read_text())["schedule"]["intervals"]) for f in (ROOT / "experiments" / "schedule").glob("*.yaml")}
    assert set(fixed) == powers | named  # and the named ones (ratio_24x is not a power of two)
    drift, random = by_mode["drift"], by_mode["random"]
    thresholds = {p.spec.eval.drift_thresholds[1] for p in drift}
    maxima = {tuple(p.spec.eval.max_intervals) for p in drift + random}
    assert len(thresholds) >= 5 and len(drift) == len(thresholds) * len(maxima)
    assert maxima == {(1, 2, 4, 8, 16), (1, 8, 32, 64, 128)} and len(random) >= 2 * len(maxima)
    assert all(len(set(p.spec.eval.drift_thresholds[1:])) == 1 for p in drift)
    assert all(p.spec.eval.episodes == 50 and p.spec.eval.seed == planned[0].spec.eval.seed for p in planned)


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


def row(label, fsa, ratio, mls_weight=1.0, ffr_phase="zero"):
    """One row of results.csv, as run_analysis reads it."""
    return {"row": label, "task": "lift", "train_seed": 0, "fsa": fsa, "lvi": fsa, "mls": fsa, "ratio": ratio,
            "mls_weight": mls_weight, "ffr_phase": ffr_phase}


def test_analysis_follows_what_the_rows_vary(monkeypatch, tmp_path):
    """An ablation table only where rows differ in components; the frequency-ratio curve where only ratios do."""
    from unifs.sweep import __main__ as sweep_main

    ran = []
    monkeypatch.setattr(sweep_main.subprocess, "run", lambda cmd, **kw: ran.append(cmd[2]) or CompletedProcess(cmd, 0))

    sweep_main.run_analysis(tmp_path, [row(f"{r}x", "true", r) for r in (1, 2, 4)])  # freq_ratio: one training
    assert ran == ["analysis.freq_ratio", "analysis.paired"]
    ran.clear()
    sweep_main.run_analysis(tmp_path, [row("baseline", "false", 1), row("UniFS", "true", 16)])
    assert ran == ["analysis.ablation_table", "analysis.paired"]  # ratios differ too, but across methods: no curve
    ran.clear()
    sweep_main.run_analysis(tmp_path, [row("UniFS", "true", 16), row("UniFS-w0.1", "true", 8, mls_weight=0.1)])
    assert ran == ["analysis.ablation_table", "analysis.paired"]  # another MLS weight is another method
    ran.clear()
    sweep_main.run_analysis(tmp_path, [row("UniFS", "true", 16), row("UniFS-phase", "true", 8, ffr_phase="sampled")])
    assert ran == ["analysis.ablation_table", "analysis.paired"]  # so are sampled FFR phases
    ran.clear()
    adaptive = [{**row("fixed", "true", 16), "refresh": "fixed"}, {**row("drift", "true", 16), "refresh": "drift"},
                {**row("fixed1", "true", 1), "refresh": "fixed"}]
    sweep_main.run_analysis(tmp_path, adaptive)
    assert ran == ["analysis.frontier", "analysis.paired"]  # drift rows are no ratio: no frequency-ratio curve


def test_a_failed_analysis_is_named_and_returned(monkeypatch, tmp_path, capsys):
    """An analysis that exits non-zero is reported with its rerun command, so the sweep can exit 1."""
    from unifs.sweep import __main__ as sweep_main

    monkeypatch.setattr(sweep_main.subprocess, "run", lambda cmd, **kw: CompletedProcess(
        cmd, 0 if cmd[2] == "analysis.paired" else 2, stderr="results.csv: no column 'ratio'"))
    rows = [row("baseline", "false", 16), row("UniFS", "true", 16)]
    assert sweep_main.run_analysis(tmp_path, rows) == ["analysis.ablation_table"]
    err = capsys.readouterr().err
    assert "analysis.ablation_table FAILED (exit 2): results.csv: no column 'ratio'" in err
    assert f"python -m analysis.ablation_table {tmp_path}" in err


def test_jobs_ended_by_ctrl_c_or_sigterm_are_stopped_others_failed(tmp_path):
    from unifs.sweep.__main__ import outcome

    job = Job(kind="train", name="UniFS (abc)", command=["python"], run_dir=tmp_path, log=tmp_path / "train.out", done=False)
    assert outcome(job, 0) == "ok"
    for rc in (130, -2, -15):
        assert outcome(job, rc).startswith(f"stopped (exit {rc}), resumable")
    for rc in (1, 2, -9):
        assert outcome(job, rc) == f"FAILED (exit {rc}), log: {tmp_path / 'train.out'}"


# -- one naming of run directories; the dry run's plan ----------------------------------------

def measured_run(root: Path, name: str, overrides: list[str], train_seconds: float | None = None,
                 eval_seconds: float | None = None, episodes: int = 50) -> Path:
    """A run directory as `make run` leaves it: config.yaml, trained.json, one eval.json (no weights)."""
    import json

    from unifs.config import dump_spec, load_spec

    spec = load_spec(BASE, overrides)
    run_dir = root / name
    (run_dir / "eval" / "train-h4").mkdir(parents=True)
    spec.run.dir = str(run_dir)
    (run_dir / "config.yaml").write_text(dump_spec(spec))
    if train_seconds is not None:
        (run_dir / "trained.json").write_text(json.dumps({"step": spec.train.steps, "train_seconds": train_seconds}))
    if eval_seconds is not None:
        (run_dir / "eval" / "train-h4" / "eval.json").write_text(json.dumps(
            {"eval_seconds": eval_seconds, "workers": 1, "per_episode": [{"success": True}] * episodes}))
    return run_dir


def test_make_run_and_every_sweep_name_a_run_the_same_way(tmp_path):
    from unifs.config import load_spec, training_hash
    from unifs.run_dirs import run_dir_of

    spec = load_spec(BASE)
    h = training_hash(spec)
    assert run_dir_of(spec) == Path("runs") / h  # what make run / python -m unifs.train train into
    s = load_sweep(ROOT / "sweeps" / "freq_ratio.yaml")
    assert {p.run_dir for p in plan_rows(s, tmp_path)} == {tmp_path / h}  # where the sweep looks
    legacy = measured_run(tmp_path, f"unifs-{h}", [], train_seconds=1628.0)  # the older runs/unifs-<hash>
    assert run_dir_of(spec, tmp_path) == legacy
    trains, evals = jobs_of(s, plan_rows(s, tmp_path))
    assert [(j.run_dir, j.done) for j in trains] == [(legacy, True)]  # found: nothing to train again
    assert all(j.run_dir == legacy for j in evals)


def test_migrate_renames_older_run_directories_after_checking_their_hash(tmp_path):
    from unifs.config import load_spec, training_hash
    from unifs.run_dirs import main, migrate

    h = training_hash(load_spec(BASE))
    measured_run(tmp_path, f"unifs-{h}", [])
    measured_run(tmp_path, "old-0123456789ab", [])  # its name says another hash than its spec has
    (tmp_path / "probe-b4k8").mkdir()  # not of the older naming: untouched
    assert migrate(tmp_path, dry_run=True) == [
        f"left {tmp_path}/old-0123456789ab: its spec now has training hash {h}, not 0123456789ab "
        f"(compare: python -m unifs.config {tmp_path}/old-0123456789ab --hash)",
        f"would move {tmp_path}/unifs-{h} -> {tmp_path}/{h}"]
    assert main(["migrate", "--runs-dir", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [h, "old-0123456789ab", "probe-b4k8"]
    assert load_spec(tmp_path / h).run.dir == str(tmp_path / h)  # the moved run trains and evaluates in place


def test_dry_run_labels_jobs_by_what_they_do_and_estimates_from_measured_jobs(tmp_path, capsys):
    from unifs.config import load_spec, training_hash
    from unifs.sweep.__main__ import main
    from unifs.sweep.estimate import forecast

    # measured elsewhere: a training of the same shape (another seed) and an evaluation of the same task
    measured_run(tmp_path, "seed1", ["train.seed=1"], train_seconds=1600.0, eval_seconds=100.0)
    assert main([str(ROOT / "sweeps" / "freq_ratio.yaml"), "--dry-run", "--runs-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    h = training_hash(load_spec(BASE))
    assert f"[   train] train unifs ({h}): lift, model tiny, FSA+LVI+MLS, trains at ratio_16x [1, 2, 4, 8, 16], " \
           "8000 steps, seed 0" in out  # not labelled by its first row, 1x
    assert "eval  1x: 50 episodes at ratio_1x [1, 1, 1, 1, 1], exec horizon 4" in out
    assert "~ 26.7 min: 0.200 s/step x 8000 steps, measured by 1 trained run(s) of the same shape: seed1" in out
    assert "~ 1.7 min: 2.0 s/episode x 50 episodes / 1 worker(s)" in out
    # 1600 s of training + 9 evaluations of 100 s
    assert "estimate: ~ 41.7 min wall with 1 job(s) at a time: 26.7 min of training (1 of 1 jobs timed) + " \
           "15.0 min of evaluation (9 of 9 jobs timed)" in out
    assert "results: sweeps_out/freq_ratio/results.csv" in out
    s = load_sweep(ROOT / "sweeps" / "freq_ratio.yaml")
    trains, evals = jobs_of(s, plan_rows(s, tmp_path))
    assert "~ 20.8 min wall with 2 job(s) at a time" in forecast(trains, evals, 2, tmp_path)[1]
    assert not (tmp_path / h).exists()  # a dry run writes nothing


def test_a_training_is_timed_only_by_runs_whose_steps_cost_the_same():
    """A 1x warm-up or sampled FFR phases run other steps; another seed runs the same ones."""
    from unifs.config import load_spec
    from unifs.sweep.estimate import train_shape

    base = train_shape(load_spec(BASE))
    assert train_shape(load_spec(BASE, ["train.seed=3"])) == base
    assert train_shape(load_spec(BASE, ["train.interval1_steps=500"])) != base
    assert train_shape(load_spec(BASE, ["train.ffr_phase=sampled"])) != base


def test_dry_run_lists_the_demo_collections_and_says_when_nothing_is_timed(tmp_path, capsys):
    from unifs.sweep.__main__ import main

    sweep = sweep_file(tmp_path, name="s", grid={"seed": {"s0": "train.seed=0", "s1": "train.seed=1"}},
                       overrides=["task=stack", "collect.out=" + str(tmp_path / "demos.hdf5")])
    assert main([str(sweep), "--dry-run", "--runs-dir", str(tmp_path / "runs"), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "train s0 (" in out and "train s1 (" in out and "stack, model tiny, FSA+LVI+MLS" in out
    assert f"{tmp_path / 'demos.hdf5'}: 100 scripted stack demos, collected by the first training that needs them " \
           "(2 training(s) train on them)" in out
    assert "estimate: unknown: none of the 4 job(s) to run has a measured job like it" in out
    assert f"results: {tmp_path / 'o' / 'results.csv'}" in out


def test_make_passes_exp_name_and_args_on(tmp_path):
    import shutil
    import subprocess

    if not shutil.which("make"):
        pytest.skip("no make")
    stamp = tmp_path / "installed"
    stamp.touch()  # the install steps count as done: make -n then prints only the command itself

    def dry(*args: str) -> str:
        proc = subprocess.run(["make", "-n", *args, f"STAMP={stamp}", f"LIBERO_STAMP={stamp}"], cwd=ROOT,
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        return proc.stdout

    assert "-m unifs.run experiments/unifs_mls_w01_phase.yaml collect.workers=2" in dry("run", "ARGS=collect.workers=2")
    assert "-m unifs.run experiments/unifs.yaml" in dry("run", "EXP=unifs")
    assert "-m unifs.run experiments/baseline.yaml" in dry("run", "EXP=baseline")
    assert "-m unifs.sweep sweeps/ablation.yaml --jobs 2" in dry("sweep", "NAME=ablation", "ARGS=--jobs 2")
    assert "-m pytest tests -k config" in dry("test", "ARGS=-k config")
