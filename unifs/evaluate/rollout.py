"""One closed-loop episode: predict a chunk, execute it open-loop, render only at prediction steps."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from unifs.evaluate.drift import DriftRecorder


@dataclass
class Episode:
    index: int
    seed: int
    success: bool = False
    length: int = 0  # env steps
    steps: list[dict] = field(default_factory=list)  # per prediction step: ms, groups_ran
    drift: list[list[float]] = field(default_factory=list)  # per transition, per layer
    drift_layers: list[str] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)  # (n_cams, H, W, 3) per prediction step, if kept
    chunks: list[np.ndarray] = field(default_factory=list)  # executed (T, D) chunks, if kept


def run_episode(env, engine, normalizer, make_observation, *, cameras: list[str], index: int, seed: int,
                max_steps: int, exec_horizon: int, keep_frames: bool) -> Episode:
    """Run until success or `max_steps` env steps."""
    ep = Episode(index=index, seed=seed)
    drift = DriftRecorder()
    obs = env.reset(seed)
    engine.reset()
    while ep.length < max_steps and not ep.success:
        with torch.inference_mode():
            chunk = engine.step(make_observation(obs))
        record = engine.history[-1]
        ep.steps.append({"ms": float(record["ms"]), "groups_ran": list(record["groups_ran"])})
        drift.add(engine.last_hidden)
        actions = normalizer.unnormalize(chunk.float().cpu().numpy())
        if keep_frames:
            ep.frames.append(np.stack([obs[c] for c in cameras]))
            ep.chunks.append(actions)
        for k in range(exec_horizon):
            last = k == exec_horizon - 1 or ep.length + 1 >= max_steps
            step_obs, _, _, _ = env.step(actions[k], render=last)
            ep.length += 1
            if env.success():
                ep.success = True
                break
            if last:
                break
        obs = step_obs
    ep.drift, ep.drift_layers = drift.rows, drift.names or []
    return ep
