"""The LLM: real Qwen2 decoder layers, run one by one over [image tokens, instruction, ActionQuery].

The input embedding (projector MLP on the channel-concatenated vision tokens, token embeddings of
the instruction, the learned ActionQuery tokens) is its own cached computation; each decoder layer
is another. Attention is causal over the whole sequence; padded instruction tokens are never
attended to. RoPE positions are 0..S-1 (padding keeps its slot, so the layout is fixed).
"""
from __future__ import annotations

import torch
from torch import nn

from unifs.config.model_schema import LLMConfig
from unifs.errors import SpecError


def build_qwen(cfg: LLMConfig, attention: str) -> nn.Module:
    from transformers import Qwen2Config, Qwen2Model

    if cfg.pretrained_dir:
        model = Qwen2Model.from_pretrained(cfg.pretrained_dir, attn_implementation=attention)
        got = (model.config.hidden_size, model.config.num_hidden_layers)
        if got != (cfg.hidden_size, cfg.num_layers):
            raise SpecError(
                f"model.llm.pretrained_dir={cfg.pretrained_dir}: checkpoint has hidden_size, num_layers = {got}, "
                f"the spec says {(cfg.hidden_size, cfg.num_layers)}"
            )
        return model
    return Qwen2Model(Qwen2Config(
        hidden_size=cfg.hidden_size, num_hidden_layers=cfg.num_layers, num_attention_heads=cfg.num_heads,
        num_key_value_heads=cfg.num_kv_heads, intermediate_size=cfg.intermediate_size, rope_theta=cfg.rope_theta,
        vocab_size=cfg.vocab_size, max_position_embeddings=4096, attn_implementation=attention,
    ))


class LanguageModel(nn.Module):
    def __init__(self, cfg: LLMConfig, vision_width: int, num_queries: int, attention: str):
        super().__init__()
        hf = build_qwen(cfg, attention)
        self.width = hf.config.hidden_size
        self.embed_tokens, self.layers, self.rotary = hf.embed_tokens, hf.layers, hf.rotary_emb
        self.projector = nn.Sequential(
            nn.LayerNorm(vision_width), nn.Linear(vision_width, self.width), nn.GELU(), nn.Linear(self.width, self.width)
        )
        self.action_queries = nn.Parameter(torch.randn(num_queries, self.width) * 0.02)

    def embed(self, image_tokens: torch.Tensor, text_ids: torch.Tensor, pad_id: int) -> dict[str, torch.Tensor]:
        """Sequence (N, S, W), its additive attention mask (N, 1, S, S) and key validity (N, S)."""
        n = image_tokens.shape[0]
        image = self.projector(image_tokens)
        text = self.embed_tokens(text_ids)
        queries = self.action_queries.expand(n, -1, -1)
        seq = torch.cat([image, text, queries], dim=1)
        valid = torch.ones(seq.shape[:2], dtype=torch.bool, device=seq.device)
        valid[:, image.shape[1] : image.shape[1] + text.shape[1]] = text_ids != pad_id
        return {"llm.input": seq, "llm.mask": causal_mask(valid, seq.dtype), "llm.valid": valid}

    def layer(self, i: int, h: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        positions = torch.arange(h.shape[1], device=h.device)[None]
        return self.layers[i](h, attention_mask=mask, position_ids=positions, position_embeddings=self.rotary(h, positions))


def causal_mask(valid: torch.Tensor, dtype: torch.dtype) -> torch.Tensor:
    """Additive mask: query i sees key j iff j <= i and key j is valid. Image tokens come first and
    are always valid, so no row is fully masked."""
    s = valid.shape[1]
    causal = torch.ones(s, s, dtype=torch.bool, device=valid.device).tril()
    allowed = causal[None] & valid[:, None, :]
    mask = torch.zeros(allowed.shape, dtype=dtype, device=valid.device)
    return mask.masked_fill(~allowed, torch.finfo(dtype).min)[:, None]
