"""Drift, honestly measured, on a real evaluation: a micro policy (random weights) on Lift, one episode of
18 prediction steps, evaluated cached (the training schedule, [1, 2, 4, 8, 16]) and fresh (ratio_1x),
then analysis.cosine_dynamics over both."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from analysis import cosine_dynamics
from analysis.io import load_drift
from unifs.config import load_spec
from unifs.evaluate.runner import evaluate

ROOT = Path(__file__).resolve().parents[1]
UNIFS = ROOT / "experiments" / "unifs.yaml"
STEPS = 18  # exec horizon 1: one prediction step per env step, so the interval-16 group refreshes at step 16
INTERVALS = [1, 2, 4, 8, 16]


@pytest.fixture(scope="module")
def evaluations(tmp_path_factory) -> tuple[Path, Path, Path]:
    run = tmp_path_factory.mktemp("run")
    common = ["model=micro", "task.camera_size=16", "eval.episodes=1", "eval.exec_horizon=1",
              f"eval.max_steps={STEPS}", "eval.untrained=true", "train.device=cpu", f"run.dir={run}"]
    cached = evaluate(load_spec(UNIFS, common), run)
    fresh = evaluate(load_spec(UNIFS, common + ["eval.schedule=ratio_1x"]), run)
    return run, cached, fresh


def test_the_evaluations_record_drift_between_refreshes(evaluations) -> None:
    _, cached, fresh = evaluations
    assert json.loads((cached / "eval.json").read_text())["schedule"] == {"name": "ratio_16x", "intervals": INTERVALS}
    assert json.loads((fresh / "eval.json").read_text())["schedule"] == {"name": "ratio_1x", "intervals": [1] * 5}
    d = load_drift(cached)
    assert d.drift.shape[:2] == (1, STEPS - 1) and d.refresh_drift.shape == d.drift.shape
    groups = dict(zip(d.layers, d.layer_groups.tolist()))  # experiments/model/micro.yaml's groups
    assert [groups[f"llm.{i}"] for i in range(4)] == [2, 3, 4, 4]
    assert [groups[f"siglip.{i}"] for i in range(4)] == [0, 0, 1, 2] == [groups[f"vision.{i}"] for i in range(4)]
    intervals = np.array(INTERVALS)[d.layer_groups]
    mask = cosine_dynamics.refresh_mask(d)[0]
    steps = np.arange(1, STEPS)[:, None]  # transition t ends at step t + 1
    assert (mask == (steps % intervals[None, :] == 0)).all()
    assert (np.isfinite(d.refresh_drift[0]) == mask).all()
    # the cached engine holds a layer between refreshes: into a refresh, the drift from the previous
    # step is the drift from the previous refresh
    np.testing.assert_allclose(d.refresh_drift[0][mask], d.drift[0][mask], rtol=1e-4, atol=1e-6)

    cached_layers = intervals > 1
    assert cached_layers.sum() >= 10
    per_step, between = d.drift[0][:, cached_layers], d.refresh_drift[0][:, cached_layers]
    held = ~mask[:, cached_layers]
    assert np.abs(per_step[held]).max() < 1e-6  # (a): zero between refreshes, by construction (float noise)
    # (c): a cached vision or LLM layer does move from refresh to refresh (the random expert's last blocks
    # barely move at all, so they are left out of this bound)
    features = np.array([not name.startswith("expert.") for name in d.layers])[cached_layers]
    assert features.sum() >= 10 and (between[:, features][~held[:, features]] > 1e-4).all()

    f = load_drift(fresh)
    assert f.groups_ran[0, :STEPS].all()
    np.testing.assert_allclose(f.refresh_drift, f.drift, rtol=1e-4, atol=1e-6)  # every step is a refresh
    assert (f.drift[0][:, cached_layers] > 1e-6).mean() > 0.9  # computed fresh, the same layers move every step


def test_the_analysis_labels_fresh_cached_and_between_refreshes(evaluations) -> None:
    run, cached, fresh = evaluations
    out = run / "figures"
    assert cosine_dynamics.main([str(run), "--out", str(out)]) == 0
    with open(out / "drift_stats.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    layers = load_drift(cached).layers
    by = {(r["eval_dir"], r["measure"], r["layer"]): r for r in rows}
    assert len(rows) == 3 * len(layers)
    assert {(r["eval_dir"], r["measure"], r["schedule"]) for r in rows} == {
        (str(fresh), "fresh", "ratio_1x[1-1-1-1-1]"), (str(cached), "cached", "ratio_16x[1-2-4-8-16]"),
        (str(cached), "between-refreshes", "ratio_16x[1-2-4-8-16]")}
    slowest = by[(str(cached), "between-refreshes", "llm.3")]
    assert (slowest["interval"], slowest["n"]) == ("16", "1") and float(slowest["median"]) > 1e-4
    held = by[(str(cached), "cached", "llm.3")]
    assert held["n"] == str(STEPS - 1) and float(held["median"]) < 1e-6  # 16 of its 17 transitions are held
    assert int(by[(str(cached), "between-refreshes", "llm.0")]["n"]) == (STEPS - 1) // 4
    assert by[(str(fresh), "fresh", "llm.3")]["n"] == str(STEPS - 1)
    sources = cosine_dynamics.load_sources(cosine_dynamics.parser().parse_args([str(run)]))
    assert [s.schedule.label for s in sources] == ["fresh (1x)", "cached (ratio_16x[1-2-4-8-16])"]
    assert (out / "cosine_dynamics.png").stat().st_size > 10_000
