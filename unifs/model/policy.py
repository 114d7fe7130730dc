"""UniFSPolicy: the whole model as an ordered list of cached computations ("units").

Every unit has a name, a frequency group and a function of the state (a dict of tensors with one
leading sample dim N). Training applies FFR with each unit's group interval over the N = B*K'
samples (so position t holds what cached inference holds at step t): a unit runs at its block
starts and is copied over each block (sparse), or runs everywhere and is then replaced (dense); the
inference engine runs the same units over one sample, only those of due groups, and keeps the
others' outputs. One code path for both is what makes the exactness invariant hold.

Unit order: for each tower: embed, layers; then llm.input, LLM layers; then the proprio token
(group 0: every step) and the expert blocks.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Callable, Sequence

import torch
import torch.nn.functional as F
from torch import nn

from unifs.config.model_schema import ModelConfig

from .expert import ActionExpert
from .film import InstructionFiLM
from .ffr import ffr, ffr_blocks
from .inputs import Observation
from .llm import LanguageModel
from .schedule import Schedule
from .tokenizer import build_tokenizer
from .vision import VisionTower

State = dict[str, torch.Tensor]


@dataclass(frozen=True)
class Unit:
    name: str
    group: int
    reads: tuple[str, ...]  # state keys the unit reads
    fn: Callable[[State], torch.Tensor | State]


class UniFSPolicy(nn.Module):
    def __init__(self, cfg: ModelConfig, lvi: bool, mls: bool, intervals: list[int], mls_weight: float = 1.0,
                 grasp_weight: float = 0.0):
        super().__init__()
        self.cfg, self.mls, self.mls_weight, self.grasp_weight = cfg, mls, mls_weight, grasp_weight
        self.schedule = Schedule(cfg, lvi)
        self.intervals = self.schedule.check(intervals, "training intervals")
        self.tokenizer = build_tokenizer(cfg.llm.pretrained_dir, cfg.llm.max_text_tokens)
        self.towers = nn.ModuleDict({n: VisionTower(n, t, cfg.image_size, cfg.attention) for n, t in cfg.towers().items()})
        vision_width = sum(t.width for t in self.towers.values())
        self.llm = LanguageModel(cfg.llm, vision_width, cfg.num_action_queries, cfg.attention)
        widths = {n: t.width for n, t in self.towers.items()}
        self.film = (InstructionFiLM(self.llm.width, widths, cfg.film_input == "centered", cfg.film_init_std)
                     if cfg.instruction_film else None)
        latents = self.schedule.expert_latents
        self.expert = ActionExpert(
            self.llm.width, cfg.expert.num_heads, cfg.expert.intermediate_size,
            [vision_width if lat.source == "vision" else self.llm.width for lat in latents],
            [lat.source == "llm" for lat in latents],
            cfg.chunk_size, cfg.action_dim, cfg.proprio_dim, cfg.dropout, cfg.expert.gate_init,
        )
        # an auxiliary training head only (train.grasp_aux_weight); no unit reads it, so inference never runs it
        self.grasp_head = nn.Linear(self.llm.width, 3) if grasp_weight > 0 else None
        self.units = self._units()

    # -- the computation graph -------------------------------------------------------------------

    def _units(self) -> list[Unit]:
        units: list[Unit] = []
        embed_reads = ("images", "text_ids") if self.film is not None else ("images",)
        for name, tower in self.towers.items():
            groups = self.schedule.tower_groups[name]
            units.append(Unit(f"{name}.embed", groups[0], embed_reads, partial(self._tower_embed, name)))
            units += [Unit(f"{name}.{i}", g, (f"{name}.{i - 1}" if i else f"{name}.embed",), partial(self._tower_layer, name, i))
                      for i, g in enumerate(groups)]
        groups = self.schedule.llm_groups
        last = tuple(f"{n}.{len(t.layers) - 1}" for n, t in self.towers.items())
        units.append(Unit("llm.input", groups[0], last + ("images", "text_ids"), self._llm_input))
        units += [Unit(f"llm.{i}", g, (f"llm.{i - 1}" if i else "llm.input", "llm.mask"), partial(self._llm_layer, i))
                  for i, g in enumerate(groups)]
        units.append(Unit("expert.proprio", 0, ("proprio",), self._proprio_token))
        for i, (g, lat) in enumerate(zip(self.schedule.expert_groups, self.schedule.expert_latents)):
            source = [f"{n}.{lat.layer}" for n in self.towers] if lat.source == "vision" else [f"llm.{lat.layer}", "llm.valid"]
            reads = ([f"expert.{i - 1}"] if i else []) + source + ["expert.proprio"]
            units.append(Unit(f"expert.{i}", g, tuple(reads), partial(self._expert_block, i)))
        return units

    def _tower_embed(self, name: str, s: State) -> torch.Tensor:
        h = self.towers[name].embed(s["images"])
        if self.film is None:
            return h
        return self.film(name, h, self.film_pooled(s["text_ids"]))

    def film_pooled(self, ids: torch.Tensor) -> torch.Tensor:
        """What FiLM reads of the instructions `ids` (N, L): their pooled token embeddings (film.pooled)."""
        return self.film.pooled(self.llm.embed_tokens(ids), ids != self.tokenizer.pad_id)

    def _tower_layer(self, name: str, i: int, s: State) -> torch.Tensor:
        return self.towers[name].layer(i, s[f"{name}.{i - 1}" if i else f"{name}.embed"])

    def vision_tokens(self, s: State, layer: int | None) -> torch.Tensor:
        """Patch tokens of `layer` (None = each tower's last), towers concatenated on channels."""
        parts = [t.patches(s[f"{n}.{len(t.layers) - 1 if layer is None else layer}"]) for n, t in self.towers.items()]
        return torch.cat(parts, dim=-1)

    def _llm_input(self, s: State) -> State:
        tokens = pool_grid(self.vision_tokens(s, None), s["images"].shape[1], self.cfg.llm_image_pool)
        return self.llm.embed(tokens, s["text_ids"], self.tokenizer.pad_id)

    def _llm_layer(self, i: int, s: State) -> torch.Tensor:
        return self.llm.layer(i, s[f"llm.{i - 1}" if i else "llm.input"], s["llm.mask"])

    def _proprio_token(self, s: State) -> torch.Tensor:
        return self.expert.proprio_token(s["proprio"])

    def _expert_block(self, i: int, s: State) -> torch.Tensor:
        lat = self.schedule.expert_latents[i]
        x = s[f"expert.{i - 1}"] if i else self.expert.start(s["expert.proprio"].shape[0])
        if lat.source == "vision":
            raw, valid, queries = self.vision_tokens(s, lat.layer), None, None
        else:
            h, q = s[f"llm.{lat.layer}"], self.cfg.num_action_queries
            raw, valid, queries = h[:, :-q], s["llm.valid"][:, :-q], h[:, -q:]
        return self.expert.blocks[i](x, raw, valid, queries, s["expert.proprio"])

    def run(self, state: State, due: Callable[[Unit], bool] = lambda u: True,
            after: Callable[[Unit, str, torch.Tensor], torch.Tensor] = lambda u, k, h: h,
            call: Callable[[Unit, State], torch.Tensor | State] = lambda u, s: u.fn(s),
            units: Sequence[Unit] | None = None) -> State:
        """Run the due units in order (`call(unit, state)`), writing `after(unit, key, output)` into
        `state` (in place). `units`: another order of self.units that respects their reads (refresh.py)."""
        for unit in self.units if units is None else units:
            if not due(unit):
                continue
            out = call(unit, state)
            for key, value in (out.items() if isinstance(out, dict) else [(unit.name, out)]):
                state[key] = after(unit, key, value)
        return state

    # -- training --------------------------------------------------------------------------------

    def tokenize(self, texts: list[str]) -> torch.Tensor:
        return self.tokenizer(list(texts))

    def forward_train(self, obs: Observation, intervals: list[int] | None = None,
                      sparse: bool = True, phase: int = 0) -> list[torch.Tensor]:
        """One decoded chunk (B, K', T, D) per MLS group, FFR along K' with the training intervals
        (and the blocks' `phase`, unifs/model/ffr.py).

        Dense is Algorithm 2 as written: every unit over all B*K' samples, then FFR. Sparse runs a
        unit of interval n over its block starts only (every n-th position, whose inputs are the
        ones dense FFR keeps) and copies each result over its block: the same values and gradients
        (the positions dense throws away get no gradient), about 1 / n of the unit's FLOPs.
        """
        return self.decoded(self.train_state(obs, intervals, sparse, phase), obs.leading_shape)

    def train_state(self, obs: Observation, intervals: list[int] | None = None, sparse: bool = True,
                    phase: int = 0) -> State:
        """Every unit's output over the B*K' samples under FFR (forward_train's state, before decoding)."""
        if len(obs.leading_shape) != 2:
            raise ValueError(f"forward_train wants leading dims (B, K'), got {obs.leading_shape}")
        b, k = obs.leading_shape
        intervals = self.intervals if intervals is None else self.schedule.check(intervals)
        if sparse:
            return self.run(obs.flat(), call=lambda unit, s: run_at_block_starts(unit, s, b, k, intervals[unit.group], phase))
        return self.run(obs.flat(), after=dense_ffr(b, k, intervals, phase))

    def decoded(self, state: State, leading: tuple[int, int]) -> list[torch.Tensor]:
        """One decoded chunk (B, K', T, D) per MLS group, from a train_state."""
        return [self.expert.decode(state[f"expert.{i}"]).unflatten(0, leading) for i in self.schedule.mls_ends]

    def grasp_prediction(self, state: State, leading: tuple[int, int]) -> torch.Tensor:
        """(B, K', 3): the grasp point (centred and scaled: unifs.data.grasp) predicted from the last expert
        block's chunk latent, averaged over the chunk."""
        last = state[f"expert.{len(self.schedule.expert_latents) - 1}"]
        return self.grasp_head(last.mean(dim=1)).unflatten(0, leading)

    def forward(self, obs: Observation) -> list[torch.Tensor]:
        return self.forward_train(obs)

    def loss(self, obs: Observation, target_chunks: torch.Tensor, intervals: list[int] | None = None,
             sparse: bool = True, phase: int = 0, grasp: torch.Tensor | None = None,
             grasp_counted: torch.Tensor | None = None, grasp_boost: float = 1.0) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """L1 on normalised actions (B, K', T, D); MLS: mean over expert groups (each earlier group
        weighted `mls_weight` against the last), else the last group. With a grasp head, plus
        `grasp_weight` times `grasp_boost` times the L1 between its prediction and `grasp` (B, 3), each
        trajectory's point, over the samples `grasp_counted` (B, K') marks (None: all of them; none marked: 0)."""
        state = self.train_state(obs, intervals, sparse, phase)
        chunks = self.decoded(state, obs.leading_shape)
        levels = {f"level_{i}": F.l1_loss(c, target_chunks) for i, c in enumerate(chunks)}
        loss = self.action_loss(torch.stack(list(levels.values())))
        if self.grasp_head is None:
            return loss, levels
        if grasp is None:
            raise ValueError("this policy has a grasp head (train.grasp_aux_weight > 0): loss needs the batch's grasp points")
        error = (self.grasp_prediction(state, obs.leading_shape) - grasp[:, None]).abs().mean(dim=-1)  # (B, K')
        counted = torch.ones_like(error) if grasp_counted is None else grasp_counted.to(error.dtype)
        levels["grasp"] = (error * counted).sum() / counted.sum().clamp(min=1)
        return loss + self.grasp_weight * grasp_boost * levels["grasp"], levels

    def action_loss(self, losses: torch.Tensor) -> torch.Tensor:
        """The action loss from each MLS group's L1 (`losses`, the last group's last)."""
        if not self.mls:
            return losses[-1]
        if self.mls_weight == 1.0:  # the mean itself: runs trained before the weight existed reproduce bitwise
            return losses.mean()
        weights = torch.full_like(losses, self.mls_weight)
        weights[-1] = 1.0
        return (weights * losses).sum() / weights.sum()

    @property
    def device(self) -> torch.device:
        return self.expert.chunk.device


def dense_ffr(b: int, k: int, intervals: list[int], phase: int = 0) -> Callable[[Unit, str, torch.Tensor], torch.Tensor]:
    """`run`'s `after` for dense FFR: replace each unit output along K' with its group's interval."""
    # block size over which each state tensor is known to be constant along K' (one phase for all)
    constant = {"images": 1, "proprio": 1, "text_ids": 1}

    def replace(unit: Unit, key: str, h: torch.Tensor) -> torch.Tensor:
        n = intervals[unit.group]
        # a unit whose inputs are all constant over its blocks is itself: FFR would change nothing
        skip = all(constant[k] % n == 0 for k in unit.reads)
        constant[key] = n
        return h if skip else ffr(h.unflatten(0, (b, k)), n, dim=1, phase=phase).flatten(0, 1)

    return replace


def run_at_block_starts(unit: Unit, state: State, b: int, k: int, n: int, phase: int = 0) -> torch.Tensor | State:
    """`unit` over the block starts (0, n, 2n, ...; with a phase, `ffr_blocks`'s) of each of the b
    sequences of length k, each result copied over its block: what dense FFR computes for this unit."""
    if n == 1:
        return unit.fn(state)
    starts, block = ffr_blocks(k, n, state[unit.reads[0]].device, phase)
    out = unit.fn({key: state[key].unflatten(0, (b, k)).index_select(1, starts).flatten(0, 1) for key in unit.reads})

    def spread(h: torch.Tensor) -> torch.Tensor:
        return h.unflatten(0, (b, -1)).index_select(1, block).flatten(0, 1)

    return {key: spread(h) for key, h in out.items()} if isinstance(out, dict) else spread(out)


def pool_grid(tokens: torch.Tensor, cams: int, factor: int) -> torch.Tensor:
    """(N, cams * g * g, W) patch tokens -> (N, cams * (g / factor)^2, W), average over factor x factor."""
    if factor == 1:
        return tokens
    n, _, w = tokens.shape
    g = int(round((tokens.shape[1] // cams) ** 0.5))
    grid = tokens.reshape(n * cams, g, g, w).permute(0, 3, 1, 2)
    pooled = F.avg_pool2d(grid, factor).permute(0, 2, 3, 1)
    return pooled.reshape(n, -1, w)


def build_policy(spec) -> UniFSPolicy:
    """The policy of a resolved Spec: spec.model, spec.components, spec.training_intervals()."""
    c = spec.components
    return UniFSPolicy(spec.model, lvi=c.lvi, mls=c.mls, intervals=spec.training_intervals(), mls_weight=c.mls_weight,
                       grasp_weight=spec.train.grasp_aux_weight)
