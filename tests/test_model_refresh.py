"""Drift-triggered and random refresh (unifs/model/refresh.py) on the micro model: the exact limits
(thresholds 0 = every step, thresholds infinite = the maximum intervals' fixed schedule), nesting, the
drift that decides, and the random control's seeding."""
from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from model_helpers import micro_policy, single_thread, temporal_batch  # noqa: F401
from unifs.config.compose import load_yaml
from unifs.errors import SpecError
from unifs.model import InferenceEngine, Observation
from unifs.model.refresh import make_refresh, probe_drift, probe_keys, refresh_order

pytestmark = pytest.mark.usefixtures("single_thread")
INF = math.inf
REPO = Path(__file__).resolve().parents[1]


def named(schedule: str) -> list[int]:
    """The intervals of experiments/schedule/NAME.yaml."""
    return list(load_yaml(REPO / "experiments" / "schedule" / f"{schedule}.yaml")["schedule"]["intervals"])


def run(policy, obs: Observation, refresh=None, intervals=None, seed=None):
    engine = InferenceEngine(policy, list(intervals or named("ratio_16x")), refresh=refresh)
    engine.reset(seed)
    chunks = torch.stack([engine.step(obs[0, t]) for t in range(obs.leading_shape[1])])
    return chunks, engine.history


def assert_nested(history: list[dict]) -> None:
    """Every step runs a prefix 0..m of the groups, group 0 always, with one reason per group that ran."""
    for h in history:
        assert h["groups_ran"] == list(range(len(h["groups_ran"]))) and h["groups_ran"][:1] == [0], h
        assert len(h["why"]) == len(h["groups_ran"]) and h["why"][0] == "every", h


def scene(policy, k: int = 24, changes=(0, 5, 6, 13)) -> Observation:
    """Images that stay put except at `changes` (a new random scene there), proprio moving every step."""
    obs = temporal_batch(policy, k=k, seed=3)
    held = obs.images.clone()
    for t in range(k):
        if t not in changes:
            held[:, t] = held[:, t - 1]
    return Observation(held, obs.proprio, obs.text_ids)


def test_zero_thresholds_give_the_actions_of_ratio_1x():
    policy = micro_policy()
    obs = scene(policy)
    ones = named("ratio_1x")
    fixed, _ = run(policy, obs, intervals=ones)
    drift, history = run(policy, obs, make_refresh(policy, "drift", ones, thresholds=[0] * len(ones)))
    torch.testing.assert_close(drift, fixed, rtol=0, atol=1e-6)
    assert all(h["groups_ran"] == list(range(len(ones))) for h in history)
    assert history[0]["why"] == ["every"] + ["start"] * 4
    assert all(h["why"] == ["every"] + ["drift"] * 4 for h in history[1:])
    assert all(set(h["drift"]) == {1, 2, 3, 4} and h["check_flops"] > 0 for h in history[1:])
    sixteen, _ = run(policy, obs)
    assert (sixteen - fixed).abs().max() > 1e-4  # the comparison can fail: caching changes the actions


def test_infinite_thresholds_give_the_actions_of_ratio_16x():
    policy = micro_policy()
    obs = temporal_batch(policy, k=20, seed=2)
    sixteen = named("ratio_16x")
    assert sixteen == [1, 2, 4, 8, 16]
    fixed, fixed_history = run(policy, obs, intervals=sixteen)
    refresh = make_refresh(policy, "drift", sixteen, thresholds=[0, INF, INF, INF, INF], max_intervals=sixteen)
    drift, history = run(policy, obs, refresh)
    torch.testing.assert_close(drift, fixed, rtol=0, atol=1e-6)
    assert [h["groups_ran"] for h in history] == [h["groups_ran"] for h in fixed_history]
    assert history[0]["why"] == ["every"] + ["start"] * 4
    assert history[8]["why"] == ["every", "max", "max", "max"]  # t = 8: groups 1-3 reach their maxima
    assert set(history[1]["drift"]) == {1} and set(history[2]["drift"]) == {2}  # compared, never reached
    assert history[16]["drift"] == {} and history[16]["check_flops"] == 0  # every group forced: nothing compared
    ones, _ = run(policy, obs, intervals=named("ratio_1x"))
    assert (ones - fixed).abs().max() > 1e-4


def test_random_refresh_at_probability_1_and_0_gives_the_fixed_schedules():
    policy = micro_policy()
    obs = temporal_batch(policy, k=18, seed=5)
    ones, sixteen = named("ratio_1x"), named("ratio_16x")
    always, history = run(policy, obs, make_refresh(policy, "random", ones, probs=[1] * 5, seed=3), seed=0)
    torch.testing.assert_close(always, run(policy, obs, intervals=ones)[0], rtol=0, atol=1e-6)
    assert all(h["why"] == ["every"] + ["random"] * 4 for h in history[1:])
    never, history = run(policy, obs, make_refresh(policy, "random", ones, probs=[1, 0, 0, 0, 0],
                                                   max_intervals=sixteen, seed=3), seed=0)
    fixed, fixed_history = run(policy, obs, intervals=sixteen)
    torch.testing.assert_close(never, fixed, rtol=0, atol=1e-6)
    assert [h["groups_ran"] for h in history] == [h["groups_ran"] for h in fixed_history]
    assert not any("random" in h["why"] for h in history) and history[1]["why"] == ["every"]
    assert all(h["drift"] == {} and h["check_flops"] == 0 for h in history)  # a draw reads no features


@pytest.mark.parametrize("mode", ["drift", "random"])
def test_nesting_holds_under_any_thresholds_probabilities_and_maxima(mode):
    policy = micro_policy()
    obs = scene(policy, k=30)
    gen = torch.Generator().manual_seed(11)
    for max_intervals in ([1, 3, 4, 9, 10], [1, 1, 5, 5, 7], []):
        values = [0.0] + torch.rand(4, generator=gen).tolist()
        settings = {"thresholds": [v * 0.1 for v in values]} if mode == "drift" else {"probs": [1.0] + values[1:]}
        _, history = run(policy, obs, make_refresh(policy, mode, [1] * 5, max_intervals=max_intervals, seed=1,
                                                   **settings), seed=2)
        assert_nested(history)
        last = [0] * 5
        for h in history[1:]:  # a maximum that passed forces its group, and with it every faster group
            due = [g for g in range(1, 5) if max_intervals and h["t"] - last[g] >= max_intervals[g]]
            assert set(due) <= set(h["groups_ran"]), h
            for g in h["groups_ran"]:
                last[g] = h["t"]
            assert all(w == "max" for g, w in enumerate(h["why"]) if g in due)
        if max_intervals == [1, 3, 4, 9, 10]:
            assert any("nested" in h["why"] for h in history)  # t = 4: group 2's maximum, group 1 only 1 step old


def test_the_probe_of_each_group_is_the_last_faster_layer_it_reads():
    policy = micro_policy()
    assert probe_keys(policy) == {0: [], 1: ["dinov2.1", "siglip.1"], 2: ["dinov2.2", "siglip.2"], 3: ["llm.0"],
                                  4: ["llm.1"]}
    order = [u.name for u in refresh_order(policy)]
    assert sorted(order) == sorted(u.name for u in policy.units)
    assert order.index("siglip.1") < order.index("dinov2.2")  # group 1 is decided with both towers' input fresh
    for unit in refresh_order(policy):  # every read is written before
        assert all(order.index(k) < order.index(unit.name) for k in unit.reads if k in order)


def test_a_group_refreshes_when_its_input_drifted_and_only_after_the_faster_one():
    policy = micro_policy()
    obs = scene(policy)
    thresholds = [0, 0.05, 0.05, 0.05, 0.05]
    engine = InferenceEngine(policy, [1] * 5, refresh=make_refresh(policy, "drift", [1] * 5, thresholds=thresholds,
                                                                    max_intervals=[1, 4, 8, 16, 16]))
    engine.reset()
    reference = {}
    for t in range(obs.leading_shape[1]):
        engine.step(obs[0, t])
        h = engine.history[-1]
        ran = h["groups_ran"]
        for g, value in h["drift"].items():  # the drift compared is 1 - cos of the probe since the last refresh
            now = [engine.cache[k] for k in probe_keys(policy)[g]]
            assert value == pytest.approx(probe_drift(reference[g], now), abs=1e-6)
            assert (g in ran) == (value >= thresholds[g]) or h["why"][g] in ("max", "nested")
        for g in ran:
            reference[g] = [engine.cache[k].clone() for k in probe_keys(policy)[g]]
    history = engine.history
    assert_nested(history)
    changed = {5, 6, 13}
    assert all(h["why"][1] == "drift" for h in history if h["t"] in changed)  # a new scene is drift
    quiet = [h for h in history if h["t"] not in changed and h["t"]]
    assert any(h["groups_ran"] == [0] for h in quiet)  # and an unchanged scene is not
    assert {"drift", "max"} <= {w for h in history for w in h["why"]}


def decisions(refresh, seed: int, steps: int) -> list[list[int]]:
    refresh.reset(seed)
    out = []
    for t in range(steps):
        refresh.begin(t)
        out.append(list(refresh.end({}).groups_ran))
    return out


def test_random_refresh_is_nested_seeded_and_near_its_probabilities():
    policy = micro_policy()
    probs = [1, 0.5, 0.5, 1, 0.5]
    make = lambda: make_refresh(policy, "random", [1] * 5, probs=probs, seed=7)  # noqa: E731
    r = make()
    draws = [decisions(r, seed, 400) for seed in (0, 1)]
    assert decisions(make(), 0, 400) == draws[0] != draws[1]
    steps = draws[0][1:]
    assert all(g == list(range(len(g))) for g in steps)
    rate = [sum(g in s for s in steps) / len(steps) for g in range(5)]
    assert rate[0] == 1 and rate[1] == pytest.approx(0.5, abs=0.08) and rate[2] == pytest.approx(0.25, abs=0.07)
    assert rate[3] == rate[2] and rate[4] == pytest.approx(0.125, abs=0.05)
    obs = temporal_batch(policy, k=6, seed=4)  # and the engine runs exactly the drawn groups
    _, history = run(policy, obs, make(), seed=0)
    assert [h["groups_ran"] for h in history] == draws[0][:6]


def test_bad_refresh_settings_are_refused():
    policy = micro_policy()
    with pytest.raises(SpecError, match="group 0"):
        make_refresh(policy, "drift", [1] * 5, thresholds=[0.1, 0, 0, 0, 0])
    with pytest.raises(SpecError, match="one per group"):
        make_refresh(policy, "drift", [1] * 5, thresholds=[0, 0])
    with pytest.raises(SpecError, match="capture"):
        InferenceEngine(policy, [1] * 5, capture="compile", refresh=make_refresh(policy, "drift", [1] * 5, thresholds=[0] * 5))
    with pytest.raises(SpecError, match="refresh_probs|group 0"):
        make_refresh(policy, "random", [1] * 5, probs=[0.5, 1, 1, 1, 1])
