"""analysis.frontier on a small synthetic sweep output (results.csv and one drift row's eval.json, in
the layout unifs.sweep writes) with known fronts, savings and matched random control."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from analysis import frontier
from analysis.io import InputError
from unifs.results_schema import RESULTS_COLUMNS

# label: (refresh, maxima or intervals, flops per step, success rate, mean latency ms)
SETTINGS = {
    "fixed/n1-1-1-1-1": ("fixed", "1-1-1-1-1", 100, 0.90, 10.0),
    "fixed/n1-2-4-8-16": ("fixed", "1-2-4-8-16", 50, 0.80, 6.0),
    "fixed/n1-1-2-4-8": ("fixed", "1-1-2-4-8", 70, 0.75, 7.0),  # dearer and worse than 1-2-4-8-16: off the front
    "fixed/n1-8-32-64-128": ("fixed", "1-8-32-64-128", 30, 0.30, 4.0),
    "drift/t0.01-max16x": ("drift", "1-2-4-8-16", 40, 0.80, 6.5),
    "drift/t0.1-max16x": ("drift", "1-2-4-8-16", 35, 0.50, 5.0),
    "random/p0.5-max16x": ("random", "1-2-4-8-16", 42, 0.60, 6.2),
}
EPISODES = 20


def row(label: str, refresh: str, intervals: str, flops: float, success: float, latency: float, sweep: Path,
        task: str = "lift") -> dict:
    values = {c: "" for c in RESULTS_COLUMNS}
    values.update({"row": label, "label": label, "task": task, "train_seed": 0, "fsa": "true", "lvi": "true",
                   "mls": "true", "schedule": label.split("/")[1], "intervals": intervals, "ratio": 16,
                   "exec_horizon": 4, "episodes": EPISODES, "successes": round(success * EPISODES),
                   "success_rate": success, "latency_mean_ms": latency, "latency_p95_ms": latency,
                   "theoretical_speedup": 100 / flops, "training_hash": "184071619c4b",
                   "eval_dir": str(sweep / "runs" / label.replace("/", "_")), "refresh": refresh,
                   "flops_per_step": flops, "drift_share": 0.6 if refresh == "drift" else 0})
    return values


def write_sweep(d: Path, rows: list[dict]) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    with open(d / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, RESULTS_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    return d


@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    d = tmp_path / "adaptive"
    write_sweep(d, [row(label, *values, sweep=d) for label, values in SETTINGS.items()])
    drift_dir = d / "runs" / "drift_t0.01-max16x"
    drift_dir.mkdir(parents=True)
    groups = [{"group": g, "trigger_prob": p} for g, p in enumerate([0.0, 0.42, 0.1, 0.0, 0.0])]
    (drift_dir / "eval.json").write_text(json.dumps({"refresh": {"mode": "drift", "groups": groups}}))
    return d


def test_frontier_writes_the_fronts_savings_and_matched_controls(sweep: Path) -> None:
    assert frontier.main([str(sweep)]) == 0
    out = sweep / "analysis"
    for name, header in (("frontier.png", b"\x89PNG\r\n\x1a\n"), ("frontier.pdf", b"%PDF-")):
        data = (out / name).read_bytes()
        assert data.startswith(header) and len(data) > 10 * 1024
    with open(out / "frontier.csv", newline="") as f:
        rows = {r["label"]: r for r in csv.DictReader(f)}
    assert list(rows) == ["fixed/n1-8-32-64-128", "fixed/n1-2-4-8-16", "fixed/n1-1-2-4-8", "fixed/n1-1-1-1-1",
                          "drift/t0.1-max16x", "drift/t0.01-max16x", "random/p0.5-max16x"]  # by mode, then FLOPs
    on_front = [label for label, r in rows.items() if r["on_fixed_front_flops"] == "true"]
    assert on_front == ["fixed/n1-8-32-64-128", "fixed/n1-2-4-8-16", "fixed/n1-1-1-1-1"]
    assert [lb for lb, r in rows.items() if r["on_fixed_front_latency"] == "true"] == on_front
    good = rows["drift/t0.01-max16x"]
    assert float(good["success_se"]) == pytest.approx(math.sqrt(0.8 * 0.2 / EPISODES))
    assert float(good["front_success_flops"]) == 0.3  # only 30-FLOP 1-8-32-64-128 is as cheap
    assert float(good["front_success_latency"]) == 0.8  # 1-2-4-8-16 at 6 ms
    assert float(good["flops_saving"]) == pytest.approx(1 - 40 / 50)  # the cheapest fixed within 1 SE: 50 FLOPs
    assert good["matched_random_probs"] == "[1,0.42,0.1,0,0]" and good["drift_share"] == "0.6"
    weak = rows["drift/t0.1-max16x"]  # 0.5 - SE 0.11 = 0.39: every fixed schedule but the 30-FLOP one matches
    assert float(weak["flops_saving"]) == pytest.approx(1 - 35 / 50) and weak["matched_random_probs"] == ""
    assert rows["random/p0.5-max16x"]["matched_random_probs"] == ""
    assert rows["fixed/n1-8-32-64-128"]["flops_saving"] == "0"  # a front point: itself is the cheapest match
    assert float(rows["fixed/n1-1-2-4-8"]["flops_saving"]) == pytest.approx(1 - 70 / 50)  # 1-2-4-8-16 does it for less
    assert rows["fixed/n1-1-1-1-1"]["front_success_flops"] == "0.9"


def test_frontier_refuses_rows_without_refresh_columns_and_several_tasks(tmp_path: Path) -> None:
    old = tmp_path / "old"
    write_sweep(old, [{**row("fixed/a", "fixed", "1-1-1-1-1", 1, 0.5, 1.0, old), "refresh": "", "flops_per_step": ""}])
    with pytest.raises(InputError, match="'fixed/a' has no refresh mode or flops_per_step.*rerun the sweep"):
        frontier.main([str(old)])
    mixed = tmp_path / "mixed"
    write_sweep(mixed, [row("fixed/a", "fixed", "1-1-1-1-1", 1, 0.5, 1.0, mixed),
                        row("fixed/b", "fixed", "1-1-1-1-1", 1, 0.5, 1.0, mixed, task="stack")])
    with pytest.raises(InputError, match="several tasks"):
        frontier.main([str(mixed)])
