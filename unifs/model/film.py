"""Instruction FiLM: a per-channel scale and shift of each vision tower's patch embedding, computed
from the instruction (FiLM, Perez et al. 2018; RT-1 conditions its image trunk the same way).

The LLM sees image tokens before the instruction (causal order), so without this the towers and
every image token stay blind to the task, and telling "the red cube" from "the green cube" has to
be learned by attention over pooled, task-free image features. The instruction's mean token
embedding (the LLM's own table), layer-normed, maps to (gamma, beta) per tower. The maps start at
zero, so an untrained FiLM is the identity.
"""
from __future__ import annotations

import torch
from torch import nn


class InstructionFiLM(nn.Module):
    def __init__(self, text_width: int, tower_widths: dict[str, int]):
        super().__init__()
        self.norm = nn.LayerNorm(text_width)
        self.maps = nn.ModuleDict({name: nn.Linear(text_width, 2 * width) for name, width in tower_widths.items()})
        for m in self.maps.values():
            nn.init.zeros_(m.weight)
            nn.init.zeros_(m.bias)

    def pooled(self, token_embeddings: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """(N, L, W) embeddings, (N, L) validity -> (N, W): the mean over valid tokens, layer-normed
        (an empty instruction pools to zeros)."""
        weights = valid.to(token_embeddings.dtype)[..., None]
        mean = (token_embeddings * weights).sum(1) / weights.sum(1).clamp(min=1.0)
        return self.norm(mean)

    def forward(self, tower: str, tokens: torch.Tensor, pooled: torch.Tensor) -> torch.Tensor:
        """Tokens (N, n_cams, tokens, width) scaled by 1 + gamma and shifted by beta of `pooled` (N, W)."""
        gamma, beta = self.maps[tower](pooled).to(tokens.dtype)[:, None, None].chunk(2, dim=-1)
        return tokens * (1 + gamma) + beta
