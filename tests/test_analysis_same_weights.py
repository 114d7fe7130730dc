"""analysis.same_weights on synthetic evaluations of one run with known answers."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from analysis import same_weights
from analysis.io import InputError
from analysis.paired import holm
from proc_helpers import PYTHON, run

T, F = True, False
WEIGHTS = {"file": "checkpoint.pt", "step": 8000, "ema": True}


def make_eval(run_dir: Path, label: str, successes: list[bool], seeds: list[int], schedule: str = "ratio_16x",
              training_hash: str | None = None, weights: dict = WEIGHTS) -> Path:
    d = run_dir / "eval" / label
    d.mkdir(parents=True)
    (d / "eval.json").write_text(json.dumps({
        "training_hash": training_hash or run_dir.name, "weights": weights,
        "schedule": {"name": schedule, "intervals": [1, 2, 4, 8, 16]},
        "per_episode": [{"episode": i, "seed": s, "success": ok} for i, (s, ok) in enumerate(zip(seeds, successes))]}))
    return d


def make_run(tmp: Path, name: str, cached: list[bool], fresh: list[bool]) -> Path:
    """A run evaluated cached on seeds 10, 11, ... and fresh on the same seeds listed in reverse."""
    run_dir = tmp / "runs" / name
    seeds = list(range(10, 10 + len(cached)))
    make_eval(run_dir, "cached", cached, seeds)
    make_eval(run_dir, "fresh", fresh[::-1], seeds[::-1], schedule="ratio_1x")
    return run_dir


def test_counts_per_run_and_one_stratified_test_per_row_with_holm(tmp_path: Path) -> None:
    a0 = make_run(tmp_path, "a0", [T, T, T, F, T], [T, F, F, F, T])   # 2 only cached
    a1 = make_run(tmp_path, "a1", [T, T, F, F, F], [F, T, F, T, F])   # 1 each way
    b0 = make_run(tmp_path, "b0", [T, T, T, T, T], [T, T, T, T, T])   # none discordant
    out = tmp_path / "out"
    assert same_weights.main(["--a", "cached", "--b", "fresh", "--row", "A", str(a0), str(a1),
                              "--row", "B", str(b0), "--out", str(out)]) == 0
    lines = (out / "same_weights.csv").read_text().splitlines()
    assert lines[0] == ",".join(same_weights.CSV_HEADER)
    assert lines[1] == f"A,{a0},a0,cached,fresh,ratio_16x,ratio_1x,5,4,2,2,0,0.5"
    assert lines[2] == f"A,{a1},a1,cached,fresh,ratio_16x,ratio_1x,5,2,2,1,1,1"
    # row A pools 3 only-cached against 1 only-fresh: p = 2 * (1 + 4) / 2**4
    p_a = 2 * 5 / 16
    holm_a, holm_b = holm([p_a, 1.0])
    assert (out / "same_weights_combined.csv").read_text().splitlines() == [
        ",".join(same_weights.COMBINED_HEADER),
        f"A,a0 a1,10,6,4,3,1,{p_a:.6g},{holm_a:.6g}", f"B,b0,5,5,5,0,0,1,{holm_b:.6g}"]
    md = (out / "same_weights.md").read_text()
    assert "A = eval/cached/ (ratio_16x), B = eval/fresh/ (ratio_1x)" in md
    assert "| A | a0 | 4/5 | 2/5 | 2 | 0 | 0.5 |" in md and f"| A | 2 | 10 | 3 | 1 | 0.625 | {holm_a:.3g} |" in md and holm_a == 1.0


def test_refuses_evaluations_of_different_weights(tmp_path: Path) -> None:
    run_dir = tmp_path / "runs" / "r"
    make_eval(run_dir, "cached", [T, F], [1, 2])
    make_eval(run_dir, "snapshot", [T, T], [1, 2], weights={**WEIGHTS, "step": 4000})
    with pytest.raises(InputError, match=r"eval/cached/ and eval/snapshot/ differ in weights .*not the same weights"):
        same_weights.main(["--a", "cached", "--b", "snapshot", "--row", "R", str(run_dir), "--out", str(tmp_path / "o")])
    make_eval(run_dir, "other", [T, T], [1, 2], training_hash="ffffffffffff")
    with pytest.raises(InputError, match="differ in training_hash"):
        same_weights.main(["--a", "cached", "--b", "other", "--row", "R", str(run_dir), "--out", str(tmp_path / "o")])


def test_refuses_unpaired_episodes_repeated_rows_and_a_row_without_runs(tmp_path: Path) -> None:
    run_dir = tmp_path / "runs" / "r"
    make_eval(run_dir, "cached", [T, F], [1, 2])
    make_eval(run_dir, "fresh", [T, F], [1, 3])
    base = ["--a", "cached", "--b", "fresh", "--out", str(tmp_path / "o")]
    with pytest.raises(InputError, match="different episode seeds .* not paired"):
        same_weights.main(base + ["--row", "R", str(run_dir)])
    with pytest.raises(InputError, match=r"--row names repeat \(R, R\)"):
        same_weights.main(base + ["--row", "R", str(run_dir), "--row", "R", str(run_dir)])
    with pytest.raises(InputError, match="--row R names no run dir"):
        same_weights.main(base + ["--row", "R"])


def test_a_missing_evaluation_exits_2_with_one_line_naming_it(tmp_path: Path) -> None:
    run_dir = make_run(tmp_path, "r", [T], [F])
    out = tmp_path / "o"
    proc = run([PYTHON, "-m", "analysis.same_weights", "--a", "cached", "--b", "fresh1x", "--row", "R", str(run_dir),
                "--out", str(out)], timeout=120)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert proc.stderr.startswith("error: ") and "Traceback" not in proc.stderr
    assert f"{run_dir / 'eval' / 'fresh1x'}" in proc.stderr and "unifs.evaluate" in proc.stderr and not out.exists()
