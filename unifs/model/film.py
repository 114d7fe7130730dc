"""Instruction FiLM: a per-channel scale and shift of each vision tower's patch embedding, computed
from the instruction (FiLM, Perez et al. 2018; RT-1 conditions its image trunk the same way).

The LLM sees image tokens before the instruction (causal order), so without this the towers and
every image token stay blind to the task, and telling "the red cube" from "the green cube" has to
be learned by attention over pooled, task-free image features. The instruction's mean token
embedding (the LLM's own table), layer-normed, maps to (gamma, beta) per tower. The maps start at
zero, so an untrained FiLM is the identity, unless `init_std` draws their weights at random.

Instructions that differ in one word share most of their tokens, so their mean embeddings share
most of their direction (cosine 0.91 - 0.94 for lift_colors' three at init). `centered` subtracts
a running average of the mean embedding over training batches before the layer norm, so the maps
read what tells instructions apart; the average is a buffer (saved, and fixed at inference), and
each step's output uses the average from before its own batch, so a sample's features never
depend on the others in its batch.
"""
from __future__ import annotations

import torch
from torch import nn

CENTER_MOMENTUM = 0.01  # per tower per training forward; the first 100 calls average cumulatively


class InstructionFiLM(nn.Module):
    def __init__(self, text_width: int, tower_widths: dict[str, int], centered: bool = False, init_std: float = 0.0):
        super().__init__()
        self.centered = centered
        self.norm = nn.LayerNorm(text_width)
        self.maps = nn.ModuleDict({name: nn.Linear(text_width, 2 * width) for name, width in tower_widths.items()})
        for m in self.maps.values():
            if init_std:
                nn.init.normal_(m.weight, std=init_std)
            else:
                nn.init.zeros_(m.weight)
            nn.init.zeros_(m.bias)
        if centered:
            self.register_buffer("text_average", torch.zeros(text_width))
            self.register_buffer("text_batches", torch.zeros((), dtype=torch.long))

    def pooled(self, token_embeddings: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """(N, L, W) embeddings, (N, L) validity -> (N, W): the mean over valid tokens (`centered`: less
        the running average), layer-normed. An empty instruction pools to zeros before centring."""
        weights = valid.to(token_embeddings.dtype)[..., None]
        mean = (token_embeddings * weights).sum(1) / weights.sum(1).clamp(min=1.0)
        if not self.centered:
            return self.norm(mean)
        centred = mean - self.text_average.to(mean.dtype)
        if self.training and torch.is_grad_enabled():
            self._track(mean.detach())
        return self.norm(centred)

    @torch.no_grad()
    def _track(self, mean: torch.Tensor) -> None:
        rate = max(CENTER_MOMENTUM, 1.0 / float(self.text_batches + 1))
        self.text_average.lerp_(mean.mean(0).to(self.text_average.dtype), rate)
        self.text_batches += 1

    def scale_shift(self, tower: str, pooled: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(gamma, beta), each (N, tower width), of `pooled` (N, W) for `tower`."""
        return self.maps[tower](pooled).chunk(2, dim=-1)

    def forward(self, tower: str, tokens: torch.Tensor, pooled: torch.Tensor) -> torch.Tensor:
        """Tokens (N, n_cams, tokens, width) scaled by 1 + gamma and shifted by beta of `pooled` (N, W)."""
        gamma, beta = (x.to(tokens.dtype)[:, None, None] for x in self.scale_shift(tower, pooled))
        return tokens * (1 + gamma) + beta
