"""The frequency-group layout: which group every computation belongs to, from the spec alone.

Group g runs at step t iff t % intervals[g] == 0 (else its cached output is reused). Assignment:
  - vision tower layer L and LLM layer L: their `layer_groups` entry; a tower's patch embedding and
    the LLM's input embedding (projector, text, ActionQuery) take the group of their first layer;
  - a latent vector 'vision.L' takes the slowest group of layer L over the enabled towers, 'llm.L'
    the group of LLM layer L;
  - expert block i reads latent i (depth order; reversed with LVI). Its group is the *fastest* group
    among the latents read by blocks 0..i: a block must rerun whenever any input of the blocks below
    it changed. Without LVI block 0 reads a fast latent, so the whole expert runs every step; with LVI
    the first blocks read only slow latents and are cached at that slow rate. The proprio token that
    every block reads does not speed a block up: a cached block keeps the proprio of its last update,
    and FFR trains it exactly that way.
  - MLS groups: maximal runs of consecutive expert blocks whose latents share a frequency group
    (K runs for the paper layout, with or without LVI); each run's last block is decoded.
"""
from __future__ import annotations

from dataclasses import dataclass

from unifs.config.model_schema import ModelConfig
from unifs.config.schema import check_intervals


@dataclass(frozen=True)
class Latent:
    name: str  # 'vision.L' or 'llm.L'
    source: str  # 'vision' | 'llm'
    layer: int
    group: int


class Schedule:
    def __init__(self, cfg: ModelConfig, lvi: bool):
        cfg.validate("model")
        self.num_groups = cfg.num_groups()
        self.tower_groups = {name: list(t.layer_groups) for name, t in cfg.towers().items()}
        self.llm_groups = list(cfg.llm.layer_groups)
        self.latents = [self._latent(name) for name in cfg.latents]
        self.expert_latents = self.latents[::-1] if lvi else list(self.latents)
        self.expert_groups = _running_min([lat.group for lat in self.expert_latents])
        self.mls_ends = _run_ends([lat.group for lat in self.expert_latents])

    def _latent(self, name: str) -> Latent:
        source, layer = name.split(".")
        layer = int(layer)
        if source == "vision":
            group = max(groups[layer] for groups in self.tower_groups.values())
        else:
            group = self.llm_groups[layer]
        return Latent(name, source, layer, group)

    def check(self, intervals: list[int], key: str = "intervals") -> list[int]:
        """Refuse intervals that are not nested or not one per group (SpecError)."""
        check_intervals(list(intervals), key, self.num_groups)
        return list(intervals)

    def table(self) -> dict[str, list[int]]:
        """Group of every layer / block, for docs and tests."""
        out = {f"{name}": list(g) for name, g in self.tower_groups.items()}
        out["llm"] = list(self.llm_groups)
        out["expert"] = list(self.expert_groups)
        return out


def due_groups(intervals: list[int], t: int) -> list[int]:
    """Groups recomputed at step t."""
    return [g for g, n in enumerate(intervals) if t % n == 0]


def _running_min(values: list[int]) -> list[int]:
    out, low = [], None
    for v in values:
        low = v if low is None else min(low, v)
        out.append(low)
    return out


def _run_ends(values: list[int]) -> list[int]:
    """Index of the last element of each maximal run of equal values."""
    return [i for i in range(len(values)) if i == len(values) - 1 or values[i + 1] != values[i]]
