"""The task registry: unifs task id -> robosuite environment, instruction, scripted expert.

The LIBERO suites (unifs.envs.libero_env) have ten tasks each, their instructions and no expert:
they train on LIBERO's own demo files.
"""
from __future__ import annotations

from dataclasses import dataclass

from unifs.errors import SpecError


@dataclass(frozen=True)
class TaskInfo:
    env_name: str  # robosuite environment class
    instruction: str
    expert: str  # name of the expert class in unifs.envs.experts
    memory: bool = False  # the correct action depends on history, not only on the observation
    suite: bool = False  # a LIBERO suite: ten tasks, each with its own instruction; no expert


TASKS: dict[str, TaskInfo] = {
    "lift": TaskInfo("Lift", "lift the red cube", "LiftExpert"),
    "stack": TaskInfo("Stack", "stack the red cube on the green cube", "StackExpert"),
    "swap": TaskInfo("SwapCubes", "swap the red cube and the green cube between the two zones", "SwapExpert",
                     memory=True),
    **{name: TaskInfo("LIBERO", "", "", suite=True)
       for name in ("libero_spatial", "libero_object", "libero_goal", "libero_10")},
}


def task_info(name: str) -> TaskInfo:
    if name not in TASKS:
        raise SpecError(f"task.name={name!r}: unknown task; tasks are: {', '.join(TASKS)}")
    return TASKS[name]
