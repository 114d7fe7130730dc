"""The convolutional stem of the vision towers (model.<tower>.stem=conv) on the micro model."""
from __future__ import annotations

import pytest
import torch

from model_helpers import micro_spec, single_thread, temporal_batch  # noqa: F401
from unifs.errors import SpecError
from unifs.model import InferenceEngine, build_policy
from unifs.model.vision import ConvStem

pytestmark = pytest.mark.usefixtures("single_thread")


def conv_spec(**kwargs):
    spec = micro_spec(**kwargs)
    for tower in (spec.model.dinov2, spec.model.siglip):
        tower.stem = "conv"
    spec.model.expert.gate_init = 1.0
    spec.validate()
    return spec


def test_conv_stem_gives_the_patch_grid():
    stem = ConvStem(width=32, patch=8, channels=16)
    assert stem(torch.zeros(3, 3, 64, 64)).shape == (3, 32, 8, 8)
    assert stem.weight is stem.net[-1].weight


def test_towers_use_the_conv_stem_and_keep_their_token_layout():
    torch.manual_seed(0)
    conv, patch = build_policy(conv_spec()), build_policy(micro_spec())
    assert isinstance(conv.towers["dinov2"].embeddings.patch_embeddings.projection, ConvStem)
    assert isinstance(conv.towers["siglip"].embeddings.patch_embedding, ConvStem)
    obs = temporal_batch(conv, k=2)
    for name in ("dinov2", "siglip"):
        images = obs.images[0]
        assert conv.towers[name].embed(images).shape == patch.towers[name].embed(images).shape


def test_engine_equals_ffr_with_the_conv_stem():
    torch.manual_seed(0)
    policy = build_policy(conv_spec()).eval()
    obs = temporal_batch(policy, k=16)
    with torch.no_grad():
        chunks = policy.forward_train(obs)[-1][0]
    engine = InferenceEngine(policy, policy.intervals)
    stepped = torch.stack([engine.step(obs[0, t]) for t in range(16)])
    torch.testing.assert_close(stepped, chunks, rtol=0, atol=1e-5)


@pytest.mark.parametrize("key,value,match", [
    ("stem", "resnet", "expected patch or conv"),
    ("patch_size", 7, "even patch_size"),
    ("pretrained_dir", "/weights/dinov2", "no pretrained_dir"),
])
def test_bad_conv_stem_specs_are_refused(key, value, match):
    spec = conv_spec()
    setattr(spec.model.dinov2, key, value)
    if key == "stem":
        spec.model.dinov2.stem = value
    with pytest.raises(SpecError, match=match):
        spec.validate()
