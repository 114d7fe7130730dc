"""Running transformers' models layer by layer gives what their own forward gives."""
from __future__ import annotations

import pytest
import torch

from model_helpers import micro_spec, single_thread  # noqa: F401
from unifs.model.llm import build_qwen, causal_mask
from unifs.model.vision import VisionTower, build_hf_tower

pytestmark = pytest.mark.usefixtures("single_thread")


def test_qwen2_layers_one_by_one_equal_qwen2_forward():
    cfg = micro_spec().model.llm
    torch.manual_seed(0)
    hf = build_qwen(cfg, "sdpa").eval()
    x = torch.randn(2, 10, cfg.hidden_size)
    valid = torch.ones(2, 10, dtype=torch.bool)
    valid[1, 6:8] = False  # padding in the middle, as instruction padding sits before the ActionQuery
    with torch.no_grad():
        ref = hf(inputs_embeds=x, attention_mask=valid.long(), output_hidden_states=True)
        h, positions = x, torch.arange(10)[None]
        mask = causal_mask(valid, x.dtype)
        ours = []
        for layer in hf.layers:
            h = layer(h, attention_mask=mask, position_ids=positions, position_embeddings=hf.rotary_emb(h, positions))
            ours.append(h)
    for i in range(len(ours) - 1):
        torch.testing.assert_close(ours[i], ref.hidden_states[i + 1], rtol=0, atol=1e-5)
    torch.testing.assert_close(hf.norm(ours[-1]), ref.last_hidden_state, rtol=0, atol=1e-5)


@pytest.mark.parametrize("name", ["dinov2", "siglip"])
def test_vision_layers_one_by_one_equal_the_tower_forward(name):
    m = micro_spec().model
    cfg = getattr(m, name)
    torch.manual_seed(0)
    tower = VisionTower(name, cfg, m.image_size, "sdpa").eval()
    hf = build_hf_tower(name, cfg, m.image_size, "sdpa").eval()
    hf.embeddings = tower.embeddings  # the transformers model, with the tower's weights
    setattr(hf.encoder, "layer" if name == "dinov2" else "layers", tower.layers)
    images = torch.randint(0, 256, (1, 2, 16, 16, 3), dtype=torch.uint8)
    with torch.no_grad():
        pixels = tower.pixels(images.flatten(0, 1))
        ref = hf(pixel_values=pixels, output_hidden_states=True).hidden_states
        h = tower.embed(images)
        for i in range(cfg.num_layers):
            h = tower.layer(i, h)
            torch.testing.assert_close(h.flatten(0, 1), ref[i + 1], rtol=0, atol=1e-5)


def test_pixels_are_normalised_per_tower():
    m = micro_spec().model
    white = torch.full((1, 16, 16, 3), 255, dtype=torch.uint8)
    dino = VisionTower("dinov2", m.dinov2, 16, "sdpa").pixels(white)
    sig = VisionTower("siglip", m.siglip, 16, "sdpa").pixels(white)
    torch.testing.assert_close(sig, torch.ones_like(sig))
    torch.testing.assert_close(dino[0, :, 0, 0], (1 - torch.tensor([0.485, 0.456, 0.406])) / torch.tensor([0.229, 0.224, 0.225]))
