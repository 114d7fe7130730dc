"""One scripted-expert episode, recorded step by step in the unifs/LIBERO HDF5 layout."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .experts import FIXED_GRASP, make_expert
from .task_env import TaskEnv

LOW_DIM = ("ee_pos", "ee_ori", "gripper_states", "joint_states")


@dataclass
class ExpertEpisode:
    seed: int
    success: bool
    steps: int
    actions: np.ndarray  # (T, 7) clean expert labels
    obs: dict[str, np.ndarray] = field(default_factory=dict)  # camera name or low-dim key -> (T, ...)
    states: np.ndarray | None = None  # (T, S) flattened MuJoCo states
    rewards: np.ndarray | None = None


def noisy(action: np.ndarray, rng: np.random.Generator, noise: float) -> np.ndarray:
    """The executed action: Gaussian noise on the translation, clipped to the action range."""
    out = action.copy()
    if noise > 0:
        out[:3] = np.clip(out[:3] + rng.normal(0.0, noise, 3), -1.0, 1.0)
    return out


def expert_episode(env: TaskEnv, seed: int, noise: float = 0.0, record: bool = True,
                   steps_after_success: int = 0, grasp_steps: int = FIXED_GRASP,
                   detour_steps: int = 0) -> ExpertEpisode:
    """Run the task's expert from `reset(seed)` until success (and `steps_after_success` more steps
    of it, recorded too) or the horizon.

    With `record`, every step's observation (rendered) is kept, paired with the clean action
    chosen from it; the final observation after the last action is not rendered. With
    `detour_steps`, the expert first heads for a cube of the scene drawn from the seed (its own one
    third of the time; experts.detour).
    """
    rng = np.random.default_rng([seed, 1])  # action noise, independent of the scene's generator
    obs = env.reset(seed, render=record)
    expert = make_expert(env, grasp_steps, detour_steps, seed)
    keys = list(env.cfg.cameras) + list(LOW_DIM)
    frames: dict[str, list] = {k: [] for k in keys}
    actions, states, rewards = [], [], []
    succeeded, extra = False, 0
    while True:
        if record:
            for k in keys:
                frames[k].append(obs[k])
            states.append(env.sim_state())
        action = expert.act()
        actions.append(action)
        _, reward, done, info = env.step(noisy(action, rng, noise), render=False)
        rewards.append(reward)
        succeeded = succeeded or bool(info["success"])
        at_horizon = done and not info["success"]
        if at_horizon or (succeeded and extra == steps_after_success):
            break
        if succeeded:
            extra += 1
        if record:
            obs = env.observe()
    ep = ExpertEpisode(seed=seed, success=succeeded, steps=len(actions), actions=np.array(actions))
    if record:
        ep.obs = {k: np.stack(v) for k, v in frames.items()}
        ep.states, ep.rewards = np.stack(states), np.array(rewards)
    return ep
