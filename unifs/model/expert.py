"""The bridge-attention action expert: one block per latent vector, a shared decoding head.

The T chunk tokens start from learned per-position embeddings (so the T actions can differ). Each
block lets the chunk tokens attend, in one softmax, to themselves, to the ActionQuery states of its
latent (LLM latents only) and to a proprio token; and, in a second attention whose output is scaled
by tanh(gate) (gate initialised to `model.expert.gate_init`; at 0, VLA-Adapter's choice, the block
starts without it), to the raw tokens of its latent. A separate gated attention keeps the raw
tokens from stealing softmax mass while the gate is closed (scaling the raw scores instead, as
VLA-Adapter does, would attend to them uniformly).
The main attention's sources share one key/value projection; the raw tokens (vision or LLM width)
have their own, which also projects vision latents to the expert width.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def attend(q: torch.Tensor, kv: torch.Tensor, heads: int, valid: torch.Tensor | None = None) -> torch.Tensor:
    """Multi-head attention of q (N, T, W) over kv (N, S, 2W) = [keys, values]; valid (N, S) masks keys."""
    k, v = kv.chunk(2, dim=-1)
    q, k, v = (t.unflatten(-1, (heads, -1)).transpose(1, 2) for t in (q, k, v))
    mask = None if valid is None else valid[:, None, None, :]
    return F.scaled_dot_product_attention(q, k, v, attn_mask=mask).transpose(1, 2).flatten(2)


class ExpertBlock(nn.Module):
    def __init__(self, width: int, heads: int, mlp: int, raw_dim: int, has_queries: bool, dropout: float,
                 gate_init: float = 0.0):
        super().__init__()
        self.heads, self.has_queries = heads, has_queries
        self.norm = nn.LayerNorm(width)
        self.norm_raw = nn.LayerNorm(raw_dim)
        self.norm_queries = nn.LayerNorm(width) if has_queries else None
        self.q = nn.Linear(width, 2 * width)  # one query projection for each of the two attentions
        self.kv = nn.Linear(width, 2 * width)  # chunk tokens, ActionQuery states and proprio token share it
        self.kv_raw = nn.Linear(raw_dim, 2 * width)
        self.gate = nn.Parameter(torch.full((1,), float(gate_init)))
        self.out = nn.Linear(width, width)
        self.norm_mlp = nn.LayerNorm(width)
        self.mlp = nn.Sequential(nn.Linear(width, mlp), nn.GELU(), nn.Linear(mlp, width))
        self.drop = nn.Dropout(dropout)

    def forward(self, x, raw, raw_valid, queries, proprio) -> torch.Tensor:
        """x (N, T, W); raw (N, R, raw_dim) with raw_valid (N, R) or None; queries (N, Q, W) or None;
        proprio (N, 1, W)."""
        h = self.norm(x)
        context = torch.cat([h, self.norm_queries(queries), proprio] if self.has_queries else [h, proprio], dim=1)
        q_main, q_raw = self.q(h).chunk(2, dim=-1)
        main = attend(q_main, self.kv(context), self.heads)
        gated = attend(q_raw, self.kv_raw(self.norm_raw(raw)), self.heads, raw_valid)
        x = x + self.drop(self.out(main + torch.tanh(self.gate) * gated))
        return x + self.drop(self.mlp(self.norm_mlp(x)))


class ActionExpert(nn.Module):
    def __init__(self, width: int, heads: int, mlp: int, raw_dims: list[int], has_queries: list[bool],
                 chunk_size: int, action_dim: int, proprio_dim: int, dropout: float, gate_init: float = 0.0):
        super().__init__()
        self.chunk = nn.Parameter(torch.randn(chunk_size, width) * 0.02)
        self.proprio = nn.Linear(proprio_dim, width)
        self.blocks = nn.ModuleList(
            ExpertBlock(width, heads, mlp, d, q, dropout, gate_init) for d, q in zip(raw_dims, has_queries)
        )
        self.head = nn.Sequential(nn.LayerNorm(width), nn.Linear(width, action_dim))

    def start(self, n: int) -> torch.Tensor:
        return self.chunk.expand(n, -1, -1)

    def proprio_token(self, proprio: torch.Tensor) -> torch.Tensor:
        """(N, proprio_dim) -> (N, 1, W), in the weights' dtype (a bf16 policy reads float proprio)."""
        return self.proprio(proprio.to(self.proprio.weight.dtype))[:, None]

    def decode(self, x: torch.Tensor) -> torch.Tensor:
        """(N, T, W) -> normalised actions (N, T, D)."""
        return self.head(x)
