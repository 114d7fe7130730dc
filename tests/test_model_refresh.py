"""Drift-triggered and random refresh (unifs/model/refresh.py) on the micro model: the exact limits
(thresholds 0 = every step, thresholds infinite = the maximum intervals' fixed schedule), nesting, the
drift that decides, and the random control's seeding."""
from __future__ import annotations

import math

import pytest
import torch

from model_helpers import micro_policy, single_thread, temporal_batch  # noqa: F401
from unifs.errors import SpecError
from unifs.model import InferenceEngine, Observation
from unifs.model.refresh import make_refresh, probe_drift, probe_keys, refresh_order

pytestmark = pytest.mark.usefixtures("single_thread")
INF = math.inf


def run(policy, obs: Observation, refresh=None, intervals=(1, 2, 4, 8, 16), seed=None):
    engine = InferenceEngine(policy, list(intervals), refresh=refresh)
    engine.reset(seed)
    chunks = torch.stack([engine.step(obs[0, t]) for t in range(obs.leading_shape[1])])
    return chunks, engine.history


def scene(policy, k: int = 24, changes=(0, 5, 6, 13)) -> Observation:
    """Images that stay put except at `changes` (a new random scene there), proprio moving every step."""
    obs = temporal_batch(policy, k=k, seed=3)
    held = obs.images.clone()
    for t in range(k):
        if t not in changes:
            held[:, t] = held[:, t - 1]
    return Observation(held, obs.proprio, obs.text_ids)


def test_zero_thresholds_give_the_actions_of_every_group_every_step():
    policy = micro_policy()
    obs = scene(policy)
    fixed, _ = run(policy, obs, intervals=[1] * 5)
    drift, history = run(policy, obs, make_refresh(policy, "drift", [1] * 5, thresholds=[0] * 5))
    torch.testing.assert_close(drift, fixed, rtol=0, atol=1e-6)
    assert all(h["groups_ran"] == [0, 1, 2, 3, 4] for h in history)
    assert all(h["why"] == ["every", "drift", "drift", "drift", "drift"] for h in history[1:])
    sixteen, _ = run(policy, obs)
    assert (sixteen - fixed).abs().max() > 1e-4  # the comparison can fail: caching changes the actions


def test_infinite_thresholds_give_the_fixed_schedule_of_the_maximum_intervals():
    policy = micro_policy()
    obs = temporal_batch(policy, k=20, seed=2)
    fixed, fixed_history = run(policy, obs)
    refresh = make_refresh(policy, "drift", [1] * 5, thresholds=[0, INF, INF, INF, INF], max_intervals=[1, 2, 4, 8, 16])
    drift, history = run(policy, obs, refresh)
    torch.testing.assert_close(drift, fixed, rtol=0, atol=1e-6)
    assert [h["groups_ran"] for h in history] == [h["groups_ran"] for h in fixed_history]
    assert history[0]["why"] == ["every"] + ["start"] * 4
    assert history[8]["why"] == ["every", "nested", "nested", "max"]  # t = 8: group 3's maximum
    assert history[2]["drift"] == {1: pytest.approx(history[2]["drift"][1])} and history[2]["check_flops"] > 0
    ones, _ = run(policy, obs, intervals=[1] * 5)
    assert (ones - fixed).abs().max() > 1e-4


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
        assert ran == list(range(len(ran)))  # nested: a prefix 0..m
        for g, value in h["drift"].items():  # the drift compared is 1 - cos of the probe since the last refresh
            now = [engine.cache[k] for k in probe_keys(policy)[g]]
            assert value == pytest.approx(probe_drift(reference[g], now), abs=1e-6)
            assert (g in ran) == (value >= thresholds[g]) or h["why"][g] in ("max", "nested")
        for g in ran:
            reference[g] = [engine.cache[k].clone() for k in probe_keys(policy)[g]]
    history = engine.history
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
