"""analysis.learning_curve on evaluation directories with known successes and training times."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from analysis import learning_curve
from analysis.io import InputError
from proc_helpers import PYTHON, run



def write_eval(run: Path, label: str, weights: str, step: int, seconds: float | None, successes: list[bool]) -> None:
    d = run / "eval" / label
    d.mkdir(parents=True)
    meta = {"label": label, "weights": {"file": weights, "step": step, "train_seconds": seconds, "ema": True},
            "per_episode": [{"index": i, "success": s} for i, s in enumerate(successes)]}
    (d / "eval.json").write_text(json.dumps(meta))


def test_points_per_snapshot_with_binomial_errors(tmp_path):
    run = tmp_path / "run-a"
    write_eval(run, "train-h4-step_000500", "snapshots/step_000500.pt", 500, 180.0, [True] + [False] * 3)
    write_eval(run, "train-h4-step_001000", "snapshots/step_001000.pt", 1000, 360.0, [True, True, True, False])
    write_eval(run, "train-h4", "checkpoint.pt", 1000, 360.0, [True, True, True, False])  # same weights as the last snapshot
    write_eval(run, "ratio_1x-h4-step_000500", "snapshots/step_000500.pt", 500, 180.0, [True, True, False, False])
    write_eval(run, "old", "checkpoint.pt", 1000, None, [True])  # no training time recorded: left out
    pts = learning_curve.points([run])
    assert [(p.setting, p.step, p.successes) for p in pts] == [
        ("ratio_1x-h4", 500, 2), ("train-h4", 500, 1), ("train-h4", 1000, 3)]
    last = pts[-1]
    assert last.minutes == 6.0 and last.weights == "checkpoint.pt"
    assert last.rate == 0.75 and last.se == pytest.approx((0.75 * 0.25 / 4) ** 0.5)


def test_command_writes_the_plot_and_csv(tmp_path):
    run_dir = tmp_path / "run-b"
    write_eval(run_dir, "train-h4-step_000100", "snapshots/step_000100.pt", 100, 60.0, [False, True])
    proc = run([PYTHON, "-m", "analysis.learning_curve", str(run_dir)], timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert (run_dir / "analysis" / "learning_curve.png").stat().st_size > 1000  # <input>/analysis/, as every analysis command
    rows = list(csv.DictReader(open(run_dir / "analysis" / "learning_curve.csv")))
    assert rows == [{"run": "run-b", "setting": "train-h4", "weights": "snapshots/step_000100.pt", "step": "100",
                     "train_minutes": "1.00", "episodes": "2", "successes": "1", "success_rate": "0.5", "success_se": "0.3536"}]


def test_x_axis_is_minutes_or_steps_and_the_title_counts_the_episodes():
    pts = [learning_curve.Point("r", "train-h4", f"snapshots/step_{s:06d}.pt", s, s / 100, n, 1)
           for s, n in ((1000, 50), (2000, 50), (3000, 100))]
    ax = learning_curve.figure(pts).axes[0]
    assert list(ax.lines[0].get_xdata()) == [10.0, 20.0] and ax.get_xlabel() == "training time (minutes)"
    ax = learning_curve.figure(pts, "steps").axes[0]
    assert list(ax.lines[0].get_xdata()) == [1000, 2000] and ax.get_xlabel() == "training step"
    assert ax.get_title() == "Learning curve, 50 – 100 episodes per point"


def test_a_checkpoint_on_more_episodes_than_its_snapshots_is_a_point_of_its_own(tmp_path):
    run = tmp_path / "run-e"
    write_eval(run, "fresh-step_000500", "snapshots/step_000500.pt", 500, 180.0, [True, False, False])
    write_eval(run, "fresh-step_001000", "snapshots/step_001000.pt", 1000, 360.0, [True, True, False])
    write_eval(run, "fresh", "checkpoint.pt", 1000, 360.0, [True] * 5 + [False] * 5)  # the last snapshot's weights, 10 episodes
    pts = learning_curve.points([run])
    assert [(p.episodes, p.step, p.weights) for p in pts] == [
        (3, 500, "snapshots/step_000500.pt"), (3, 1000, "snapshots/step_001000.pt"), (10, 1000, "checkpoint.pt")]
    ax = learning_curve.figure(pts, "steps").axes[0]
    assert [list(c.lines[0].get_xdata()) for c in ax.containers] == [[500, 1000], [1000]]  # one errorbar line each
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["run-e (fresh, n=3)", "run-e (fresh, n=10)"]


def test_runs_without_timed_evaluations_are_refused(tmp_path):
    run_dir = tmp_path / "run-c"
    write_eval(run_dir, "old", "checkpoint.pt", 10, None, [True])
    with pytest.raises(InputError, match="unifs.evaluate.snapshots"):
        learning_curve.points([run_dir])
    proc = run([PYTHON, "-m", "analysis.learning_curve", str(tmp_path / "nope")], timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_setting_filter_keeps_the_named_settings_and_names_the_others():
    pts = [learning_curve.Point("r", s, "checkpoint.pt", 10, 1.0, 2, 1) for s in ("train-h4", "ratio_1x-h4")]
    assert [p.setting for p in learning_curve.only_settings(pts, ["train-h4"])] == ["train-h4"]
    assert learning_curve.only_settings(pts, []) == pts
    with pytest.raises(InputError, match="--label train-h8: no evaluation has that label; the runs have: ratio_1x-h4, train-h4"):
        learning_curve.only_settings(pts, ["train-h8"])


def test_label_picks_the_evaluations_as_in_the_other_analysis_commands(tmp_path):
    run = tmp_path / "run-d"
    write_eval(run, "train-h4-step_000100", "snapshots/step_000100.pt", 100, 60.0, [False, True])
    write_eval(run, "ratio_1x-h4-step_000100", "snapshots/step_000100.pt", 100, 60.0, [True, True])
    assert learning_curve.main([str(run), "--label", "ratio_1x-h4", "--out", str(tmp_path / "o")]) == 0
    rows = list(csv.DictReader(open(tmp_path / "o" / "learning_curve.csv")))
    assert [(r["setting"], r["successes"]) for r in rows] == [("ratio_1x-h4", "2")]
