"""from_pretrained(<local dir>) paths: towers, LLM and tokenizer saved with save_pretrained, loaded back."""
from __future__ import annotations

import pytest
import torch

from model_helpers import micro_spec, single_thread  # noqa: F401
from unifs.errors import SpecError
from unifs.model import build_policy
from unifs.model.llm import build_qwen
from unifs.model.vision import build_hf_tower


pytestmark = pytest.mark.usefixtures("single_thread")


def save_random_parts(spec, tmp_path):
    m = spec.model
    dirs = {}
    for name, tower in m.towers().items():
        model = build_hf_tower(name, tower, m.image_size, "sdpa")
        model.save_pretrained(tmp_path / name)
        dirs[name] = model
    qwen = build_qwen(m.llm, "sdpa")
    qwen.save_pretrained(tmp_path / "qwen")
    dirs["qwen"] = qwen
    return dirs


def write_local_tokenizer(path):
    """A byte-level Qwen2 tokenizer without merges (257 ids), as a Qwen checkpoint directory holds one."""
    from transformers import Qwen2Tokenizer
    from transformers.convert_slow_tokenizer import bytes_to_unicode

    vocab = {c: i for i, c in enumerate(bytes_to_unicode().values())}
    vocab["<|endoftext|>"] = len(vocab)
    Qwen2Tokenizer(vocab=vocab, merges=[], pad_token="<|endoftext|>", unk_token=None).save_pretrained(path)


def test_policy_loads_local_checkpoints(tmp_path):
    spec = micro_spec()
    torch.manual_seed(3)
    saved = save_random_parts(spec, tmp_path)
    write_local_tokenizer(tmp_path / "qwen")
    spec.model.dinov2.pretrained_dir = str(tmp_path / "dinov2")
    spec.model.siglip.pretrained_dir = str(tmp_path / "siglip")
    spec.model.llm.pretrained_dir = str(tmp_path / "qwen")
    spec.validate()
    policy = build_policy(spec)
    assert torch.equal(policy.towers["dinov2"].layers[2].mlp.fc1.weight, saved["dinov2"].encoder.layer[2].mlp.fc1.weight)
    assert torch.equal(policy.towers["siglip"].embeddings.patch_embedding.weight,
                       saved["siglip"].embeddings.patch_embedding.weight)
    assert torch.equal(policy.llm.layers[3].self_attn.q_proj.weight, saved["qwen"].layers[3].self_attn.q_proj.weight)
    ids = policy.tokenize(["lift the cube", "lift"])
    assert ids.tolist() == [[75, 72, 69, 83, 220, 83, 71, 68], [75, 72, 69, 83, 256, 256, 256, 256]]
    assert policy.tokenizer.pad_id == 256


def test_checkpoint_of_another_shape_is_refused(tmp_path):
    spec = micro_spec()
    save_random_parts(spec, tmp_path)
    spec.model.dinov2.pretrained_dir = str(tmp_path / "dinov2")
    spec.model.dinov2.hidden_size = 64
    spec.model.dinov2.intermediate_size = 128
    with pytest.raises(SpecError, match="checkpoint has"):
        build_policy(spec)
