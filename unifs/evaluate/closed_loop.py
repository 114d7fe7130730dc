"""One closed-loop episode: predict a chunk, execute it open-loop, render only at prediction steps
(with eval.delay, the world moves on while a prediction is computed: unifs/evaluate/delay.py)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from unifs.envs import EpisodeSlot
from unifs.evaluate.delay import Delay, plan
from unifs.evaluate.drift import DriftRecorder


@dataclass
class ClosedLoopEpisode:
    index: int
    seed: int
    task: str = ""  # the env's task (a suite task's name)
    init_state: int | None = None  # LIBERO's fixed initial state; None for a seeded robosuite task
    suite_task: int = 0  # the task's index in its suite
    achieved: int | None = None  # the first suite task the scene showed done (env.achieved()), or None
    success: bool = False
    length: int = 0  # env steps
    steps: list[dict] = field(default_factory=list)  # per prediction step: ms, groups_ran, why, drift, checked, check_flops, delay
    drift: list[list[float]] = field(default_factory=list)  # per transition, per layer
    refresh_drift: list[list[float]] = field(default_factory=list)  # against the layer's previous refresh, NaN between
    drift_layers: list[str] = field(default_factory=list)
    drift_groups: list[int] = field(default_factory=list)  # the frequency group of each drift layer
    frames: list[np.ndarray] = field(default_factory=list)  # (n_cams, H, W, 3) per prediction step, if kept
    chunks: list[np.ndarray] = field(default_factory=list)  # executed (T, D) chunks, if kept
    # phases reached (Swap: first cube placed, second pick; Stack: red cube reached, grasped, lifted)
    milestones: dict = field(default_factory=dict)


def step_row(record: dict, delay: int = 0) -> dict:
    """What an episode keeps of an engine history row (InferenceEngine.step), with the env steps that
    passed while it was computed."""
    return {"ms": float(record["ms"]), "groups_ran": list(record["groups_ran"]), "why": list(record["why"]),
            "drift": {int(g): float(v) for g, v in record["drift"].items()}, "checked": list(record["checked"]),
            "check_flops": int(record["check_flops"]), "delay": int(delay)}


def run_episode(env, engine, normalizer, make_observation, *, cameras: list[str], slot: EpisodeSlot, max_steps: int,
                exec_horizon: int, keep_frames: bool, until_achieved: bool = False,
                delay: Delay = Delay()) -> ClosedLoopEpisode:
    """Run the episode of `slot` (its seed, its initial state; the env has selected its task) until
    success or `max_steps` env steps; with `until_achieved`, until any task of the suite is done."""
    ep = ClosedLoopEpisode(index=slot.index, seed=slot.seed, task=env.task_name, init_state=slot.init_state,
                           suite_task=slot.task)
    drift = DriftRecorder()
    obs = env.reset(slot.seed, init_state=slot.init_state)
    engine.reset(slot.seed)  # a random refresh draws from (eval.refresh_seed, the episode's seed)
    leftover, previous = np.empty(0), None  # the previous chunk's actions not yet run; the last action run
    while ep.length < max_steps and not ep.success:
        with torch.inference_mode():
            chunk = engine.step(make_observation(obs))
        record = engine.history[-1]
        steps_passed = delay.steps(record)
        ep.steps.append(step_row(record, steps_passed))
        groups = getattr(engine, "hidden_groups", None) if drift.groups is None else None  # once, at step 0
        drift.add(engine.last_hidden, record["groups_ran"], groups)
        actions = normalizer.unnormalize(chunk.float().cpu().numpy())
        if keep_frames:
            ep.frames.append(np.stack([obs[c] for c in cameras]))
            ep.chunks.append(actions)
        run, leftover = plan(actions, leftover, steps_passed, exec_horizon, previous)
        stop = False
        for k, action in enumerate(run):
            last = k == len(run) - 1 or ep.length + 1 >= max_steps
            step_obs, _, _, _ = env.step(action, render=last)
            previous = action
            ep.length += 1
            achieved = env.achieved()
            if ep.achieved is None:
                ep.achieved = achieved
            if env.success():
                ep.success = True
                break
            if until_achieved and achieved is not None:
                stop = True
                break
            if last:
                break
        if stop:
            break
        obs = step_obs
    ep.drift, ep.refresh_drift, ep.drift_layers = drift.rows, drift.refresh_rows, drift.names or []
    ep.drift_groups = drift.layer_groups
    ep.milestones = env.milestones()
    return ep
