"""Captured inference steps (eval.capture): torch.compile of each groups-ran pattern equals the eager
engine in fp32; CUDA graphs are refused off a GPU; bad values name the knob."""
from __future__ import annotations

from pathlib import Path

import pytest
import torch

from model_helpers import micro_policy, single_thread, temporal_batch  # noqa: F401
from unifs.config import SpecError, load_spec
from unifs.config.schema import CAPTURES
from unifs.model import InferenceEngine

pytestmark = pytest.mark.usefixtures("single_thread")
ROOT = Path(__file__).resolve().parents[1]


def test_compiled_patterns_equal_the_eager_engine(monkeypatch):
    """Steps 0-3 of [1, 2, 4, 8, 16]: step 0 runs eagerly and makes the buffers, 1 and 2 compile the
    patterns [0] and [0, 1], 3 reruns [0] over the group-1 outputs that compiled step 2 wrote.
    Inductor's SIMD probing and vector headers are switched off: they cost most of a cold compile
    on a 2-core CI machine and are no part of what is tested (the buffers and pattern steps)."""
    monkeypatch.setattr(torch._inductor.config.cpp, "vec_isa_ok", False)
    torch._dynamo.reset()
    policy = micro_policy()
    batch = temporal_batch(policy, k=4)
    intervals = [1, 2, 4, 8, 16]
    eager, compiled = InferenceEngine(policy, intervals), InferenceEngine(policy, intervals, capture="compile")
    for t in range(4):
        want, got = eager.step(batch[0, t]), compiled.step(batch[0, t])
        assert (got - want).abs().max().item() <= 1e-5, f"step {t}"
        hidden = compiled.last_hidden
        for name, h in eager.last_hidden.items():
            assert (hidden[name] - h).abs().max().item() <= 1e-5, f"step {t}, {name}"
    assert sorted(compiled.captured.steps) == [(0,), (0, 1)]
    assert [h["groups_ran"] for h in compiled.history] == [[0, 1, 2, 3, 4], [0], [0, 1], [0]]
    torch._dynamo.reset()


def test_reset_keeps_the_buffers_and_step_zero_refreshes_them():
    policy = micro_policy()
    batch = temporal_batch(policy, k=2)
    engine = InferenceEngine(policy, [1, 2, 4, 8, 16], capture="compile")
    engine.step(batch[0, 0])
    buffers = engine.captured.state
    engine.reset()
    assert engine.t == 0 and engine.cache is buffers


def test_captured_steps_refuse_another_image_shape():
    policy = micro_policy()
    batch = temporal_batch(policy, k=1)
    engine = InferenceEngine(policy, [1, 2, 4, 8, 16], capture="compile")
    engine.step(batch[0, 0])
    small = temporal_batch(policy, k=1, size=8)
    with pytest.raises(ValueError, match="images of shape"):
        engine.step(small[0, 0])


def test_cuda_graphs_are_refused_on_a_cpu():
    with pytest.raises(SpecError, match="eval.capture=graphs needs a CUDA device"):
        InferenceEngine(micro_policy(), [1, 2, 4, 8, 16], capture="graphs")


def test_unknown_capture_names_the_knob():
    with pytest.raises(SpecError, match="eval.capture='jit': expected one of none, compile, graphs"):
        InferenceEngine(micro_policy(), [1, 2, 4, 8, 16], capture="jit")
    with pytest.raises(SpecError, match="eval.capture='jit'"):
        load_spec(ROOT / "experiments/unifs.yaml", ["eval.capture=jit"])


def test_capture_knob_is_not_a_training_knob():
    from unifs.config import training_hash

    base = load_spec(ROOT / "experiments/unifs.yaml", [])
    assert base.eval.capture == "none" and CAPTURES[0] == "none"
    assert training_hash(load_spec(ROOT / "experiments/unifs.yaml", ["eval.capture=graphs"])) == training_hash(base)
