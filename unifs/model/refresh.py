"""Which groups run at an inference step: a fixed schedule, drift-triggered refresh, or random refresh.

    refresh = make_refresh(policy, "drift", intervals, thresholds=[0, .02, .02, .01, .01], max_intervals=[1, 2, 8, 32, 128])
    engine = InferenceEngine(policy, intervals, refresh=refresh)

Every mode keeps the nesting of the fixed schedules: the groups that run at a step are always a prefix
0..m (when group k refreshes, every faster group is fresh too), and group 0 runs at every step.

- fixed:  group g runs iff t % intervals[g] == 0 (why: "schedule"; group 0's reason is always "every").
- drift:  group k >= 1 refreshes when group k - 1 refreshed at this step and the drift of group k's
          input since group k's last refresh is >= thresholds[k] (why: "drift"), or when
          max_intervals[k] steps have passed since its last refresh (why: "max"; every faster group
          then refreshes too, why: "nested", unless its own maximum also passed). The first step of an
          episode runs every group (why: "start").
- random: the same maxima; where drift would compare, group k refreshes with probability probs[k]
          instead (why: "random"), from a generator seeded by (seed, the episode's seed). Set probs[k]
          to a drift setting's share of drift triggers per comparison (eval.json's
          refresh.groups[k].trigger_prob) to refresh each group about as often as that setting.

The input of group k (its "probe") is every hidden state that a unit of group k in the towers or the
LLM reads and that a faster group writes: for the tiny and paper layouts the output of group k - 1's
last layer in each tower (k = 1, 2), or in the LLM (k = 3, 4). It is fresh at the moment group k is
decided, because group k - 1 has just run. Its drift is 1 - cos between its value now and its value
at group k's last refresh, per token, averaged over tokens, then over the probe's tensors, and clamped
at 0 (so threshold 0 always refreshes). The expert's blocks are left out: what they read from faster
groups is either a probe already counted or the proprio token, which a cached block keeps by design.

Decisions are made inside the step, between units: the drift mode runs the units in an order where
each group's probe is computed before the group's first unit (`refresh_order`), which the values do
not depend on (each unit is a function of the state it reads). The comparison is part of the step,
so it counts in the measured latency; its FLOPs (6 per compared element: a dot product and two
norms, elementwise work that FlopCounterMode does not count) are reported per step as `check_flops`.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numpy as np
import torch

from unifs.config.schema import REFRESH_MODES
from unifs.errors import SpecError

from .policy import State, UniFSPolicy, Unit
from .schedule import due_groups

NO_MAX = 1 << 62  # an empty eval.max_intervals: no maximum
CHECK_FLOPS_PER_ELEMENT = 6  # 1 - cos: a dot product and two squared norms, a multiply-add each


@dataclass
class StepRecord:
    """What a refresh decided at one step: the groups that ran, why each did, the drift it compared."""
    groups_ran: list[int] = field(default_factory=list)
    why: list[str] = field(default_factory=list)  # one per group that ran
    drift: dict[int, float] = field(default_factory=dict)  # group -> drift compared at this step
    checked: list[int] = field(default_factory=list)  # groups whose refresh was decided by drift or a draw
    check_flops: int = 0


class Refresh:
    """Base: decides per step which groups run. `upfront` modes know the groups before the step runs
    (so captured steps work); the drift mode decides between units, through `due`."""

    mode = "fixed"
    upfront = True

    def __init__(self, policy: UniFSPolicy, intervals: list[int]):
        self.num_groups = policy.schedule.num_groups
        self.intervals = list(intervals)
        self.order: list[Unit] = list(policy.units)
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        self.record = StepRecord()

    def begin(self, t: int) -> list[int] | None:
        """Start step t; the groups that run, when known before the step (else None: ask `due`)."""
        self.record = StepRecord(groups_ran=due_groups(self.intervals, t))
        self.record.why = ["schedule" if g else "every" for g in self.record.groups_ran]
        return self.record.groups_ran

    def due(self, unit: Unit, state: State) -> bool:
        return unit.group in self.record.groups_ran

    def end(self, state: State) -> StepRecord:
        return self.record


class FixedRefresh(Refresh):
    pass


class TriggeredRefresh(Refresh):
    """Shared by drift and random: the first step, maximum intervals and nesting; `trigger` decides the rest."""

    def __init__(self, policy: UniFSPolicy, intervals: list[int], max_intervals: list[int] | None):
        k = policy.schedule.num_groups
        self.max_intervals = list(max_intervals) if max_intervals else [1] + [NO_MAX] * (k - 1)
        if len(self.max_intervals) != k or self.max_intervals[0] != 1:
            raise SpecError(f"max intervals {max_intervals}: one per group ({k}), group 0's = 1", "eval.max_intervals")
        super().__init__(policy, intervals)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.t = -1
        self.last: list[int | None] = [None] * self.num_groups  # step of each group's last refresh

    def forced(self, t: int) -> tuple[int, list[str]]:
        """The slowest group a maximum interval (or the episode's start) forces at t, and why each of
        0..it refreshes."""
        if self.last[0] is None:
            return self.num_groups - 1, ["every"] + ["start"] * (self.num_groups - 1)
        top = max((g for g in range(1, self.num_groups) if t - self.last[g] >= self.max_intervals[g]), default=0)
        why = ["every"] + ["max" if t - self.last[g] >= self.max_intervals[g] else "nested" for g in range(1, top + 1)]
        return top, why

    def begin(self, t: int) -> list[int] | None:
        self.t = t
        top, why = self.forced(t)
        self.record = StepRecord(groups_ran=list(range(top + 1)), why=why)
        self.open = top + 1  # the next group to decide; groups beyond a group that did not refresh never do
        return None

    def end(self, state: State) -> StepRecord:
        for g in self.record.groups_ran:
            self.last[g] = self.t
        return self.record


class RandomRefresh(TriggeredRefresh):
    mode = "random"

    def __init__(self, policy: UniFSPolicy, intervals: list[int], probs: list[float],
                 max_intervals: list[int] | None, seed: int = 0):
        if len(probs) != policy.schedule.num_groups or probs[0] != 1 or any(not 0 <= p <= 1 for p in probs):
            raise SpecError(f"refresh probabilities {probs}: one per group, group 0's = 1, each in [0, 1]", "eval.refresh_probs")
        self.probs, self.seed = list(probs), seed
        super().__init__(policy, intervals, max_intervals)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.rng = np.random.default_rng([self.seed, 0 if seed is None else seed])

    def begin(self, t: int) -> list[int]:
        super().begin(t)
        for g in range(self.open, self.num_groups):  # decided before the step: captured steps work too
            self.record.checked.append(g)
            if self.rng.random() >= self.probs[g]:
                break
            self.record.groups_ran.append(g)
            self.record.why.append("random")
        return self.record.groups_ran


class DriftRefresh(TriggeredRefresh):
    mode = "drift"
    upfront = False

    def __init__(self, policy: UniFSPolicy, intervals: list[int], thresholds: list[float],
                 max_intervals: list[int] | None):
        k = policy.schedule.num_groups
        if len(thresholds) != k or thresholds[0] != 0 or any(not v >= 0 for v in thresholds):
            raise SpecError(f"drift thresholds {thresholds}: one per group ({k}), group 0's = 0, each >= 0",
                            "eval.drift_thresholds")
        self.thresholds = [float(v) for v in thresholds]
        self.probes = probe_keys(policy)
        super().__init__(policy, intervals, max_intervals)
        self.order = refresh_order(policy)
        check_probes_precede(self.order, self.probes)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.reference: dict[int, list[torch.Tensor]] = {}  # group -> its probe at its last refresh

    def begin(self, t: int) -> None:
        super().begin(t)
        self.decided = set(self.record.groups_ran)
        return None

    def due(self, unit: Unit, state: State) -> bool:
        while self.open <= unit.group:
            self.decide(self.open, state)
        return unit.group in self.decided

    def decide(self, g: int, state: State) -> None:
        """Group g's refresh (g - 1 refreshed at this step, else the prefix stopped before it)."""
        self.open = g + 1
        if g - 1 not in self.decided or not self.probes[g] or g not in self.reference:
            self.open = self.num_groups  # no faster group ran (or nothing to compare): nothing slower runs
            return
        now = [state[key] for key in self.probes[g]]
        value = probe_drift(self.reference[g], now)
        self.record.drift[g] = value
        self.record.checked.append(g)
        self.record.check_flops += CHECK_FLOPS_PER_ELEMENT * sum(h.numel() for h in now)
        if value >= self.thresholds[g]:
            self.decided.add(g)
            self.record.groups_ran.append(g)
            self.record.why.append("drift")
        else:
            self.open = self.num_groups

    def end(self, state: State) -> StepRecord:
        for g in self.record.groups_ran:
            if self.probes.get(g):  # its input as it refreshed: what the next comparison starts from
                self.reference[g] = [state[key].clone() for key in self.probes[g]]
        return super().end(state)


def probe_drift(before: list[torch.Tensor], now: list[torch.Tensor]) -> float:
    """1 - cos per token, mean over tokens, mean over tensors, clamped at 0."""
    values = [(1 - torch.nn.functional.cosine_similarity(a.float(), b.float(), dim=-1, eps=1e-8)).mean().clamp_min(0)
              for a, b in zip(before, now)]
    return float(torch.stack(values).mean())


def probe_keys(policy: UniFSPolicy) -> dict[int, list[str]]:
    """Group -> the hidden states its tower and LLM units read from faster groups' units (unit outputs
    only: not the images, the text, or the LLM's mask)."""
    group_of = {u.name: u.group for u in policy.units}
    probes: dict[int, list[str]] = {g: [] for g in range(policy.schedule.num_groups)}
    for unit in policy.units:
        if unit.name.startswith("expert."):
            continue
        for key in unit.reads:
            if key in group_of and group_of[key] < unit.group and key not in probes[unit.group]:
                probes[unit.group].append(key)
    return probes


def refresh_order(policy: UniFSPolicy) -> list[Unit]:
    """The units in an order that respects what each reads and runs faster groups first where it can
    (a topological order by (group, position)): every tower's fast layers come before any slower layer."""
    writer = {}
    for i, unit in enumerate(policy.units):
        writer[unit.name] = i
    writer.update({"llm.mask": writer["llm.input"], "llm.valid": writer["llm.input"]})
    needs = [{writer[k] for k in u.reads if k in writer and writer[k] != i} for i, u in enumerate(policy.units)]
    users: dict[int, list[int]] = {}
    for i, deps in enumerate(needs):
        for d in deps:
            users.setdefault(d, []).append(i)
    left = [len(d) for d in needs]
    ready = [(u.group, i) for i, u in enumerate(policy.units) if not left[i]]
    heapq.heapify(ready)
    order = []
    while ready:
        _, i = heapq.heappop(ready)
        order.append(policy.units[i])
        for j in users.get(i, []):
            left[j] -= 1
            if not left[j]:
                heapq.heappush(ready, (policy.units[j].group, j))
    assert len(order) == len(policy.units), "the units' reads form a cycle"
    return order


def check_probes_precede(order: list[Unit], probes: dict[int, list[str]]) -> None:
    """Each group's probe must be written before the group (or any slower one) is decided."""
    position = {u.name: i for i, u in enumerate(order)}
    first: dict[int, int] = {}
    for i, u in enumerate(order):
        first.setdefault(u.group, i)
    for g, keys in probes.items():
        decided_at = min(i for h, i in first.items() if h >= g)
        late = [k for k in keys if position[k] > decided_at]
        if late:
            raise SpecError(f"drift refresh: group {g} reads {late} from faster groups, computed only after the group "
                            "must be decided; this layer layout cannot be refreshed by drift")


def make_refresh(policy: UniFSPolicy, mode: str, intervals: list[int], *, thresholds: list[float] | None = None,
                 max_intervals: list[int] | None = None, probs: list[float] | None = None, seed: int = 0) -> Refresh:
    """The refresh of eval.refresh (fixed uses `intervals`; drift and random ignore them)."""
    if mode not in REFRESH_MODES:
        raise SpecError(f"eval.refresh={mode!r}: expected one of {', '.join(REFRESH_MODES)}", "eval.refresh")
    if mode == "fixed":
        return FixedRefresh(policy, intervals)
    if mode == "drift":
        return DriftRefresh(policy, intervals, list(thresholds or []), max_intervals)
    return RandomRefresh(policy, intervals, list(probs or []), max_intervals, seed)


def refresh_of_spec(policy: UniFSPolicy, spec) -> Refresh:
    """The refresh a resolved spec's eval section asks for."""
    ev = spec.eval
    return make_refresh(policy, ev.refresh, spec.inference_intervals(), thresholds=ev.drift_thresholds,
                        max_intervals=ev.max_intervals, probs=ev.refresh_probs, seed=ev.refresh_seed)
