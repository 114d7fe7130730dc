"""Evaluation pieces that need no simulator: drift, latency statistics, labels."""
from __future__ import annotations

import math
import signal
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from unifs.config import load_spec
from unifs.evaluate.drift import DriftRecorder, cosine_drift
from unifs.evaluate.latency import latency_summary, pattern_name
from unifs.evaluate.closed_loop import ClosedLoopEpisode
from unifs.evaluate.outputs import eval_report
from unifs.evaluate.runner import eval_label

ROOT = Path(__file__).resolve().parents[1]
UNIFS = ROOT / "experiments" / "unifs.yaml"


def test_cosine_drift_is_one_minus_cos_averaged_over_tokens():
    a = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    b = torch.tensor([[0.0, 1.0], [0.0, 2.0]])  # token 0 orthogonal (1), token 1 parallel (0)
    assert cosine_drift(a, b) == pytest.approx(0.5)
    assert cosine_drift(a, a) == pytest.approx(0.0, abs=1e-7)
    assert cosine_drift(a, -a) == pytest.approx(2.0)


def test_drift_recorder_keeps_one_row_per_transition():
    rec = DriftRecorder()
    x = torch.ones(3, 4)
    rec.add({"l0": x, "l1": x})
    rec.add({"l0": x, "l1": -x})
    rec.add({"l0": -x, "l1": -x})
    assert rec.names == ["l0", "l1"]
    np.testing.assert_allclose(rec.rows, [[0.0, 2.0], [2.0, 0.0]], atol=1e-6)


def unit(degrees: float) -> torch.Tensor:
    """One token: the unit vector at `degrees`, so 1 - cos between two of them is known exactly."""
    r = math.radians(degrees)
    return torch.tensor([[math.cos(r), math.sin(r)]], dtype=torch.float64)


def test_drift_recorder_measures_against_the_previous_refresh():
    """Layer 'fast' (group 0) refreshes every step, 'slow' (group 1) at steps 0, 2, 4. The slow layer is
    fed a value that moves between its refreshes too (which the cached engine never does), so the
    drift against the previous refresh differs from the drift against the previous step."""
    rec = DriftRecorder()
    groups = {"fast": 0, "slow": 1}
    ran = [[0, 1], [0], [0, 1], [0], [0, 1]]
    fast = [0, 90, 90, 270, 90]    # per-step drifts 1, 0, 2, 2
    slow = [0, 90, 60, 0, 240]     # refreshes at 0 (0°), 2 (60°), 4 (240°): 1 - cos 60° = .5, 1 - cos 180° = 2
    for t in range(5):
        rec.add({"fast": unit(fast[t]), "slow": unit(slow[t])}, ran[t], groups if t == 0 else None)
    assert rec.layer_groups == [0, 1]
    np.testing.assert_allclose(rec.rows, [[1, 1], [0, 1 - math.cos(math.radians(30))], [2, 0.5], [2, 1.5]], atol=1e-6)
    np.testing.assert_allclose(rec.refresh_rows, [[1, np.nan], [0, 0.5], [2, np.nan], [2, 2]], atol=1e-6)


def test_a_held_layer_drifts_zero_per_step_between_refreshes_but_not_from_refresh_to_refresh():
    """As the cached engine feeds it (a slow layer's value held between its refreshes): the per-step
    drift is zero between refreshes, the drift between refreshes is not (and equals the per-step
    drift at the refresh transitions)."""
    rec = DriftRecorder({"slow": 1})
    held = [0, 0, 0, 0, 60, 60, 60, 60, 180]  # interval 4: refreshed at steps 0, 4 and 8
    for t, deg in enumerate(held):
        rec.add({"slow": unit(deg)}, [0, 1] if t % 4 == 0 else [0])
    per_step = np.array(rec.rows)[:, 0]
    between = np.array(rec.refresh_rows)[:, 0]
    np.testing.assert_allclose(per_step, [0, 0, 0, 0.5, 0, 0, 0, 1.5], atol=1e-6)
    np.testing.assert_allclose(between[np.isfinite(between)], [0.5, 1.5], atol=1e-6)
    assert np.isnan(between[[0, 1, 2, 4, 5, 6]]).all()


def test_drift_recorder_without_groups_counts_every_step_as_a_refresh():
    rec = DriftRecorder()
    for deg in (0, 90, 90):
        rec.add({"l": unit(deg)})
    assert rec.layer_groups == []
    np.testing.assert_allclose(rec.refresh_rows, rec.rows, atol=0)


def test_write_drift_keeps_its_arrays_and_adds_refresh_drift_and_layer_groups(tmp_path):
    from unifs.evaluate.outputs import write_drift

    eps = [ClosedLoopEpisode(index=0, seed=0, steps=[{"ms": 1.0, "groups_ran": [0, 1]}, {"ms": 1.0, "groups_ran": [0]},
                                                     {"ms": 1.0, "groups_ran": [0, 1]}],
                             drift=[[0.5, 0.0], [0.25, 0.75]], refresh_drift=[[0.5, np.nan], [0.25, 0.75]],
                             drift_layers=["a", "b"], drift_groups=[0, 1]),
           ClosedLoopEpisode(index=1, seed=1, steps=[{"ms": 1.0, "groups_ran": [0, 1]}, {"ms": 1.0, "groups_ran": [0]}],
                             drift=[[1.0, 0.0]], refresh_drift=[[1.0, np.nan]], drift_layers=["a", "b"], drift_groups=[0, 1])]
    write_drift(tmp_path / "drift.npz", eps, 2)
    z = np.load(tmp_path / "drift.npz")
    assert set(z.files) == {"drift", "layers", "transitions", "groups_ran", "success", "refresh_drift", "layer_groups"}
    np.testing.assert_array_equal(z["drift"], [[[0.5, 0.0], [0.25, 0.75]], [[1.0, 0.0], [np.nan, np.nan]]])
    np.testing.assert_array_equal(z["refresh_drift"], [[[0.5, np.nan], [0.25, 0.75]], [[1.0, np.nan], [np.nan, np.nan]]])
    assert z["layers"].tolist() == ["a", "b"] and z["layer_groups"].tolist() == [0, 1]
    assert z["transitions"].tolist() == [2, 1] and z["groups_ran"].shape == (2, 3, 2)
    assert z["groups_ran"][0].tolist() == [[True, True], [True, False], [True, True]]


def test_hidden_groups_name_the_group_of_every_hidden_state():
    from model_helpers import micro_policy

    from unifs.model import InferenceEngine

    policy = micro_policy()
    engine = InferenceEngine(policy, [1, 2, 4, 8, 16])
    engine.reset()
    engine.step(observation(policy))
    groups = engine.hidden_groups
    assert list(groups) == list(engine.last_hidden)
    # experiments/model/micro.yaml: towers [0, 0, 1, 2], LLM [2, 3, 4, 4]
    assert [groups[f"dinov2.{i}"] for i in range(4)] == [0, 0, 1, 2]
    assert [groups[f"vision.{i}"] for i in range(4)] == [0, 0, 1, 2]
    assert [groups[f"llm.{i}"] for i in range(4)] == [2, 3, 4, 4] and groups["llm.input"] == 2
    assert [groups[f"expert.{i}"] for i in range(7)] == policy.schedule.expert_groups


def observation(policy):
    from unifs.model.inputs import Observation

    g = torch.Generator().manual_seed(0)
    size = policy.cfg.image_size
    return Observation(torch.randint(0, 255, (2, size, size, 3), dtype=torch.uint8, generator=g),
                       torch.randn(policy.cfg.proprio_dim, generator=g), policy.tokenize(["lift the cube"])[0])


def test_latency_summary_overall_and_per_pattern():
    steps = [{"ms": 10.0, "groups_ran": [0, 1, 2]}, {"ms": 2.0, "groups_ran": [0]}, {"ms": 4.0, "groups_ran": [0]}]
    s = latency_summary(steps)
    assert (s["count"], s["mean"], s["min"], s["max"], s["p50"]) == (3, pytest.approx(16 / 3), 2.0, 10.0, 4.0)
    assert s["by_pattern"]["0"]["mean"] == 3.0 and s["by_pattern"]["0+1+2"]["count"] == 1
    assert pattern_name([2, 0]) == "0+2"


def test_eval_labels():
    assert eval_label(load_spec(UNIFS)) == "train-h4"  # Lift predicts every 4 steps
    assert eval_label(load_spec(UNIFS, ["task=stack"])) == "train-h4"  # so does Stack (its task file)
    assert eval_label(load_spec(UNIFS, ["task=stack", "eval.exec_horizon=8"])) == "train-h8"
    assert eval_label(load_spec(UNIFS, ["eval.schedule=ratio_32x", "eval.exec_horizon=4"])) == "ratio_32x-h4"
    assert eval_label(load_spec(ROOT / "experiments/baseline.yaml")) == "full-h4"
    assert eval_label(load_spec(UNIFS, ["eval.intervals=[1,1,1,2,2]"])) == "n1-1-1-2-2-h4"
    assert eval_label(load_spec(UNIFS, ["eval.weights=snapshots/step_000500.pt"])) == "train-h4-step_000500"
    drift = ["eval.refresh=drift", "eval.drift_thresholds=[0,0.02,0.02,.inf,.inf]"]
    assert eval_label(load_spec(UNIFS, drift)) == "drift-t0.02-0.02-inf-inf-h4"
    assert eval_label(load_spec(UNIFS, [*drift, "eval.max_intervals=[1,2,8,32,128]"])) == "drift-t0.02-0.02-inf-inf-m2-8-32-128-h4"
    random = ["eval.refresh=random", "eval.refresh_probs=[1,0.5,0.25,0,0]", "eval.max_intervals=[1,2,8,32,128]"]
    assert eval_label(load_spec(UNIFS, random)) == "random-p0.5-0.25-0-0-m2-8-32-128-h4"
    assert eval_label(load_spec(UNIFS, [*random, "eval.refresh_seed=3"])) == "random-p0.5-0.25-0-0-m2-8-32-128-s3-h4"


def test_phase_summary_counts_the_memory_decision_among_episodes_that_made_one():
    from unifs.evaluate.closed_loop import ClosedLoopEpisode
    from unifs.evaluate.outputs import eval_report

    def ep(i, placed, pick, success):
        return ClosedLoopEpisode(index=i, seed=i, success=success,
                                 milestones={"first_placed": placed, "first_placed_step": 5 if placed else None, "second_pick": pick})

    episodes = [ep(0, True, "correct", True), ep(1, True, "wrong", False), ep(2, True, "correct", False), ep(3, False, None, False)]
    phases = eval_report(episodes, {"task": "swap"}, ["swap"], phases="swap")["phases"]
    assert phases["first_placed"] == {"rate": 0.75, "se": (0.75 * 0.25 / 4) ** 0.5, "hits": 3, "n": 4}
    assert phases["memory_decision"]["hits"] == 2 and phases["memory_decision"]["n"] == 3
    assert phases["success"]["hits"] == 1
    assert "phases" not in eval_report([ClosedLoopEpisode(index=0, seed=0, task="lift")], {"task": "lift"}, ["lift"])


def test_stack_phases_count_stacks_among_the_episodes_that_lifted():
    from unifs.evaluate.closed_loop import ClosedLoopEpisode
    from unifs.evaluate.outputs import eval_report

    def ep(i, lifted, success):
        return ClosedLoopEpisode(index=i, seed=i, success=success,
                                 milestones={"reached": i != 3, "grasped": lifted or i == 2, "lifted": lifted,
                                             "lifted_step": 40 if lifted else None})

    episodes = [ep(0, True, True), ep(1, True, False), ep(2, False, False), ep(3, False, False), ep(4, True, True)]
    phases = eval_report(episodes, {"task": "stack"}, ["stack"], phases="stack")["phases"]
    assert (phases["reached"]["hits"], phases["grasped"]["hits"]) == (4, 4)
    assert phases["lifted"]["hits"] == 3 and phases["lifted"]["n"] == 5
    assert phases["stacked_after_lift"] == {"rate": 2 / 3, "se": (2 / 3 / 3 / 3) ** 0.5, "hits": 2, "n": 3}
    assert phases["success"]["hits"] == 2 and phases["success"]["n"] == 5


def test_each_task_with_phases_names_a_tracker_and_a_summary_and_the_protocol_carries_it():
    """TaskInfo.phases alone decides which tracker the env runs and which phases eval.json reports:
    a task's milestone keys never do."""
    from unifs.config.task_schema import TaskConfig
    from unifs.envs.protocol import protocol_of
    from unifs.envs.task_env import PROGRESS
    from unifs.envs.tasks import TASKS
    from unifs.evaluate.outputs import PHASES

    named = {info.phases for info in TASKS.values() if info.phases}
    assert named == set(PROGRESS) == set(PHASES) == {"swap", "stack"}
    assert [protocol_of(TaskConfig(name=n)).phases for n in ("swap", "stack", "lift", "lift_colors")] == ["swap", "stack", "", ""]


def test_multi_task_report_gives_each_task_its_rate_and_their_mean():
    """Tasks with unequal episode counts: the mean over tasks (LIBERO's headline number) is not the
    rate over episodes; a single task's rows name no task."""
    outcomes = [("soup", True), ("cheese", False), ("soup", False), ("cheese", False), ("soup", True)]
    episodes = [ClosedLoopEpisode(index=i, seed=1000 + i, task=task, init_state=i // 2, success=ok, length=8)
                for i, (task, ok) in enumerate(outcomes)]
    report = eval_report(episodes, {"task": "libero_object"}, ["soup", "cheese"])
    assert report["per_task"] == {"soup": {"success_rate": 2 / 3, "se": pytest.approx((2 / 9 / 3) ** 0.5), "successes": 2, "episodes": 3},
                                  "cheese": {"success_rate": 0.0, "se": 0.0, "successes": 0, "episodes": 2}}
    assert report["mean_task_success_rate"] == pytest.approx(1 / 3)
    assert report["success_rate"] == pytest.approx(2 / 5)
    assert [e["task"] for e in report["per_episode"]] == [t for t, _ in outcomes]
    lift = eval_report([ClosedLoopEpisode(index=0, seed=1000, task="lift", success=True)], {"task": "lift"}, ["lift"])
    assert lift["per_task"] == {"lift": {"success_rate": 1.0, "se": 0.0, "successes": 1, "episodes": 1}}
    assert lift["mean_task_success_rate"] == 1.0 and "task" not in lift["per_episode"][0]


def test_a_failed_evaluation_leaves_no_eval_directory(tmp_path, monkeypatch):
    """The eval/<label>/ directory appears only once the evaluation writes its results."""
    from pathlib import Path

    from unifs.errors import SpecError
    from unifs.evaluate import runner
    from unifs.run_dirs import claim_run_dir

    root = Path(__file__).resolve().parents[1]
    run_dir = claim_run_dir(load_spec(root / "experiments/unifs.yaml", ["model=micro", f"run.dir={tmp_path / 'run'}"]))
    with pytest.raises(SpecError, match="names no file"):  # no such weights: refused before any episode
        runner.evaluate(load_spec(run_dir, ["eval.weights=snapshots/step_000009.pt"]), run_dir)

    def no_libero(spec, run_dir):
        raise ModuleNotFoundError("No module named 'libero'")

    monkeypatch.setattr(runner, "run_all", no_libero)  # the simulator fails once the episodes start
    with pytest.raises(ModuleNotFoundError):
        runner.evaluate(load_spec(run_dir, ["eval.untrained=true"]), run_dir)
    assert not (run_dir / "eval").exists()


def test_snapshots_says_what_it_takes(tmp_path, capsys):
    from unifs.cli import run_main
    from unifs.evaluate import snapshots

    with pytest.raises(SystemExit) as stop:
        run_main(snapshots.main, [str(tmp_path / "nope")])
    assert stop.value.code == 2 and f"{tmp_path / 'nope'}: does not exist" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        run_main(snapshots.main, [str(tmp_path)])
    assert stop.value.code == 2 and "not a run directory (no config.yaml)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        snapshots.main(["--help"])
    usage = capsys.readouterr().out
    assert "RUN_DIR     a run directory" in usage and "spec file" not in usage


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc")
def test_sigterm_to_an_evaluation_stops_its_worker_processes():
    """`kill` of a 2-worker evaluation leaves no worker computing on, orphaned (they would sleep 120 s)."""
    from proc_helpers import running, spawned_workers, start, stop_all, wait_for

    proc = start([sys.executable, "-c", "import time\nfrom unifs.evaluate.runner import starmap_in_processes\n"
                  "starmap_in_processes(time.sleep, [(120,), (120,)], 2)\n"])
    try:
        wait_for(lambda: len(spawned_workers(proc.pid)) == 2, "two worker processes", proc, timeout=120)
        workers = spawned_workers(proc.pid)
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
        wait_for(lambda: not any(running(pid) for pid in workers), "the workers' end", timeout=30)
    finally:
        stop_all(proc)  # its session: orphaned workers too
        proc.wait()
