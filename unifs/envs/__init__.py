"""Simulated tasks: robosuite Lift, Stack, the memory task SwapCubes and the language suite
lift_colors (ThreeCubes), with scripted experts; the LIBERO suites (libero_env, with the LIBERO
extra) behind the same interface; a suite's evaluation protocol (protocol).

    env = make_env(spec.task); obs = env.reset(seed=0); obs, r, done, info = env.step(a, render=False)
    env = make_env(spec.task, suite_task=2)          # task 2 of a suite (lift_colors, libero_*)
    protocol_of(spec.task).episode(i, spec.eval.seed)   # episode i -> suite task, seed, initial state

Never imports unifs.model, unifs.data or unifs.collect. `gl` comes first: it picks MUJOCO_GL before
mujoco is imported. The registry (`tasks`: task names, suites, instructions) and the protocol need
no simulator: robosuite is imported with the first env or expert used from here, so that reading a
suite's demo files (training on a machine without robosuite) never imports it.
"""
from __future__ import annotations

import importlib

from .gl import BACKEND as GL_BACKEND  # noqa: I001  (must precede robosuite)
from .tasks import TASKS, SuiteTask, TaskInfo, suite_tasks, task_info
from .protocol import EpisodeSlot, Protocol, protocol_of

LAZY = {"TaskEnv": "task_env", "make_proprio": "task_env", "make_env": "factory", "make_expert": "experts",
        "ExpertEpisode": "expert_rollout", "expert_episode": "expert_rollout"}

__all__ = ["GL_BACKEND", "TASKS", "EpisodeSlot", "Protocol", "SuiteTask", "TaskInfo", "protocol_of", "suite_tasks",
           "task_info", *LAZY]


def __getattr__(name: str):
    """The simulator's part of the package, imported on first use."""
    if name in LAZY:
        return getattr(importlib.import_module(f".{LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
