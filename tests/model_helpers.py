"""Shared builders for the model tests: a micro spec (16 px, width 32) and random temporal batches."""
from __future__ import annotations

import pytest
import torch

from unifs.config.schema import Spec
from unifs.model import Observation, build_policy


@pytest.fixture(autouse=False)
def single_thread():
    """One torch thread: the micro models are tiny, and on a shared 2-core machine two spinning
    threads cost far more than they give. Restored afterwards."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def micro_spec(fsa: bool = True, lvi: bool = True, mls: bool = True, one_tower: bool = False) -> Spec:
    spec = Spec()
    m = spec.model
    m.image_size = 16
    for tower in (m.dinov2, m.siglip):
        tower.hidden_size, tower.num_layers, tower.num_heads, tower.intermediate_size = 32, 4, 2, 64
        tower.patch_size, tower.layer_groups = 8, [0, 0, 1, 2]
    m.siglip.enabled = not one_tower
    m.llm.hidden_size, m.llm.num_heads, m.llm.num_kv_heads, m.llm.intermediate_size = 32, 4, 2, 64
    m.llm.vocab_size, m.llm.max_text_tokens, m.llm.layer_groups = 300, 8, [2, 3, 4, 4]
    m.expert.num_heads, m.expert.intermediate_size = 2, 64
    m.num_action_queries = 4
    m.latents = ["vision.1", "vision.2", "vision.3", "llm.0", "llm.1", "llm.2", "llm.3"]
    spec.components.fsa, spec.components.lvi, spec.components.mls = fsa, lvi, mls
    spec.schedule.intervals = [1, 2, 4, 8, 16]
    spec.validate()
    return spec


def micro_policy(seed: int = 0, **kwargs):
    torch.manual_seed(seed)
    return build_policy(micro_spec(**kwargs)).eval()


def temporal_batch(policy, b: int = 1, k: int = 16, size: int = 16, seed: int = 1,
                   texts: list[str] | None = None) -> Observation:
    g = torch.Generator().manual_seed(seed)
    images = torch.randint(0, 256, (b, k, 2, size, size, 3), dtype=torch.uint8, generator=g)
    proprio = torch.randn(b, k, 8, generator=g)
    ids = policy.tokenize(texts or ["lift the red cube"] * b)
    return Observation(images, proprio, ids[:, None].expand(b, k, -1).clone())


@pytest.fixture
def sigint_delivered():
    """Ctrl-C must reach the processes a test starts, also when pytest itself runs as a background
    job, where the shell starts it with SIGINT ignored and every child would inherit that."""
    import signal

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)
