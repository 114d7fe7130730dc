"""Sweep files: grid and zip expansion, labels, eval-only overrides share one training."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from unifs.config import SpecError
from unifs.sweep.expand import load_sweep
from unifs.sweep.plan import jobs_of, plan_rows

ROOT = Path(__file__).resolve().parents[1]
BASE = str(ROOT / "experiments" / "unifs.yaml")


def sweep_file(tmp_path: Path, **data) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"base": BASE, **data}, sort_keys=False))
    return path


def test_grid_crosses_axes_in_order(tmp_path):
    s = load_sweep(sweep_file(tmp_path, overrides=["eval.episodes=3"], grid={
        "row": {"a": ["components.mls=false"], "b": []}, "task": {"lift": "task=lift", "stack": "task=stack"}}))
    assert [r.label for r in s.rows] == ["a/lift", "a/stack", "b/lift", "b/stack"]
    assert s.rows[0].overrides == ("eval.episodes=3", "components.mls=false", "task=lift")
    assert s.rows[3].axes == {"row": "b", "task": "stack"}


def test_zip_pairs_axes_and_combines_with_grid(tmp_path):
    s = load_sweep(sweep_file(tmp_path, grid={"task": {"lift": "task=lift", "stack": "task=stack"}},
                              zip={"seed": {"s0": "train.seed=0", "s1": "train.seed=1"},
                                   "lr": {"lo": "train.lr=1e-4", "hi": "train.lr=1e-3"}}))
    assert [r.label for r in s.rows] == ["lift/s0/lo", "lift/s1/hi", "stack/s0/lo", "stack/s1/hi"]


def test_zip_axes_of_unequal_length_are_refused(tmp_path):
    with pytest.raises(SpecError, match="same number of values"):
        load_sweep(sweep_file(tmp_path, zip={"a": {"x": "train.seed=0"}, "b": {"y": "train.seed=1", "z": "train.seed=2"}}))


def test_bad_sweep_files_name_the_problem(tmp_path):
    with pytest.raises(SpecError, match=r"unknown key\(s\) \['gird'\]"):
        load_sweep(sweep_file(tmp_path, gird={}))
    with pytest.raises(SpecError, match="expected an override string or a list"):
        load_sweep(sweep_file(tmp_path, grid={"a": {"x": 3}}))
    path = tmp_path / "nobase.yaml"
    path.write_text("grid: {}\n")
    with pytest.raises(SpecError, match="'base'.*is required"):
        load_sweep(path)


def test_bad_row_fails_the_plan_before_anything_runs(tmp_path):
    s = load_sweep(sweep_file(tmp_path, grid={"row": {"ok": [], "bad": "trainn.steps=3"}}))
    with pytest.raises(SpecError, match="did you mean 'train'"):
        plan_rows(s, tmp_path / "runs")


def test_eval_only_rows_share_one_training(tmp_path):
    s = load_sweep(ROOT / "sweeps" / "freq_ratio.yaml")
    planned = plan_rows(s, tmp_path / "runs")
    trains, evals = jobs_of(s, planned)
    assert len(trains) == 1 and len(evals) == 9
    assert len({p.eval_dir for p in planned}) == 9
    assert [p.spec.inference_intervals()[-1] for p in planned] == [1, 2, 4, 8, 16, 24, 32, 64, 128]
    assert not any(arg.startswith("eval.") for arg in trains[0].command)  # training never sees eval-only keys


def test_shipped_sweeps_expand_and_validate(tmp_path):
    counts = {"smoke": (2, 4), "ablation": (12, 12), "seeds": (36, 36), "freq_ratio": (1, 9)}
    for name, (n_train, n_eval) in counts.items():
        s = load_sweep(ROOT / "sweeps" / f"{name}.yaml")
        trains, evals = jobs_of(s, plan_rows(s, tmp_path / "runs"))
        assert (len(trains), len(evals)) == (n_train, n_eval), name
