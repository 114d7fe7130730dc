"""Evaluation pieces that need no simulator: drift, latency statistics, labels."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from unifs.config import load_spec
from unifs.evaluate.drift import DriftRecorder, cosine_drift
from unifs.evaluate.latency import latency_summary, pattern_name
from unifs.evaluate.runner import eval_label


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


def test_latency_summary_overall_and_per_pattern():
    steps = [{"ms": 10.0, "groups_ran": [0, 1, 2]}, {"ms": 2.0, "groups_ran": [0]}, {"ms": 4.0, "groups_ran": [0]}]
    s = latency_summary(steps)
    assert (s["count"], s["mean"], s["min"], s["max"], s["p50"]) == (3, pytest.approx(16 / 3), 2.0, 10.0, 4.0)
    assert s["by_pattern"]["0"]["mean"] == 3.0 and s["by_pattern"]["0+1+2"]["count"] == 1
    assert pattern_name([2, 0]) == "0+2"


def test_eval_labels():
    assert eval_label(load_spec("experiments/unifs.yaml")) == "train-h4"  # Lift predicts every 4 steps
    assert eval_label(load_spec("experiments/unifs.yaml", ["task=stack"])) == "train-h8"
    assert eval_label(load_spec("experiments/unifs.yaml", ["eval.schedule=ratio_32x", "eval.exec_horizon=4"])) == "ratio_32x-h4"
    assert eval_label(load_spec("experiments/baseline.yaml")) == "full-h4"
    assert eval_label(load_spec("experiments/unifs.yaml", ["eval.intervals=[1,1,1,2,2]"])) == "n1-1-1-2-2-h4"
    assert eval_label(load_spec("experiments/unifs.yaml", ["eval.weights=snapshots/step_000500.pt"])) == "train-h4-step_000500"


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
