"""Success by initial gripper-to-object offset: binning, bad input, and real Lift resets."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from unifs.config import dump_spec, load_spec
from unifs.errors import SpecError
from unifs.evaluate import by_offset

ROOT = Path(__file__).resolve().parents[1]


def test_bins_count_episodes_and_successes_by_absolute_offset():
    rows = by_offset.by_offset([True, False, True, False, True], np.array([0.5, -1.5, 1.0, 3.5, -2.9]), [1, 2, 3])
    assert rows == [{"bin_cm": "0-1", "episodes": 1, "successes": 1},
                    {"bin_cm": "1-2", "episodes": 2, "successes": 1},  # 1.0 is in 1-2, -1.5 by its size
                    {"bin_cm": "2-3", "episodes": 1, "successes": 1},
                    {"bin_cm": ">3", "episodes": 1, "successes": 0}]


@pytest.mark.parametrize("text", ["1,x", "2,1", "0,1", ""])
def test_bad_bins_are_refused(text):
    with pytest.raises(SpecError, match="--bins"):
        by_offset.parse_edges(text)


def test_lift_offsets_from_real_resets(tmp_path):
    run_dir = tmp_path / "run"
    (run_dir / "eval" / "x").mkdir(parents=True)
    (run_dir / "config.yaml").write_text(dump_spec(load_spec(ROOT / "experiments/unifs.yaml", ["task.camera_size=32"])))
    episodes = [{"seed": 1003, "success": False}, {"seed": 1006, "success": True}]
    (run_dir / "eval" / "x" / "eval.json").write_text(json.dumps({"per_episode": episodes}))
    assert by_offset.main([str(run_dir / "eval" / "x")]) == 0
    report = json.loads((run_dir / "eval" / "x" / "by_offset.json").read_text())
    # seed 1003 starts 5.2 cm off in y, seed 1006 0.9 cm (docs/benchmarks.md, the CPU default's failures)
    assert report["offsets_cm"]["1003"][1] == pytest.approx(5.2, abs=0.05)
    assert report["offsets_cm"]["1006"][1] == pytest.approx(-0.9, abs=0.05)
    assert [(r["episodes"], r["successes"]) for r in report["bins"]] == [(1, 1), (0, 0), (0, 0), (1, 0)]
    with pytest.raises(SpecError, match="no such file"):
        by_offset.main([str(run_dir / "eval" / "missing")])


def test_a_task_without_one_target_is_refused(tmp_path):
    (tmp_path / "eval" / "x").mkdir(parents=True)
    (tmp_path / "config.yaml").write_text(dump_spec(load_spec(ROOT / "experiments/unifs.yaml", ["task=swap"])))
    (tmp_path / "eval" / "x" / "eval.json").write_text(json.dumps({"per_episode": []}))
    with pytest.raises(SpecError, match="task.name=swap: no single target object"):
        by_offset.main([str(tmp_path / "eval" / "x")])
