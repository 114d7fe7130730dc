"""The LIBERO evaluation protocol (docs/method.md §9, as OpenVLA and VLA-Adapter run it).

Each suite has 10 tasks x 50 fixed initial states. Evaluation episode i runs task i % 10 from its
initial state i // 10: 500 episodes cover every (task, initial state) pair once, and the first
10 k episodes give every task the same k initial states (eval.episodes=50 -> 5 per task);
past 500 the pairs repeat (with other seeds: LIBERO places its fixtures anew at every reset).
Each episode starts with 10 no-op steps (objects settle; not counted in the step budget), and
the camera images are turned 180 degrees from MuJoCo's render. Max steps per suite are
task.horizon in experiments/task/libero_*.yaml: 220 / 280 / 300 / 520.

Needs no simulator: the evaluation runner groups episodes by task with it.
"""
from __future__ import annotations

import numpy as np

TASKS_PER_SUITE = 10
INIT_STATES_PER_TASK = 50
WAIT_STEPS = 10
NOOP_ACTION = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0])  # no motion, gripper open


def episode_slot(index: int) -> tuple[int, int]:
    """(task within the suite, initial state) of evaluation episode `index`."""
    if index < 0:
        raise ValueError(f"episode index must be >= 0, got {index}")
    task, init_state = index % TASKS_PER_SUITE, (index // TASKS_PER_SUITE) % INIT_STATES_PER_TASK
    return task, init_state


def episodes_by_task(indices: list[int]) -> dict[int, list[int]]:
    """Episode indices grouped by suite task, in task order (one env, so one process, per group)."""
    groups: dict[int, list[int]] = {}
    for i in indices:
        groups.setdefault(episode_slot(i)[0], []).append(i)
    return dict(sorted(groups.items()))


def turn_180(image: np.ndarray) -> np.ndarray:
    """A MuJoCo render (rows bottom-up) turned 180 degrees, as the LIBERO protocol feeds the policy."""
    return np.ascontiguousarray(image[::-1, ::-1])


def protocol_summary() -> dict:
    """What eval.json records of the protocol."""
    return {"tasks_per_suite": TASKS_PER_SUITE, "init_states_per_task": INIT_STATES_PER_TASK,
            "episode_slot": "task = i % 10, init_state = (i // 10) % 50", "wait_steps": WAIT_STEPS,
            "wait_action": NOOP_ACTION.tolist(), "image_turn_degrees": 180}
