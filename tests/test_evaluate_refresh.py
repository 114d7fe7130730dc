"""eval.refresh through a real evaluation: one short micro episode (untrained weights, Lift at 16 px) in
each mode, and what latency.csv and eval.json's `refresh` then say; the spec's refusals."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import torch

from unifs.config import load_spec
from unifs.errors import SpecError
from unifs.evaluate.runner import eval_label, evaluate
from unifs.sweep.plan import eval_hash

ROOT = Path(__file__).resolve().parents[1]
UNIFS = ROOT / "experiments" / "unifs.yaml"
BASE = ["model=micro", "task.camera_size=16", "eval.untrained=true", "eval.episodes=1", "eval.max_steps=24"]
MODES = {  # Lift predicts every 4 env steps: 6 prediction steps
    "fixed": [],
    # group 1 by drift at every step (threshold 0), group 2 only at its maximum (4), group 1 then nested
    "drift": ["eval.refresh=drift", "eval.drift_thresholds=[0,0,.inf,.inf,.inf]", "eval.max_intervals=[1,4,4,8,16]"],
    "random": ["eval.refresh=random", "eval.refresh_probs=[1,0.5,0.5,0.5,0.5]", "eval.max_intervals=[1,2,4,8,16]"],
}


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("run")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        specs = {m: load_spec(UNIFS, [*BASE, *ov, f"run.dir={run_dir}"]) for m, ov in MODES.items()}
        return {m: (spec, evaluate(spec, run_dir)) for m, spec in specs.items()}
    finally:
        torch.set_num_threads(before)


def latency_rows(out: Path) -> list[dict]:
    with open(out / "latency.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_each_mode_has_its_own_label_and_eval_hash(evaluated):
    specs = [spec for spec, _ in evaluated.values()]
    assert len({eval_label(s) for s in specs}) == len({eval_hash(s) for s in specs}) == 3
    assert evaluated["drift"][1].name == "drift-t0-inf-inf-inf-m4-4-8-16-h4-untrained"
    assert evaluated["random"][1].name == "random-p0.5-0.5-0.5-0.5-m2-4-8-16-h4-untrained"


def test_latency_csv_says_which_groups_ran_and_why(evaluated):
    reasons = {}
    for mode, (_, out) in evaluated.items():
        rows = latency_rows(out)
        assert len(rows) == 6
        for r in rows:
            assert len(r["why"].split("+")) == len(r["groups_ran"].split("+")) and r["why"].startswith("every")
        reasons[mode] = {w for r in rows for w in r["why"].split("+")}
    assert reasons["fixed"] == {"every", "schedule"}
    assert reasons["drift"] == {"every", "start", "drift", "max", "nested"}
    assert {"every", "start", "max", "random"} >= reasons["random"] >= {"every", "start"}
    drift = latency_rows(evaluated["drift"][1])
    assert drift[4]["groups_ran"] == "0+1+2" and drift[4]["why"] == "every+nested+max"  # t = 4: group 2's maximum
    assert drift[1]["drift"].startswith("1=") and int(drift[1]["check_flops"]) > 0  # compared, and counted
    assert drift[0]["drift"] == "" and drift[0]["check_flops"] == "0"


def test_eval_json_refresh_summary_agrees_with_the_steps(evaluated):
    for mode, (_, out) in evaluated.items():
        ev = json.loads((out / "eval.json").read_text())
        summary, rows = ev["refresh"], latency_rows(out)
        assert summary["mode"] == mode and summary["steps"] == len(rows)
        ran = [[int(g) for g in r["groups_ran"].split("+")] for r in rows]
        flops = sum(sum(ev["group_flops"][g] for g in r) + int(row["check_flops"]) for r, row in zip(ran, rows))
        assert summary["flops_per_step"] == pytest.approx(flops / len(rows))
        assert summary["speedup"] == pytest.approx(sum(ev["group_flops"]) / summary["flops_per_step"])
        for g, group in enumerate(summary["groups"]):
            assert group["refresh_rate"] == pytest.approx(sum(g in r for r in ran) / len(rows))
        assert (summary["check_flops_per_step"] > 0) == (mode == "drift")
    drift = json.loads((evaluated["drift"][1] / "eval.json").read_text())["refresh"]
    one, two = drift["groups"][1], drift["groups"][2]
    assert one["trigger_prob"] == 1.0 and one["why"]["drift"] == one["comparisons"] == 4  # threshold 0
    assert two["trigger_prob"] == 0.0 and two["why"] == {"start": 1, "max": 1}  # threshold infinite
    assert one["drift_share"] == pytest.approx(4 / 6) and drift["drift_share"] == pytest.approx(4 / 10)
    fixed = json.loads((evaluated["fixed"][1] / "eval.json").read_text())
    assert fixed["refresh"]["intervals"] == fixed["schedule"]["intervals"] == [1, 2, 4, 8, 16]


@pytest.mark.parametrize("overrides, key", [
    (["eval.refresh=sometimes"], "eval.refresh"),
    (["eval.drift_thresholds=[0,1,1,1,1]"], "eval.drift_thresholds"),  # fixed mode reads no thresholds
    (["eval.refresh=drift"], "eval.drift_thresholds"),  # one per group required
    (["eval.refresh=drift", "eval.drift_thresholds=[0.1,0,0,0,0]"], "eval.drift_thresholds"),
    (["eval.refresh=drift", "eval.drift_thresholds=[0,0,0,0,0]", "eval.max_intervals=[1,4,2,8,8]"], "eval.max_intervals"),
    (["eval.refresh=drift", "eval.drift_thresholds=[0,0,0,0,0]", "eval.schedule=ratio_4x"], "eval.refresh"),
    (["eval.refresh=drift", "eval.drift_thresholds=[0,0,0,0,0]", "eval.capture=compile"], "eval.capture"),
    (["eval.refresh=random", "eval.refresh_probs=[1,2,0,0,0]"], "eval.refresh_probs"),
    (["eval.refresh=random", "eval.refresh_probs=[1,1,1,1,1]", "components.fsa=false"], "eval.refresh"),
])
def test_bad_refresh_settings_are_refused_naming_the_key(overrides, key):
    with pytest.raises(SpecError) as err:
        load_spec(UNIFS, overrides)
    assert err.value.key == key and key in str(err.value)


def test_the_sweep_results_of_the_modes_feed_the_frontier(evaluated, tmp_path):
    """results.csv as the sweep writes it from these evaluations, then analysis.frontier on it."""
    from analysis import frontier
    from unifs.config import training_hash
    from unifs.sweep.expand import Row
    from unifs.sweep.plan import Planned
    from unifs.sweep.results import write_results

    planned = [Planned(Row(mode, {"setting": mode}, tuple(MODES[mode]), UNIFS), spec, training_hash(spec), out.parent.parent, out)
               for mode, (spec, out) in evaluated.items()]
    rows = write_results(tmp_path, planned)
    assert [r["refresh"] for r in rows] == list(MODES)
    assert rows[1]["drift_share"] == pytest.approx(0.4) and rows[1]["intervals"] == "1-4-4-8-16"
    assert frontier.main([str(tmp_path)]) == 0
    with open(tmp_path / "analysis" / "frontier.csv", newline="") as f:
        out = {r["label"]: r for r in csv.DictReader(f)}
    assert out["drift"]["matched_random_probs"] == "[1,1,0,0,0]"  # group 1 at every comparison, the rest never
    assert float(out["drift"]["flops_per_step"]) == pytest.approx(rows[1]["flops_per_step"], abs=0.5)


def test_trace_holds_why_and_the_compared_drift_for_the_rerun_recording(evaluated, tmp_path):
    import numpy as np

    from analysis import drift_rerun
    from analysis.io import load_trace

    fixed, drift = (load_trace(evaluated[m][1]) for m in ("fixed", "drift"))
    assert np.isnan(fixed["refresh_drift"]).all() and not drift_rerun.has_refresh(fixed)
    rows = latency_rows(evaluated["drift"][1])
    assert list(drift["why"]) == [r["why"] for r in rows]
    compared = [" ".join(f"{g}={v:.6g}" for g, v in enumerate(step) if np.isfinite(v)) for step in drift["refresh_drift"]]
    assert compared == [r["drift"] for r in rows]
    assert list(drift["refresh_thresholds"]) == [0, 0, np.inf, np.inf, np.inf]
    assert drift_rerun.write_recording(drift, tmp_path / "drift.rrd", "drift").stat().st_size > 0
