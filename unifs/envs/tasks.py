"""The task registry: unifs task id -> robosuite environment, instruction, scripted expert; a suite's
tasks. Pure data: importing it needs no simulator.

A suite is one task id with several tasks, each with its own instruction, trained as one policy and
evaluated over all of them (docs/tasks.md, "Suites"): the LIBERO suites (ten tasks each, LIBERO's
envs and demo files, no expert) and `lift_colors`, whose three tasks start from one scene
distribution, so that only the instruction tells them apart.
"""
from __future__ import annotations

from dataclasses import dataclass

from unifs.errors import SpecError

from .libero_protocol import SUITE_TASKS


@dataclass(frozen=True)
class SuiteTask:
    name: str  # names per-task results and demo files (LIBERO: the task's name, as in <name>_demo.hdf5)
    instruction: str


@dataclass(frozen=True)
class TaskInfo:
    env_name: str  # robosuite environment class
    instruction: str  # a single task's; a suite's tasks carry their own
    expert: str  # name of the expert script in unifs.envs.experts; "" = none
    memory: bool = False  # the correct action depends on history, not only on the observation
    tasks: tuple[SuiteTask, ...] = ()  # a suite's tasks in order; () = a single task
    libero: bool = False  # a LIBERO suite: LIBERO's envs (one per process) and demo files
    shared_scenes: bool = False  # a suite whose episodes start from one scene distribution whatever the task
    phases: str = ""  # the tracker of its phases for eval.json: "swap", "stack" (unifs.envs.*_progress); "" = none

    @property
    def suite(self) -> bool:
        return bool(self.tasks)


COLORS = ("red", "green", "blue")

TASKS: dict[str, TaskInfo] = {
    "lift": TaskInfo("Lift", "lift the red cube", "LiftExpert"),
    "stack": TaskInfo("Stack", "stack the red cube on the green cube", "StackExpert", phases="stack"),
    "swap": TaskInfo("SwapCubes", "swap the red cube and the green cube between the two zones", "SwapExpert",
                     memory=True, phases="swap"),
    "lift_colors": TaskInfo("ThreeCubes", "", "LiftColorExpert", shared_scenes=True,
                            tasks=tuple(SuiteTask(f"lift_{c}", f"lift the {c} cube") for c in COLORS)),
    **{name: TaskInfo("LIBERO", "", "", libero=True, tasks=tuple(SuiteTask(n, lang) for n, lang in tasks))
       for name, tasks in SUITE_TASKS.items()},
}


def task_info(name: str) -> TaskInfo:
    if name not in TASKS:
        raise SpecError(f"task.name={name!r}: unknown task; tasks are: {', '.join(TASKS)}")
    return TASKS[name]


def suite_tasks(name: str) -> tuple[SuiteTask, ...]:
    """The tasks of task id `name`: a suite's, or the one task itself (named `name`)."""
    info = task_info(name)
    return info.tasks or (SuiteTask(name, info.instruction),)
