"""The CPU language suite lift_colors end to end at micro size, on genuine robosuite episodes: one
file per task collected, one policy trained on all of them, evaluated per task, the sweep's
results and the ablation table, and the instruction-following check (confusion matrix)."""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from test_config import SHIPPED_HASHES
from unifs.collect import check_dataset, collector, dataset_paths, ensure_datasets
from unifs.config import load_spec, training_hash
from unifs.data import ActionNormalizer
from unifs.data.files import open_files
from unifs.envs import EpisodeSlot, make_env, protocol_of
from unifs.errors import SpecError
from unifs.evaluate.closed_loop import run_episode
from unifs.evaluate.instructions import CONTROL, confusion
from unifs.evaluate.instructions import main as instructions_main
from unifs.evaluate.runner import evaluate
from unifs.run_dirs import claim_run_dir
from unifs.train import loop

ROOT = Path(__file__).resolve().parents[1]
COLOURS = ("red", "green", "blue")
MICRO = ["task=lift_colors", "model=micro", "data.num_demos=0", "task.camera_size=16", "task.cameras=[agentview]", "collect.episodes=1",
         "collect.steps_after_success=0", "data.samples_per_traj=8",
         "train.trajectories_per_batch=3", "train.warmup_steps=1", "train.log_every=1", "train.device=cpu"]


def spec_for(folder: Path, *extra: str):
    return load_spec(ROOT / "experiments/unifs.yaml", [*MICRO, f"data.folder={folder}", *extra])


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("data") / "lift_colors"
    ensure_datasets(spec_for(folder))
    return folder


@pytest.fixture(scope="module")
def run_dir(folder, tmp_path_factory) -> Path:
    spec = spec_for(folder, "train.steps=2", f"run.dir={tmp_path_factory.mktemp('runs') / 'run'}")
    run_dir = claim_run_dir(spec)
    loop.train(spec, run_dir)
    return run_dir


def test_the_suite_collects_one_file_per_task_with_its_instruction(folder, capsys):
    spec = spec_for(folder)
    assert dataset_paths(spec) == [folder / f"lift_{c}_demo.hdf5" for c in COLOURS]
    for c in COLOURS:
        with h5py.File(folder / f"lift_{c}_demo.hdf5") as f:
            info, made = json.loads(f["data"].attrs["problem_info"]), json.loads(f["data"].attrs["unifs_collect"])
            assert info["language_instruction"] == f"lift the {c} cube" and info["problem_name"] == f"lift_{c}"
            assert made["suite_task"] == f"lift_{c}" and made["task"]["name"] == "lift_colors"
            assert f["data"].attrs["env_name"] == "ThreeCubes"
            seeds = [int(f["data/demo_0"].attrs["seed"])]
        assert seeds == [0]  # every task's demos from seeds 0, 1, ...: the same scenes
    collector.collect(spec)  # everything there: nothing to do
    assert capsys.readouterr().out.count("up to date") == 3
    with pytest.raises(SpecError, match="lift_red_demo.hdf5: collected with other settings \\(suite_task: file "
                                        "'lift_red', spec 'lift_green'\\)"):
        check_dataset(folder / "lift_red_demo.hdf5", spec, "lift_green")
    with pytest.raises(SpecError, match="task lift_colors is a suite; it collects one file per task into data.folder"):
        collector.collect(load_spec(ROOT / "experiments/unifs.yaml", [*MICRO, f"collect.out={folder}/one.hdf5"]))
    with pytest.raises(SpecError, match="data.paths: .*nothing.hdf5: no such demo file; data.paths lists files to train"):
        ensure_datasets(load_spec(ROOT / "experiments/unifs.yaml", [*MICRO, f"data.paths=[{folder}/nothing.hdf5]"]))
    with pytest.raises(SpecError, match="data.folder='x': task lift is not a suite"):
        dataset_paths(load_spec(ROOT / "experiments/unifs.yaml", ["data.folder=x"]))
    with pytest.raises(SpecError, match="data.path and data.folder are both set"):
        load_spec(ROOT / "experiments/unifs.yaml", ["data.path=a.hdf5", "data.folder=b"])
    # the hash: the default runs keep theirs (pinned in tests/test_config.py); the suite's files (by
    # their settings and folder) enter it
    assert training_hash(load_spec(ROOT / "experiments/unifs.yaml")) == SHIPPED_HASHES["unifs"]
    assert training_hash(load_spec(ROOT / "experiments/baseline.yaml")) == SHIPPED_HASHES["baseline"]
    assert training_hash(spec) != training_hash(spec_for(folder.parent / "other"))
    assert training_hash(spec) != training_hash(spec_for(folder, "data.task_sampling=balanced"))


def test_one_policy_evaluated_per_task_and_in_the_sweep_results(run_dir, tmp_path):
    """Episode i plays task i % 3 on seed eval.seed + i; eval.json has each task (± SE, n) and the
    mean; the sweep's results.csv a column per task, which the ablation table shows."""
    from analysis import ablation_table
    from analysis.io import load_results
    from unifs.sweep.expand import Row
    from unifs.sweep.plan import Planned
    from unifs.sweep.results import write_results

    assert len(json.loads((run_dir / "normalization.json").read_text())["q01"]) == 7
    spec = load_spec(run_dir, ["eval.episodes=4", "eval.max_steps=8"])
    out = evaluate(spec, run_dir)
    report = json.loads((out / "eval.json").read_text())
    assert [(e["task"], e["seed"]) for e in report["per_episode"]] == [
        ("lift_red", 1000), ("lift_green", 1001), ("lift_blue", 1002), ("lift_red", 1003)]
    assert all(e["achieved"] in (None, "lift_red", "lift_green", "lift_blue") for e in report["per_episode"])
    assert list(report["per_task"]) == ["lift_red", "lift_green", "lift_blue"]
    assert report["per_task"]["lift_red"]["episodes"] == 2 and set(report["per_task"]["lift_blue"]) == {
        "success_rate", "se", "successes", "episodes"}
    assert report["protocol"]["chance_level"] == pytest.approx(1 / 3) and report["protocol"]["tasks"][2] == "lift_blue"
    assert {"mean_task_success_rate", "mean_task_success_rate_se", "success_rate_se"} <= set(report)
    planned = Planned(Row("UniFS/lift_colors", {"row": "UniFS"}, (), ROOT / "experiments/unifs.yaml"), spec, training_hash(spec), run_dir, out)
    write_results(tmp_path, [planned])
    header = (tmp_path / "results.csv").read_text().splitlines()[0].split(",")
    assert header[-3:] == ["success_rate:lift_red", "success_rate:lift_green", "success_rate:lift_blue"]
    (result,) = load_results(tmp_path)
    assert set(result.per_task) == {"lift_red", "lift_green", "lift_blue"}
    assert result.task_success == pytest.approx(report["mean_task_success_rate"], abs=1e-4)
    assert ablation_table.main([str(tmp_path)]) == 0
    assert "| lift_red | lift_green | lift_blue | lift_colors mean |" in (tmp_path / "analysis" / "ablation.md").read_text()


class LiftCube:
    """A stand-in engine that lifts cube `cube` 10 cm at the episode's start (whatever it was told),
    then sends no motion."""

    def __init__(self, env, cube: int):
        self.env, self.cube, self.history, self.last_hidden = env, cube, [], {}

    def reset(self, seed: int | None = None):
        joint = self.env.raw.cubes[self.cube].joints[0]
        qpos = self.env.sim.data.get_joint_qpos(joint).copy()
        qpos[2] += 0.10
        self.env.sim.data.set_joint_qpos(joint, qpos)
        self.env.sim.forward()
        self.history = []

    def step(self, obs):
        self.history.append({"ms": 0.0, "groups_ran": [0], "why": ["every"], "drift": {}, "checked": [], "check_flops": 0})
        return torch.zeros(4, 7)


def test_what_an_episode_achieved_is_the_cube_lifted_whatever_the_task_asked():
    spec = load_spec(ROOT / "experiments/unifs.yaml", ["task=lift_colors", "task.camera_size=16"])
    env = make_env(spec.task)
    run = lambda engine, slot, until: run_episode(  # noqa: E731
        env, engine, ActionNormalizer.identity(7), lambda obs: obs, cameras=spec.task.cameras, slot=slot,
        max_steps=8, exec_horizon=4, keep_frames=False, until_achieved=until)
    try:
        rows = []
        for asked, lifted in ((0, 0), (1, 2), (2, 2)):
            env.select(asked)
            ep = run(LiftCube(env, lifted), EpisodeSlot(0, 5, asked), True)
            assert ep.achieved == lifted and ep.success == (asked == lifted) and ep.length == 1, (asked, lifted)
            rows.append((["lift_red", "lift_green", "lift_blue"][asked], [ep]))
        env.select(1)  # without until_achieved, a wrong cube lifted runs on to the step budget
        ep = run(LiftCube(env, 0), EpisodeSlot(0, 5, 1), False)
        assert ep.achieved == 0 and not ep.success and ep.length == 8
        ep = run(LiftCube(env, 1), EpisodeSlot(0, 5, 1), False)  # the right one ends it
        assert ep.achieved == 1 and ep.success and ep.length == 1
    finally:
        env.close()
    control = [type(ep)(index=i, seed=5 + i, suite_task=i % 3, achieved=a) for i, a in enumerate([0, 0, None])]
    result = confusion(["lift_red", "lift_green", "lift_blue"], rows + [(CONTROL, control)])
    assert result["counts"] == [[1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 1, 0], [2, 0, 0, 1]]
    assert result["following_rate"] == pytest.approx(2 / 3) and result["per_instruction"]["lift_green"] == 0.0
    assert result["control"]["success_rate"] == pytest.approx(1 / 3) and result["control"]["chance_level"] == pytest.approx(1 / 3)


def test_the_instruction_check_command_writes_and_prints_the_confusion_matrix(run_dir, capsys):
    assert instructions_main([str(run_dir), "eval.episodes=2", "eval.max_steps=8"]) == 0
    out = run_dir / "eval" / "train-h4-instructions"
    report = json.loads((out / "instructions.json").read_text())
    assert report["instructions"] == ["lift_red", "lift_green", "lift_blue", CONTROL]
    assert report["achieved"] == ["lift_red", "lift_green", "lift_blue", "none"]
    assert [sum(row) for row in report["counts"]] == [2, 2, 2, 2] and report["instruction_texts"][CONTROL] == ""
    by_row = {}
    for e in report["per_episode"]:
        by_row.setdefault(e["instruction"], []).append(e["seed"])
    assert all(seeds == [1000, 1001] for seeds in by_row.values())  # every instruction on the same scenes
    assert [e["episode"] for e in report["per_episode"]] == [0, 1] * 4
    assert [e["task"] for e in report["per_episode"] if e["instruction"] == CONTROL] == ["lift_red", "lift_green"]
    assert (out / "confusion.csv").read_text().splitlines()[0] == "instruction,lift_red,lift_green,lift_blue,none"
    printed = capsys.readouterr().out
    assert "| instruction \\ achieved | lift_red |" in printed and "No-instruction control" in printed
    with pytest.raises(SpecError, match="needs a suite whose tasks start from one scene distribution"):
        instructions_main(["experiments/unifs.yaml", "model=micro", "task=stack"])
    assert protocol_of(load_spec(run_dir).task).chance_level == pytest.approx(1 / 3)


def test_training_refuses_instructions_that_truncate_to_the_same_tokens(folder, tmp_path):
    spec = spec_for(folder, "train.steps=1", "model.llm.max_text_tokens=8", f"run.dir={tmp_path / 'run8'}")
    with pytest.raises(SpecError, match=r"'lift the red cube' and 'lift the green cube' are the same after tokenising "
                                        r"to model.llm.max_text_tokens=8 tokens"):  # 8 bytes: 'lift the'
        loop.train(spec, claim_run_dir(spec))


def test_instruction_sensitivity_compares_the_suite_instructions_on_the_runs_own_demo_frames(run_dir, folder, tmp_path,
                                                                                              capsys):
    from unifs.evaluate.instruction_sensitivity import main as sensitivity_main, mean_pair_gap

    assert sensitivity_main([str(run_dir), "--demos", "1", "--frames", "0,2"]) == 0
    report = json.loads((run_dir / "eval" / "train-h4-sensitivity" / "sensitivity.json").read_text())
    assert report["instructions"] == [f"lift the {c} cube" for c in COLOURS] and report["frames_per_file"] == 2
    normalizer = ActionNormalizer.load(run_dir / "normalization.json")
    demo_gaps = []
    for t in (0, 2):  # demo 0 of every file is the same scene (collection seeds), so the gap is the target's
        acts = []
        for c in COLOURS:
            with h5py.File(folder / f"lift_{c}_demo.hdf5") as f:
                acts.append(f["data/demo_0/actions"][t])
        demo_gaps.append(mean_pair_gap(normalizer.normalize(np.stack(acts))[:, :3]))
    assert report["demo_spread"] == pytest.approx(np.mean(demo_gaps), abs=1e-6) and report["demo_spread"] > 0
    assert [report["by_frame"][t]["demo_spread"] for t in ("0", "2")] == pytest.approx(demo_gaps, abs=1e-4)
    assert all(row["to_instruction"] > 0 and row["to_frame"] > 0 for row in report["by_frame"].values())
    assert report["instruction_spread"] > 0 and report["empty_spread"] > 0  # random weights: the text reaches the action
    assert "instruction spread" in capsys.readouterr().out and report["film"] is None  # a run without FiLM
    with pytest.raises(SpecError, match="no demo is that long"):
        sensitivity_main([str(run_dir), "--frames", "100000"])


def test_a_grasp_head_trains_on_the_suites_demos_and_the_check_reports_it(folder, tmp_path, capsys):
    """train.grasp_aux_weight on genuine collected demos: every demo has a grasp point (the end effector
    where the gripper first closes, on its named cube), the loss is logged, and the instruction check
    reports the head's gaps per frame."""
    from unifs.data import GraspTargets
    from unifs.evaluate.instruction_sensitivity import main as sensitivity_main

    spec = spec_for(folder, "train.steps=2", "train.log_every=1", "train.grasp_aux_weight=0.5",
                    "train.grasp_aux_frames=4", f"run.dir={tmp_path / 'grasp'}")
    run_dir = claim_run_dir(spec)
    loop.train(spec, run_dir)
    assert "grasp" in (run_dir / "train_log.csv").read_text().splitlines()[0].split(",")
    with h5py.File(folder / "lift_red_demo.hdf5") as f:
        demo = f["data/demo_0"]
        close = int(np.flatnonzero(demo["actions"][:, 6] > 0)[0])
        expected = demo["obs/ee_pos"][close]
    files = open_files(dataset_paths(spec), spec.task.cameras, 0, 0)
    np.testing.assert_allclose(GraspTargets.of(files).points[0], expected, atol=1e-6)
    assert sensitivity_main([str(run_dir), "--demos", "1", "--frames", "0,2"]) == 0
    report = json.loads((run_dir / "eval" / "train-h4-sensitivity" / "sensitivity.json").read_text())
    assert all(row["grasp_to_instruction"] > 0 and row["grasp_to_frame"] > 0 and row["grasp_instruction_spread"] >= 0
               for row in report["by_frame"].values())
    assert "grasp head: spread over instructions" in capsys.readouterr().out


def test_a_grasp_boost_trains_its_first_steps_at_the_boosted_weight(folder, tmp_path):
    """train.grasp_aux_boost=4 for 2 steps at weight 0.5: those steps are a weight-2.0 training's, bit for bit
    (0.5 x 4 is 2.0 exactly); the steps after them are another training's; boosted for all steps it is that
    training."""
    def trained(name: str, *extra: str):
        spec = spec_for(folder, "train.steps=4", "train.ema_decay=0", "train.checkpoint_every=100",
                        "train.grasp_aux_frames=4", f"run.dir={tmp_path / name}", *extra)
        run_dir = claim_run_dir(spec)
        loop.train(spec, run_dir)
        losses = [line.split(",")[1] for line in (run_dir / "train_log.csv").read_text().splitlines()[1:]]
        return losses, torch.load(run_dir / "checkpoint.pt", weights_only=False)["model"]

    heavy, heavy_weights = trained("heavy", "train.grasp_aux_weight=2.0")
    boosted, _ = trained("boosted", "train.grasp_aux_weight=0.5", "train.grasp_aux_boost=4",
                         "train.grasp_aux_boost_steps=2")
    always, always_weights = trained("always", "train.grasp_aux_weight=0.5", "train.grasp_aux_boost=4",
                                     "train.grasp_aux_boost_steps=4")
    assert len(heavy) == 4 and boosted[:2] == heavy[:2] and boosted[2:] != heavy[2:]
    assert always == heavy and all(torch.equal(always_weights[k], v) for k, v in heavy_weights.items())


def test_the_grasp_check_scales_by_the_demos_the_run_trained_on(folder, tmp_path):
    """With data.num_demos, a file's later demos are not trained on, so they must not move the grasp points'
    centre and scale by which the check measures the head's gaps: here each file gets a second demo whose
    grasp point lies 5 cm off, and a run on its first demo only is checked with the training's statistics."""
    import shutil

    from unifs.data.build import build_loader
    from unifs.evaluate.instruction_sensitivity import main as sensitivity_main

    padded = tmp_path / "lift_colors"
    shutil.copytree(folder, padded)
    for c in COLOURS:
        with h5py.File(padded / f"lift_{c}_demo.hdf5", "r+") as f:
            f.copy("data/demo_0", "data/demo_1")
            f["data/demo_1/obs/ee_pos"][...] = f["data/demo_1/obs/ee_pos"][()] + np.float32([0.05, 0.0, 0.0])
    spec = spec_for(padded, "data.num_demos=1", "train.steps=2", "train.grasp_aux_weight=0.5",
                    f"run.dir={tmp_path / 'first_demos'}")
    run_dir = claim_run_dir(spec)
    loop.train(spec, run_dir)
    trained = build_loader(spec, dataset_paths(spec)).grasp
    assert sensitivity_main([str(run_dir), "--demos", "1", "--frames", "0"]) == 0
    scaling = json.loads((run_dir / "eval" / "train-h4-sensitivity" / "sensitivity.json").read_text())["grasp_scaling"]
    assert scaling["scale"] == pytest.approx(trained.scale, abs=1e-6) and scaling["scale"] > 0
    np.testing.assert_allclose(scaling["mean"], trained.mean, atol=1e-6)
    everything = build_loader(load_spec(run_dir, ["data.num_demos=0"]), dataset_paths(spec)).grasp
    assert abs(everything.mean[0] - trained.mean[0]) > 0.02  # the padded demos would have moved it
