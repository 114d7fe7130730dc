"""The task registry: unifs task id -> robosuite environment, instruction, scripted expert."""
from __future__ import annotations

from dataclasses import dataclass

from unifs.config import SpecError


@dataclass(frozen=True)
class TaskInfo:
    env_name: str  # robosuite environment class
    instruction: str
    expert: str  # name of the expert class in unifs.envs.experts
    memory: bool = False  # the correct action depends on history, not only on the observation


TASKS: dict[str, TaskInfo] = {
    "lift": TaskInfo("Lift", "lift the red cube", "LiftExpert"),
    "stack": TaskInfo("Stack", "stack the red cube on the green cube", "StackExpert"),
    "swap": TaskInfo("SwapCubes", "swap the red cube and the green cube between the two zones", "SwapExpert",
                     memory=True),
}


def task_info(name: str) -> TaskInfo:
    if name not in TASKS:
        raise SpecError(f"task.name={name!r}: unknown task; tasks are: {', '.join(TASKS)}")
    return TASKS[name]
