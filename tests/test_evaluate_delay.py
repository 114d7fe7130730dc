"""Latency-aware evaluation (eval.delay): which actions the simulator runs while a prediction is
computed, exactly; a genuine Lift episode's action sequence under a delay; what eval.json and
latency.csv then say; the spec's refusals."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from unifs.config import load_spec
from unifs.data import ActionNormalizer
from unifs.envs import EpisodeSlot, make_env
from unifs.errors import SpecError
from unifs.evaluate.closed_loop import run_episode
from unifs.evaluate.delay import Delay, hold_action, plan
from unifs.evaluate.runner import eval_label, evaluate
from unifs.sweep.plan import eval_hash

ROOT = Path(__file__).resolve().parents[1]
UNIFS = ROOT / "experiments" / "unifs.yaml"
T, D = 8, 7


def chunk_of(k: int) -> np.ndarray:
    """A chunk whose entry (i, 0) is 10 k + i, so each action says where it came from; gripper +1."""
    chunk = np.zeros((T, D))
    chunk[:, 0] = 10 * k + np.arange(T)
    chunk[:, 6] = 1.0
    return chunk


def test_without_delay_a_chunk_runs_its_first_exec_horizon_actions():
    run, left = plan(chunk_of(1), chunk_of(0)[4:], 0, 4, None)
    assert np.array_equal(run, chunk_of(1)[:4]) and np.array_equal(left, chunk_of(1)[4:])


def test_the_world_runs_the_previous_chunk_then_holds_and_the_stale_actions_are_skipped():
    run, left = plan(chunk_of(1), chunk_of(0)[6:], 3, 4, chunk_of(0)[5])
    assert list(run[:, 0]) == [6, 7, 0, 13, 14, 15, 16]  # leftover 6, 7, a hold, then chunk 1 from index 3
    assert np.array_equal(run[2], hold_action(chunk_of(0)[7], D)) and run[2, 6] == 1.0  # no motion, gripper kept
    assert list(left[:, 0]) == [17]
    run, _ = plan(chunk_of(1), np.empty(0), 2, 4, None)  # the episode's first prediction: nothing to run yet
    assert np.array_equal(run[:2], [hold_action(None, D)] * 2) and run[0, 6] == -1.0
    run, left = plan(chunk_of(1), np.empty(0), 20, 4, None)  # slower than the chunk: its last action only
    assert list(run[20:, 0]) == [17] and len(run) == 21 and len(left) == 0


def test_a_step_lasts_ceil_of_its_latency_over_the_control_period():
    record = {"ms": 50.0, "groups_ran": [0, 1, 3]}
    assert Delay("none").steps(record) == 0
    assert Delay("measured", 20.0).steps(record) == 1
    assert Delay("measured", 20.0).steps({**record, "ms": 50.5}) == 2
    assert Delay("measured", 20.0).steps({**record, "ms": 0.0}) == 0
    model = Delay("model", 20.0, (12.3, 5.0, 5.0, 40.0, 100.0))
    assert model.step_ms(record) == pytest.approx(57.3) and model.steps(record) == 2
    assert model.steps({"ms": 0.0, "groups_ran": [0]}) == 1


class Scripted:
    """A stand-in engine: prediction k returns chunk_of(k) (normalised = raw with an identity
    normaliser), and says each step took `ms`."""

    def __init__(self, ms: float):
        self.ms, self.history, self.last_hidden = ms, [], {}

    def reset(self, seed=None):
        self.history = []

    def step(self, obs):
        k = len(self.history)
        self.history.append({"ms": self.ms, "groups_ran": [0], "why": ["every"], "drift": {}, "checked": [],
                             "check_flops": 0})
        return torch.from_numpy(chunk_of(k) * 1e-3).float()  # tiny motions: the cube stays where it is


@pytest.fixture(scope="module")
def lift_env():
    spec = load_spec(UNIFS, ["model=micro", "task.camera_size=16"])
    env = make_env(spec.task)
    sent: list[np.ndarray] = []
    step = env.step
    env.step = lambda action, render=True: (sent.append(np.array(action)), step(action, render))[1]
    yield spec, env, sent
    env.close()


@pytest.mark.parametrize("ms, expected", [
    (0.0, [0, 1, 2, 3, 10, 11, 12, 13, 20, 21, 22, 23]),  # synchronous: the world waits
    (60.0, [0, 0, 2, 3, 4, 5, 6, 7, 12, 13, 14, 15]),  # 2 steps: holds, then chunk 0 from 2; leftover 6, 7, then chunk 1 from 2
])
def test_a_genuine_episode_runs_the_planned_actions(lift_env, ms, expected):
    spec, env, sent = lift_env
    sent.clear()
    ep = run_episode(env, Scripted(ms), ActionNormalizer.identity(D), lambda obs: obs, cameras=spec.task.cameras,
                     slot=EpisodeSlot(0, 7, 0), max_steps=12, exec_horizon=4, keep_frames=False,
                     delay=Delay("measured", 20.0))
    assert ep.length == 12 and not ep.success
    assert [round(a[0] * 1e3) for a in sent] == expected
    assert [s["delay"] for s in ep.steps] == ([0, 0, 0] if ms == 0 else [2, 2])


def test_an_evaluation_records_the_delay_of_every_prediction(tmp_path):
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        spec = load_spec(UNIFS, ["model=micro", "task.camera_size=16", "eval.untrained=true", "eval.episodes=1",
                                 "eval.max_steps=24", "eval.delay=model", "eval.group_ms=[40,5,5,5,100]",
                                 f"run.dir={tmp_path}"])
        out = evaluate(spec, tmp_path)
    finally:
        torch.set_num_threads(before)
    assert out.name == "train-h4-dmodel-40-5-5-5-100-untrained"
    report = json.loads((out / "eval.json").read_text())
    delay = report["delay"]
    assert delay["mode"] == "model" and delay["control_period_ms"] == pytest.approx(50.0)
    with open(out / "latency.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    passed = [int(r["delay_steps"]) for r in rows]
    # 40 ms alone is 1 step; with group 4 (every 16 steps: the first prediction) 155 ms, 4 steps
    assert passed[0] == 4 and set(passed[1:]) <= {1, 2} and sum(passed) == pytest.approx(delay["mean_steps"] * len(rows))
    assert delay["steps_histogram"] == {str(d): passed.count(d) for d in sorted(set(passed))}


def test_a_synchronous_evaluation_keeps_its_label_and_evaluation_hash():
    spec = load_spec(UNIFS)
    delayed = load_spec(UNIFS, ["eval.delay=measured"])
    assert eval_label(spec) == "train-h4" and eval_label(delayed) == "train-h4-dmeasured"
    assert eval_hash(spec) == eval_hash(load_spec(UNIFS, ["eval.delay=none", "eval.group_ms=[]"]))
    assert eval_hash(delayed) != eval_hash(spec)


@pytest.mark.parametrize("overrides, key", [
    (["eval.delay=later"], "eval.delay"),
    (["eval.group_ms=[1,1,1,1,1]"], "eval.group_ms"),  # without delay=model
    (["eval.delay=model"], "eval.group_ms"),
    (["eval.delay=model", "eval.group_ms=[1,1,1]"], "eval.group_ms"),
    (["eval.delay=model", "eval.group_ms=[1,1,-1,1,1]"], "eval.group_ms"),
])
def test_a_bad_delay_spec_is_refused_with_its_key(overrides, key):
    with pytest.raises(SpecError) as err:
        load_spec(UNIFS, overrides)
    assert key in str(err.value)
