"""End to end at micro size: collect -> train -> checkpoint -> resume -> evaluate; NaN; DDP."""
from __future__ import annotations

import csv
import json
import os
import re
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from proc_helpers import PYTHON, child_env, finish, run, start, wait_for
from unifs.collect import ensure_dataset
from unifs.config import load_spec
from unifs.data.digest import content_digest
from unifs.errors import RunFailed, SpecError
from unifs.evaluate import snapshots
from unifs.evaluate.runner import evaluate
from unifs.machine import machine
from unifs.run_dirs import CHECKPOINT, claim_run_dir, training_lock
from unifs.train import loop

ROOT = Path(__file__).resolve().parents[1]
UNIFS = str(ROOT / "experiments/unifs.yaml")
MICRO = ["model=micro", "data.num_demos=0", "task.camera_size=16", "collect.episodes=2", "data.samples_per_traj=8",
         "train.trajectories_per_batch=2", "train.warmup_steps=1", "train.log_every=1", "train.device=cpu"]


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("data") / "lift16.hdf5"
    ensure_dataset(load_spec(UNIFS, MICRO + [f"data.path={path}"]))
    return path


def spec_for(demos: Path, run_dir: Path, *extra: str):
    return load_spec(UNIFS, MICRO + [f"data.path={demos}", f"run.dir={run_dir}", *extra])


def train_run(spec) -> Path:
    run_dir = claim_run_dir(spec)
    loop.train(spec, run_dir)
    return run_dir


def weights(run_dir: Path) -> dict[str, torch.Tensor]:
    return torch.load(run_dir / CHECKPOINT, weights_only=False)["model"]


def log_rows(run_dir: Path) -> list[dict]:
    with open(run_dir / "train_log.csv") as f:
        return list(csv.DictReader(f))


def test_interrupted_training_resumes_to_the_same_weights(demos, tmp_path, monkeypatch):
    """SIGTERM (or Ctrl-C) lands in the middle of step 3, its batch drawn, its update not yet made:
    the step finishes, the checkpoint holds 3 whole steps, and the resumed run ends bit-identical."""
    import signal

    from unifs.model.policy import UniFSPolicy

    whole = train_run(spec_for(demos, tmp_path / "whole", "train.steps=6", "train.checkpoint_every=100"))
    spec = spec_for(demos, tmp_path / "cut", "train.steps=6", "train.checkpoint_every=100")
    real_loss, calls = UniFSPolicy.loss, []

    def sigterm_in_third_forward(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            os.kill(os.getpid(), signal.SIGTERM)
        return real_loss(self, *args, **kwargs)

    monkeypatch.setattr(UniFSPolicy, "loss", sigterm_in_third_forward)
    with pytest.raises(KeyboardInterrupt):
        train_run(spec)
    stopped = torch.load(tmp_path / "cut" / CHECKPOINT, weights_only=False)
    assert stopped["step"] == 3 and stopped["machines"] == [machine()]
    other = {**machine(), "cpu": {"name": "another CPU"}}  # as if the first part had trained elsewhere
    torch.save({**stopped, "machines": [other]}, tmp_path / "cut" / CHECKPOINT)
    monkeypatch.setattr(UniFSPolicy, "loss", real_loss)
    cut = train_run(spec_for(demos, tmp_path / "cut", "train.steps=6", "train.checkpoint_every=100"))
    # the training time goes on from the checkpoint's: at least the stopped part plus the resumed steps
    resumed_steps = sum(float(r["step_s"]) for r in log_rows(cut)[3:])
    assert torch.load(cut / CHECKPOINT, weights_only=False)["train_seconds"] >= stopped["train_seconds"] + resumed_steps
    a, b = weights(whole), weights(cut)
    assert all(torch.equal(a[k], b[k]) for k in a), "resumed run diverged from the uninterrupted one"
    ema_a, ema_b = (torch.load(r / CHECKPOINT, weights_only=False)["ema"] for r in (whole, cut))
    assert all(torch.equal(ema_a[k], ema_b[k]) for k in ema_a), "the weight average did not resume exactly"
    assert [r["step"] for r in log_rows(cut)] == ["1", "2", "3", "4", "5", "6"]
    assert json.loads((whole / "trained.json").read_text())["machines"] == [machine()]
    assert json.loads((cut / "trained.json").read_text())["machines"] == [other, machine()]  # each machine once
    assert json.loads((cut / "trained.json").read_text())["demos"] == {str(demos): content_digest(demos)}
    assert [r["loss"] for r in log_rows(cut)] == [r["loss"] for r in log_rows(whole)]
    assert set(log_rows(cut)[0]) >= {"step", "loss", "level_0", "level_4", "lr", "step_s", "samples_per_s"}


def test_a_checkpoint_trained_on_other_demos_refuses_to_resume(demos, tmp_path):
    """As if the demo file had been collected again, with other contents, since the checkpoint."""
    spec = spec_for(demos, tmp_path / "run", "train.steps=4", "train.checkpoint_every=2")
    run_dir = train_run(spec)
    ckpt = torch.load(run_dir / CHECKPOINT, weights_only=False)
    assert ckpt["demos"] == {str(demos): content_digest(demos)}
    torch.save({**ckpt, "step": 2, "demos": {str(demos): "0123456789abcdef"}}, run_dir / CHECKPOINT)
    (run_dir / "trained.json").unlink()
    with pytest.raises(RunFailed, match=rf"{re.escape(str(demos))} \(content digest 0123456789abcdef then, "
                                        rf"{content_digest(demos)} now\).*delete the checkpoint"):
        loop.train(spec, run_dir)


def test_interval1_steps_train_every_group_at_every_position_first(demos, tmp_path):
    """train.interval1_steps=N: the first N steps are the steps of a training at all intervals 1
    (the same losses, bit for bit), the later ones FFR steps; N = all steps is that training."""
    steps = ["train.steps=4", "train.checkpoint_every=100", "train.ema_decay=0"]
    ones = train_run(spec_for(demos, tmp_path / "ones", *steps, "schedule=ratio_1x"))
    ffr = train_run(spec_for(demos, tmp_path / "ffr", *steps))
    mixed = train_run(spec_for(demos, tmp_path / "mixed", *steps, "train.interval1_steps=2"))
    whole = train_run(spec_for(demos, tmp_path / "whole", *steps, "train.interval1_steps=4"))
    losses = {name: [row["loss"] for row in log_rows(run)] for name, run in
              {"ones": ones, "ffr": ffr, "mixed": mixed}.items()}
    assert losses["mixed"][:2] == losses["ones"][:2] and losses["ffr"][0] != losses["ones"][0]
    assert losses["mixed"][2:] != losses["ones"][2:]
    for key, value in weights(ones).items():
        assert torch.equal(value, weights(whole)[key]), key
    assert any(not torch.equal(v, weights(ffr)[k]) for k, v in weights(mixed).items())


def test_sampled_ffr_phases_train_other_steps_than_phase_zero(demos, tmp_path):
    """train.ffr_phase=sampled: the steps before the first non-zero phase are the paper's steps bit
    for bit (phase 0 is FFR as written); the step with a phase is another step."""
    from unifs.train.loop import ffr_phase

    steps = ["train.steps=3", "train.checkpoint_every=100", "train.ema_decay=0"]
    zero = train_run(spec_for(demos, tmp_path / "zero", *steps))
    sampled_spec = spec_for(demos, tmp_path / "sampled", *steps, "train.ffr_phase=sampled")
    phases = [ffr_phase(sampled_spec, s, sampled_spec.training_intervals(s)) for s in range(3)]
    assert any(phases)
    sampled = train_run(sampled_spec)
    losses = [[row["loss"] for row in log_rows(run)] for run in (zero, sampled)]
    first = next(i for i, p in enumerate(phases) if p)
    assert losses[1][:first] == losses[0][:first] and losses[1][first] != losses[0][first]


def test_snapshots_hold_the_ema_weights_and_evaluate_by_name(demos, tmp_path):
    t0 = time.perf_counter()
    run_dir = train_run(spec_for(demos, tmp_path / "snap", "train.steps=4", "train.snapshot_every=2", "train.ema_decay=0.5"))
    wall = time.perf_counter() - t0
    ckpt = torch.load(run_dir / CHECKPOINT, weights_only=False)
    # the training's own time: more than its steps took, less than the whole call
    assert sum(float(r["step_s"]) for r in log_rows(run_dir)) <= ckpt["train_seconds"] <= wall
    assert set(ckpt["ema"]) == set(ckpt["model"])
    assert any(not torch.equal(ckpt["ema"][k], ckpt["model"][k]) for k in ckpt["model"])
    snaps = sorted(p.name for p in (run_dir / "snapshots").glob("*.pt"))
    assert snaps == ["step_000002.pt", "step_000004.pt"]
    first, last = (torch.load(run_dir / "snapshots" / name, weights_only=False) for name in snaps)
    assert last["step"] == 4 and all(torch.equal(last["ema"][k], ckpt["ema"][k]) for k in ckpt["ema"])
    assert first["train_seconds"] < last["train_seconds"] <= ckpt["train_seconds"]  # each at its own step
    out = evaluate(load_spec(run_dir, ["eval.episodes=1", "eval.max_steps=8", "eval.weights=snapshots/step_000002.pt"]), run_dir)
    assert out.name.endswith("-step_000002")
    report = json.loads((out / "eval.json").read_text())
    assert report["weights"]["step"] == 2 and report["weights"]["ema"]
    assert report["weights"]["train_seconds"] == first["train_seconds"]  # the snapshot's, for learning curves
    with pytest.raises(SpecError, match="eval.weights='snapshots/nope.pt' names no file"):
        evaluate(load_spec(run_dir, ["eval.weights=snapshots/nope.pt"]), run_dir)
    # a labelled setting: one folder per snapshot, named as analysis.learning_curve groups them
    assert snapshots.main([str(run_dir), "eval.episodes=1", "eval.max_steps=8", "eval.label=fresh-s7"]) == 0
    assert sorted(p.name for p in (run_dir / "eval").glob("fresh-s7*")) == ["fresh-s7-step_000002", "fresh-s7-step_000004"]


def logged_steps(run_dir: Path) -> int:
    return len(log_rows(run_dir)) if (run_dir / "train_log.csv").is_file() else 0


def test_sigterm_saves_a_checkpoint_and_the_run_resumes(demos, tmp_path, monkeypatch):
    run_dir = tmp_path / "term"
    cmd = [PYTHON, "-m", "unifs.train", UNIFS, *MICRO, f"data.path={demos}", f"run.dir={run_dir}",
           "train.steps=100000", "train.checkpoint_every=100000"]
    proc = start(cmd)
    wait_for(lambda: logged_steps(run_dir) >= 2, "two logged steps", proc)
    proc.terminate()  # SIGTERM, as kill and Slurm send
    err = finish(proc, timeout=120).stderr
    assert proc.returncode == 130, err[-2000:]
    step = torch.load(run_dir / CHECKPOINT, weights_only=False)["step"]
    assert 2 <= step < 100000 and f"checkpoint saved at step {step}" in err
    with training_lock(run_dir):  # the lock file stays, the process's flock went with it
        pass
    # the same run resumes from that step: one more step, then stopped again
    real_step, calls = loop.train_step, []

    def one_more(*args):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_step(*args)

    monkeypatch.setattr(loop, "train_step", one_more)
    with pytest.raises(KeyboardInterrupt):
        loop.train(load_spec(run_dir), run_dir)
    assert torch.load(run_dir / CHECKPOINT, weights_only=False)["step"] == step + 1
    assert [int(r["step"]) for r in log_rows(run_dir)] == list(range(1, step + 2))


def test_a_run_dir_in_training_is_refused_to_a_second_process(demos, tmp_path):
    spec = spec_for(demos, tmp_path / "busy", "train.steps=2")
    run_dir = claim_run_dir(spec)
    with training_lock(run_dir):
        code = f"from pathlib import Path\nfrom unifs.run_dirs import training_lock\nwith training_lock(Path({str(run_dir)!r})): pass"
        proc = run([PYTHON, "-c", code], timeout=120)
        assert proc.returncode != 0 and f"is being trained by another process (pid {os.getpid()})" in proc.stderr
    loop.train(spec, run_dir)  # released: trains


def test_run_dir_with_other_training_spec_is_refused_with_a_diff(demos, tmp_path):
    claim_run_dir(spec_for(demos, tmp_path / "r", "train.steps=2"))
    with pytest.raises(SpecError, match=r"train.lr: 0.0003 -> 0.001"):
        claim_run_dir(spec_for(demos, tmp_path / "r", "train.steps=2", "train.lr=1e-3"))
    claim_run_dir(spec_for(demos, tmp_path / "r", "train.steps=2", "eval.episodes=7"))  # eval-only: fine


def test_nan_loss_stops_cleanly_and_keeps_the_last_checkpoint(demos, tmp_path, monkeypatch):
    spec = spec_for(demos, tmp_path / "nan", "train.steps=5", "train.checkpoint_every=2")
    from unifs.model.policy import UniFSPolicy

    real_loss, calls = UniFSPolicy.loss, []

    def nan_on_third(self, *args, **kwargs):
        calls.append(1)
        loss, levels = real_loss(self, *args, **kwargs)
        return (loss * float("nan"), levels) if len(calls) == 3 else (loss, levels)

    monkeypatch.setattr(UniFSPolicy, "loss", nan_on_third)
    with pytest.raises(loop.NonFiniteLoss, match="loss is nan at step 3"):
        train_run(spec)
    ckpt = torch.load(tmp_path / "nan" / CHECKPOINT, weights_only=False)
    assert ckpt["step"] == 2 and all(torch.isfinite(v).all() for v in ckpt["model"].values())
    assert not (tmp_path / "nan" / "trained.json").exists()


EVAL_KEYS = {"success_rate", "per_episode", "per_task", "latency_ms", "theoretical_speedup", "schedule", "episodes",
             "seed", "versions", "git_commit", "machine", "exec_horizon", "components", "task", "training_hash",
             "eval_seconds"}


def test_evaluation_writes_every_field_and_repeats_exactly_in_two_workers(demos, tmp_path):
    """Then again in two worker processes (episodes 0, 2 and 1 apart): the same episodes, in order,
    with the same results and the same hidden-state drift. The eval hash leaves eval.workers out."""
    run_dir = train_run(spec_for(demos, tmp_path / "ev", "train.steps=2"))
    overrides = ["eval.episodes=3", "eval.max_steps=24", "eval.schedule=ratio_4x", "eval.exec_horizon=8"]
    first = evaluate(load_spec(run_dir, overrides + ["eval.videos=1"]), run_dir)
    videos = list((first / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000 and "episode_000_" in videos[0].name
    report = json.loads((first / "eval.json").read_text())
    assert EVAL_KEYS <= set(report) and report["episodes"] == 3
    assert report["schedule"] == {"name": "ratio_4x", "intervals": [1, 1, 1, 2, 4]}
    assert report["components"] == {"fsa": True, "lvi": True, "mls": True, "mls_weight": 1.0}
    assert set(report["versions"]) == {"torch", "robosuite", "mujoco"}
    assert {"mean", "min", "max", "p50", "p95", "by_pattern"} <= set(report["latency_ms"])
    assert report["latency_ms"]["count"] == sum(e["prediction_steps"] for e in report["per_episode"]) == 9
    assert set(report["latency_ms"]["by_pattern"]) == {"0+1+2+3+4", "0+1+2", "0+1+2+3"}  # t = 0, 1, 2
    assert report["theoretical_speedup"] > 1
    assert [e["seed"] for e in report["per_episode"]] == [1000, 1001, 1002]
    with np.load(first / "drift.npz") as d:
        assert d["drift"].shape[:2] == (3, 2) and len(d["layers"]) == d["drift"].shape[2]
        drift = d["drift"]
    again = evaluate(load_spec(run_dir, overrides + ["eval.label=again", "eval.workers=2"]), run_dir)
    assert json.loads((again / "eval.json").read_text())["per_episode"] == report["per_episode"]
    with np.load(again / "drift.npz") as d:
        np.testing.assert_allclose(d["drift"], drift, rtol=1e-4, atol=1e-6)
    with np.load(first / "trace.npz") as a, np.load(again / "trace.npz") as b:
        np.testing.assert_allclose(b["chunks"], a["chunks"], rtol=1e-4, atol=1e-6)  # episode 0's actions


def test_cli_train_then_evaluate(demos, tmp_path):
    run_dir = tmp_path / "cli"
    cmd = [PYTHON, "-m", "unifs.train", UNIFS, *MICRO, f"data.path={demos}", f"run.dir={run_dir}", "train.steps=2"]
    proc = run(cmd, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    proc = run(cmd, timeout=300)  # already trained: resumes at the end
    assert proc.returncode == 0 and "trained 2 steps" in proc.stdout
    bad = run([PYTHON, "-m", "unifs.evaluate", str(run_dir), "task=stack", "eval.episodes=1"], timeout=120)
    assert bad.returncode == 2 and "not what was trained" in bad.stderr and "Traceback" not in bad.stderr


def torchrun(*args: str) -> list[str]:
    """unifs.train in two gloo processes; --standalone rendezvous on a free port of its own."""
    return [PYTHON, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2", "-m", "unifs.train", *args]


def test_two_gloo_processes_match_one_process_also_across_sigterm_and_resume(demos, tmp_path):
    """Two processes give one process's losses and weights. Stopped with SIGTERM (kill, Slurm) part
    way, they save a checkpoint; the same command then resumes from it, and the run ends with the
    weights of the uninterrupted one-process run."""
    steps = 12
    common = [*MICRO, f"data.path={demos}", f"train.steps={steps}", "train.checkpoint_every=1000"]
    one = train_run(load_spec(UNIFS, [*common, f"run.dir={tmp_path / 'one'}"]))
    two = tmp_path / "two"
    cmd = torchrun(UNIFS, *common, f"run.dir={two}")
    env = child_env(OMP_NUM_THREADS="1")
    proc = start(cmd, env=env, merge=True)
    wait_for(lambda: logged_steps(two) >= 2, "two logged steps", proc)
    proc.terminate()  # torchrun passes SIGTERM on to both processes
    stopped = finish(proc, timeout=180).stdout
    saved = re.findall(r"checkpoint saved at step (\d+)", stopped)
    assert len(saved) == 1 and 2 <= int(saved[0]) < steps, stopped[-3000:]
    assert torch.load(two / CHECKPOINT, weights_only=False)["step"] == int(saved[0])
    resumed = run(cmd, env=env, timeout=600)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert [r["step"] for r in log_rows(two)] == [str(s) for s in range(1, steps + 1)]
    for a, b in zip(log_rows(one), log_rows(two), strict=True):
        assert float(a["loss"]) == pytest.approx(float(b["loss"]), rel=1e-5, abs=1e-6), a["step"]
    a, b = (torch.load(r / CHECKPOINT, weights_only=False) for r in (one, two))
    assert a["step"] == b["step"] == steps
    for part in ("model", "ema"):  # float sums in another order: 1e-5 apart; one step moves weights by ~lr = 3e-4
        for k in a[part]:
            torch.testing.assert_close(b[part][k], a[part][k], rtol=0, atol=1e-4, msg=f"{part} {k}")


def nan_demos(demos: Path, path: Path) -> Path:
    """A copy of `demos` whose demo 1 has NaN actions."""
    import h5py
    import shutil

    shutil.copy(demos, path)
    with h5py.File(path, "r+") as f:
        f["data/demo_1/actions"][...] = float("nan")
    return path


def test_a_nan_on_one_process_stops_every_process(demos, tmp_path):
    """One rank's NaN (demo 1's actions are NaN; the sampler's seed gives it to one rank at the first
    step it is drawn) stops both ranks at the same step, instead of leaving the other in the all-reduce;
    the run exits 1, a failed run's status (docs/training.md), and so does torchrun."""
    bad = nan_demos(demos, tmp_path / "nan_demo.hdf5")
    cmd = torchrun(UNIFS, *MICRO, f"data.path={bad}", "train.steps=6", "train.trajectories_per_batch=2",
                   f"run.dir={tmp_path / 'run'}")
    proc = run(cmd, env=child_env(OMP_NUM_THREADS="1"), timeout=300)
    assert proc.returncode == 1, proc.stderr[-3000:]
    stops = re.findall(r"error: loss is nan at step (\d+) \(mean over 2 processes; this one's: ([^)]+)\)", proc.stderr)
    assert len(stops) == 2, proc.stderr[-3000:]
    assert stops[0][0] == stops[1][0]  # the same step on both ranks
    assert sorted(own == "nan" for _, own in stops) == [False, True]  # one rank stopped on the other's NaN
    # the first rank to exit, as torchrun reports it (it then stops the other): 1, as a failed run exits
    root_cause = re.search(r"Root Cause \(first observed failure\):.*?exitcode\s*:\s*(-?\d+)", proc.stderr, re.S)
    assert root_cause and root_cause.group(1) == "1", proc.stderr[-3000:]


def test_unifs_run_with_two_processes_trains_under_torchrun_then_evaluates_once(demos, tmp_path):
    """`python -m unifs.run … train.processes=2` (what `make run` does on 2 cores) trains in two gloo
    processes, with one process's losses, then evaluates; a training that fails under torchrun fails
    the run, with torchrun's status and the trainer's reason."""
    common = [*MICRO, f"data.path={demos}", "train.steps=3", "eval.episodes=1", "eval.max_steps=8"]
    one = train_run(load_spec(UNIFS, [*common, f"run.dir={tmp_path / 'one'}"]))
    two = tmp_path / "two"
    cmd = [PYTHON, "-m", "unifs.run", UNIFS, *common, "train.processes=2", f"run.dir={two}"]
    proc = run(cmd, env=child_env(OMP_NUM_THREADS="1"), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for a, b in zip(log_rows(one), log_rows(two), strict=True):
        assert float(a["loss"]) == pytest.approx(float(b["loss"]), rel=1e-5, abs=1e-6), a["step"]
    assert len(list((two / "eval").glob("*/eval.json"))) == 1
    nan = nan_demos(demos, tmp_path / "nan_demo.hdf5")
    bad = run([PYTHON, "-m", "unifs.run", UNIFS, *common, f"data.path={nan}", "train.steps=6", "train.processes=2",
               f"run.dir={tmp_path / 'nan'}"], env=child_env(OMP_NUM_THREADS="1"), timeout=300)
    assert bad.returncode == 1, bad.stderr[-3000:]
    assert "error: loss is nan" in bad.stderr and "the training under torchrun (2 processes) exited with status 1" in bad.stderr
    assert not (tmp_path / "nan" / "eval").exists()


def test_action_fit_measures_correlation_and_shrinkage(demos, tmp_path):
    from unifs.evaluate import action_fit

    true = np.stack([np.linspace(-1, 1, 20), np.zeros(20)], axis=1)
    rows = action_fit.fit(np.stack([0.5 * true[:, 0] + 0.1, np.full(20, 0.3)], axis=1), true)
    assert rows[0]["corr"] == pytest.approx(1.0) and rows[0]["slope"] == pytest.approx(0.5)
    assert rows[1]["corr"] is None and rows[1]["slope"] is None and rows[1]["mae"] == pytest.approx(0.3)
    run_dir = train_run(spec_for(demos, tmp_path / "fit", "train.steps=2", "train.snapshot_every=2"))
    assert action_fit.main([str(run_dir), str(demos), "--demos", "0:2", "--until", "6", "--horizon", "2"]) == 0
    report = json.loads((run_dir / "action_fit.json").read_text())
    assert report["demos"] == [0, 2] and report["steps"] == [0, 3] and [r["dim"] for r in report["dims"]][:3] == ["dx", "dy", "dz"]
    assert action_fit.main([str(run_dir), str(demos), "--demos", "0:2", "--weights", "snapshots/step_000002.pt"]) == 0
    snapshot = json.loads((run_dir / "action_fit-step_000002.json").read_text())
    assert snapshot["weights"] == "snapshots/step_000002.pt" and snapshot["dims"] != report["dims"]  # EMA weights differ
    with pytest.raises(SpecError, match="--demos 0:5: the file has demos 0 to 1"):
        action_fit.main([str(run_dir), str(demos), "--demos", "0:5"])


def test_tensorboard_gets_the_training_curves_and_the_snapshots_success(demos, tmp_path):
    pytest.importorskip("tensorboard")  # the test extra installs it
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from unifs.evaluate import snapshots

    run_dir = train_run(spec_for(demos, tmp_path / "tb", "train.steps=4", "train.snapshot_every=2", "train.tensorboard=true"))
    assert snapshots.main([str(run_dir), "eval.episodes=1", "eval.max_steps=8"]) == 0
    events = EventAccumulator(str(run_dir))
    events.Reload()
    tags = events.Tags()["scalars"]
    for tag in ("train/loss", "train/lr", "train/samples_per_s", "train/step_s", "train/level_0"):
        assert [e.step for e in events.Scalars(tag)] == [1, 2, 3, 4], tag
    rows = log_rows(run_dir)
    assert [round(e.value, 4) for e in events.Scalars("train/loss")] == [round(float(r["loss"]), 4) for r in rows]
    label = re.sub(r"-step_\d+$", "", next(iter(sorted((run_dir / "eval").iterdir()))).name)
    success = events.Scalars(f"eval/{label}/success_rate")
    assert [e.step for e in success] == [2, 4] and all(e.value in (0.0, 1.0) for e in success)
    assert f"eval/{label}/latency_mean_ms" in tags


def test_tensorboard_without_the_package_is_a_clear_error(demos, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", None)  # as if tensorboard were not installed
    with pytest.raises(SpecError, match=r"train.tensorboard=true needs the tensorboard package: pip install"):
        train_run(spec_for(demos, tmp_path / "notb", "train.steps=1", "train.tensorboard=true"))
    assert not (tmp_path / "notb" / "checkpoint.pt").exists()
