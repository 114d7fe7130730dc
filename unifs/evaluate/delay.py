"""Latency-aware evaluation: the simulator steps on at task.control_freq while a prediction is computed.

A prediction from the observation at env step t takes `ms` (measured, or from the latency model
eval.group_ms: the sum of the costs of the groups that ran). The world then moves on for
d = ceil(ms / control period) steps, running what is left of the previous chunk, then a hold
(no motion, the gripper as last commanded). The new chunk's first d actions belong to steps that
have passed and are skipped, as Real-Time Chunking's naive asynchronous baseline does; its next
eval.exec_horizon actions run (fewer where the chunk ends), and the next prediction starts.
With eval.delay=none, d = 0 and an episode is what synchronous evaluation gives.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Delay:
    mode: str = "none"  # eval.delay: none | measured | model
    control_freq: float = 20.0  # Hz
    group_ms: tuple[float, ...] = ()  # model: the cost of each group when it runs

    @property
    def period_ms(self) -> float:
        return 1000.0 / self.control_freq

    def step_ms(self, record: dict) -> float:
        """The latency of an engine step (a history row: its `ms` and `groups_ran`)."""
        if self.mode == "measured":
            return float(record["ms"])
        if self.mode == "model":
            return float(sum(self.group_ms[g] for g in record["groups_ran"]))
        return 0.0

    def steps(self, record: dict) -> int:
        """Env steps that pass while the step's prediction is computed."""
        if self.mode == "none":
            return 0
        return math.ceil(self.step_ms(record) / self.period_ms - 1e-9)  # a latency of exactly one period is 1 step


def delay_of_spec(spec) -> Delay:
    return Delay(spec.eval.delay, float(spec.task.control_freq), tuple(spec.eval.group_ms))


def hold_action(previous: np.ndarray | None, dim: int) -> np.ndarray:
    """No motion; the gripper (the last entry) as last commanded, open (-1) before any command."""
    action = np.zeros(dim)
    action[-1] = -1.0 if previous is None else previous[-1]
    return action


def plan(chunk: np.ndarray, leftover: np.ndarray, delay: int, exec_horizon: int,
         previous: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(the actions run until the next prediction, what is left of `chunk` after them).

    `leftover`: the previous chunk's actions not yet run; `previous`: the last action run."""
    waiting = []
    for i in range(delay):
        action = leftover[i] if i < len(leftover) else hold_action(waiting[-1] if waiting else previous, chunk.shape[1])
        waiting.append(action)
    start = min(delay, len(chunk) - 1)  # a prediction slower than its chunk still runs its last action
    actions = np.concatenate([np.reshape(waiting, (-1, chunk.shape[1])), chunk[start:start + exec_horizon]])
    return actions, chunk[start + exec_horizon:]


def delay_summary(delay: Delay, steps: list[dict]) -> dict:
    """eval.json's `delay`: the mode, its latency model, and the env steps that passed per prediction."""
    passed = np.asarray([s.get("delay", 0) for s in steps], dtype=int)
    counts = np.bincount(passed) if passed.size else np.zeros(1, dtype=int)
    return {"mode": delay.mode, "group_ms": list(delay.group_ms), "control_period_ms": delay.period_ms,
            "mean_steps": float(passed.mean()) if passed.size else 0.0, "max_steps": int(passed.max(initial=0)),
            "steps_histogram": {str(d): int(n) for d, n in enumerate(counts) if n}}
