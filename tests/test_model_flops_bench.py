"""FLOPs per group (paper size on the meta device) and the benchmark command end to end."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from model_helpers import micro_policy, single_thread  # noqa: F401
from unifs.config import load_spec
from unifs.model import build_policy
from unifs.model.flops import example_observation, group_flops, step_flops, theoretical_speedup, unit_flops

pytestmark = pytest.mark.usefixtures("single_thread")
ROOT = Path(__file__).resolve().parents[1]


def test_theoretical_speedup_counts_due_groups():
    assert theoretical_speedup([10, 0, 0, 0, 0], [1, 2, 4, 8, 16]) == pytest.approx(1.0)
    assert step_flops([1, 2, 0, 0, 4], [1, 2, 4, 8, 16])[:3] == [7, 1, 3]
    assert theoretical_speedup([1, 1, 1, 1, 1], [1, 1, 1, 1, 1]) == pytest.approx(1.0)


def test_micro_flops_are_counted_for_every_unit():
    policy = micro_policy()
    counts = unit_flops(policy, example_observation(policy))
    assert set(counts) == {u.name for u in policy.units}
    assert all(counts[u.name] > 0 for u in policy.units)
    assert sum(group_flops(policy, counts)) == sum(counts.values())


def test_paper_model_on_meta_device():
    spec = load_spec(ROOT / "experiments/unifs.yaml", ["model=paper"])
    with torch.device("meta"):
        policy = build_policy(spec)
    params = {name: sum(p.numel() for p in part.parameters()) for name, part in
              [("dinov2", policy.towers["dinov2"]), ("siglip", policy.towers["siglip"]), ("llm", policy.llm)]}
    assert 300e6 < params["dinov2"] < 310e6  # ViT-L/14
    assert 410e6 < params["siglip"] < 420e6  # so400m/14 (vision part, no pooling head)
    assert len(policy.expert.blocks) == 24
    per_group = group_flops(policy, unit_flops(policy, example_observation(policy, device="meta")))
    speedup = theoretical_speedup(per_group, spec.schedule.intervals)
    assert 2.0 < speedup < 3.0  # paper: "about 2.6x" (see docs/model.md for how ours is counted)


def test_bench_command_writes_the_fields(tmp_path, monkeypatch):
    from unifs import bench

    monkeypatch.chdir(ROOT)
    out = tmp_path / "bench.json"
    micro = [f"model.{t}.{k}={v}" for t in ("dinov2", "siglip") for k, v in
             (("hidden_size", 32), ("intermediate_size", 64), ("num_heads", 2))]
    overrides = micro + ["model.image_size=16", "model.dinov2.patch_size=8", "model.siglip.patch_size=8", "task.camera_size=16",
                 "model.llm.hidden_size=32", "model.llm.intermediate_size=64", "model.expert.intermediate_size=64",
                 "train.trajectories_per_batch=1", "data.samples_per_traj=4", "schedule.intervals=[1,1,2,2,4]"]
    code = bench.main(["experiments/unifs.yaml", *overrides, "--json", str(out), "--warmup", "1", "--steps", "8",
                       "--train-repeats", "1", "--positions", "4", "--threads", "1"])
    assert code == 0
    result = json.loads(out.read_text())
    for key in ("device", "full_ms", "step_ms", "mean_ms", "fastest_ms", "slowest_ms", "measured_speedup",
                "theoretical_speedup", "efficiency", "ffr_overhead", "max_abs_diff", "command", "torch", "threads", "seed"):
        assert key in result
    assert len(result["step_ms"]) == 8  # two cycles of 4
    assert result["max_abs_diff"] <= 1e-5
    assert result["groups_ran"][1] == [0, 1]


def test_bench_names_its_file_with_json_and_refuses_out(capsys):
    from unifs import bench

    with pytest.raises(SystemExit) as stop:
        bench.main(["experiments/unifs.yaml", "--out", "b.json"])
    assert stop.value.code == 2 and "the bench writes one file, named with --json FILE" in capsys.readouterr().err
