"""The stateful inference engine: runs only the due groups, reuses every other unit's cache.

    engine = InferenceEngine(policy, intervals=[1, 2, 4, 8, 16])
    engine.reset()
    chunk = engine.step(obs)          # (T, D), normalised actions
    engine.history[-1]                # {"t": 0, "groups_ran": [0, 1, 2, 3, 4], "ms": 31.2, "cpu_ms": 30.9}
    engine.last_hidden["llm.3"]       # hidden states of this step, for drift analysis
    engine.hidden_groups["llm.3"]     # the frequency group of that hidden state

Inference intervals may differ from the training ones (any nested schedule with one interval per
group). Timing covers the whole prediction, from the uint8 observation to the chunk on the host
(the observation's text is already tokenised). `capture="compile"` or `"graphs"` (`eval.capture`)
runs each groups-ran pattern as one captured callable over fixed buffers (capture.py); the first
step runs eagerly and makes those buffers. `refresh` (refresh.py, `eval.refresh`) replaces the fixed
schedule by drift-triggered or random refresh; each history row then also says why each group ran
("why"), the drift it compared ("drift": group -> value), the groups decided by a comparison or a draw
("checked") and the comparisons' FLOPs ("check_flops").
"""
from __future__ import annotations

import time

import torch

from unifs.errors import SpecError

from .capture import CapturedSteps
from .inputs import Observation
from .policy import State, UniFSPolicy
from .refresh import FixedRefresh, Refresh


class InferenceEngine:
    def __init__(self, policy: UniFSPolicy, intervals: list[int], capture: str = "none", refresh: Refresh | None = None):
        self.policy = policy
        self.intervals = policy.schedule.check(intervals, "inference intervals")
        self.refresh = refresh if refresh is not None else FixedRefresh(policy, self.intervals)
        if capture != "none" and not self.refresh.upfront:
            raise SpecError(f"eval.refresh={self.refresh.mode} decides between units which groups run; captured steps "
                            "need them before the step: use eval.capture=none", "eval.capture")
        self.captured = None if capture == "none" else CapturedSteps(policy, capture)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """A new episode; `seed` (the episode's) seeds a random refresh."""
        self.refresh.reset(seed)
        self.t = 0
        # captured steps write into their fixed buffers; step 0 (every group due) overwrites them all
        self.cache: State = self.captured.state if self.captured is not None and self.captured.ready else {}
        self.history: list[dict] = []

    @torch.no_grad()
    def step(self, obs: Observation) -> torch.Tensor:
        """One prediction step for a single observation (no leading dims)."""
        if obs.leading_shape:
            raise ValueError(f"step() takes one observation without leading dims, got {obs.leading_shape}")
        start, cpu_start = time.perf_counter(), time.process_time()
        device = self.policy.device
        groups = self.refresh.begin(self.t)  # None: decided between units (drift)
        if self.captured is not None and self.captured.ready:
            chunk = self.captured.step(obs, groups)
        else:
            chunk = self._eager_step(obs, groups)
        record = self.refresh.end(self.cache)  # keeps what the next drift comparison starts from: timed too
        chunk = chunk.float().cpu()  # a bf16 policy's chunk too
        if device.type == "cuda":
            torch.cuda.synchronize(device)
        self.history.append({
            "t": self.t, "groups_ran": list(record.groups_ran), "ms": (time.perf_counter() - start) * 1e3,
            "cpu_ms": (time.process_time() - cpu_start) * 1e3,  # all threads of this process; see docs/benchmarks.md
            "why": list(record.why), "drift": dict(record.drift), "checked": list(record.checked),
            "check_flops": record.check_flops,
        })
        self.t += 1
        return chunk

    def _eager_step(self, obs: Observation, groups: list[int] | None) -> torch.Tensor:
        self.cache.update(obs.to(self.policy.device).flat())
        if groups is None:  # the refresh decides as the units come
            self.policy.run(self.cache, due=lambda unit: self.refresh.due(unit, self.cache), units=self.refresh.order)
        else:
            due = set(groups)
            self.policy.run(self.cache, due=lambda unit: unit.group in due)
        chunk = self.policy.expert.decode(self.cache[f"expert.{len(self.policy.expert.blocks) - 1}"])[0]
        if self.captured is not None:  # the first step: every group ran, so every state key exists
            self.captured.adopt(self.cache, chunk)
            self.cache = self.captured.state
        return chunk

    @property
    def last_hidden(self) -> dict[str, torch.Tensor]:
        """Every hidden state of the latest step (one sample), plus 'vision.L' (towers concatenated).
        Inputs and the LLM's attention mask / validity are left out: they are not hidden states."""
        skip = ("images", "proprio", "text_ids", "llm.mask", "llm.valid")
        units = {k: v[0] for k, v in self.cache.items() if k not in skip}
        towers = [k for k in units if k.split(".")[0] in self.policy.towers]
        depth = min(len(t.layers) for t in self.policy.towers.values())
        fused = {f"vision.{layer}": self.policy.vision_tokens(self.cache, layer)[0] for layer in range(depth)}
        # in depth order: tower layers, the fused vision latents, then the LLM and the expert
        return {**{k: units[k] for k in towers}, **fused, **{k: v for k, v in units.items() if k not in towers}}

    @property
    def hidden_groups(self) -> dict[str, int]:
        """The frequency group of each hidden state of `last_hidden` (same keys): the group of the unit
        that writes it; a fused 'vision.L' takes the fastest group of its towers' layer L, the group at
        whose steps its value is (at least partly) recomputed."""
        group = {unit.name: unit.group for unit in self.policy.units}
        towers = self.policy.schedule.tower_groups
        out = {}
        for key in self.last_hidden:
            source, _, layer = key.partition(".")
            out[key] = min(g[int(layer)] for g in towers.values()) if source == "vision" else group[key]
        return out
