"""How a task is evaluated: which suite task, seed and initial state episode i plays, in which process,
for how many steps, and what eval.json records about it. The evaluation runner has one path for
single tasks and suites; everything that differs between them is here.

    protocol = protocol_of(spec.task)
    slots = protocol.episodes(spec.eval.episodes, spec.eval.seed)   # EpisodeSlot per episode
    shards = protocol.shards(slots, spec.eval.workers)               # the episodes of each process

Episode i uses seed eval.seed + i for every spec (rows of a sweep are paired comparisons) and plays
suite task i % n_tasks: a robosuite suite's tasks get the same number of episodes (to within one),
and the same seeds for every row. A LIBERO suite adds its fixed initial state (i // 10) % 50,
10 uncounted no-op steps (run by its env's reset) and one fresh process per task
(unifs.envs.libero_protocol). A single task is a suite of one.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata

from unifs.config.task_schema import TaskConfig

from .libero_protocol import WAIT_STEPS, episode_slot, protocol_summary
from .tasks import SuiteTask, suite_tasks, task_info


@dataclass(frozen=True)
class EpisodeSlot:
    index: int  # the episode's number in the evaluation
    seed: int  # eval.seed + index
    task: int  # the suite task it plays (0 for a single task)
    init_state: int | None = None  # LIBERO's fixed initial state; None: the seed decides the scene
    instruction: str | None = None  # what the policy is told instead of the task's own (the instruction check)


@dataclass(frozen=True)
class Protocol:
    name: str  # task.name
    tasks: tuple[SuiteTask, ...]  # a single task: one, named task.name
    horizon: int  # task.horizon: env steps of an episode unless eval.max_steps is set
    libero: bool = False
    shared_scenes: bool = False
    phases: str = ""  # TaskInfo.phases: which phases eval.json reports ("" = none)

    @property
    def wait_steps(self) -> int:
        """Uncounted no-op steps before an episode's first step (LIBERO's; done by the env's reset)."""
        return WAIT_STEPS if self.libero else 0

    @property
    def process_per_task(self) -> bool:
        """Every task's episodes run in a fresh process (one LIBERO env per process)."""
        return self.libero

    @property
    def chance_level(self) -> float | None:
        """Success of a policy that does a random one of the suite's tasks, where the scene does not
        tell them apart (1 / n_tasks); None where it does."""
        return 1 / len(self.tasks) if self.shared_scenes else None

    def episode(self, i: int, base_seed: int) -> EpisodeSlot:
        if i < 0:
            raise ValueError(f"episode index must be >= 0, got {i}")
        if self.libero:
            return EpisodeSlot(i, base_seed + i, *episode_slot(i))
        return EpisodeSlot(i, base_seed + i, i % len(self.tasks))

    def episodes(self, count: int, base_seed: int) -> list[EpisodeSlot]:
        return [self.episode(i, base_seed) for i in range(count)]

    def shards(self, slots: list[EpisodeSlot], workers: int) -> list[list[EpisodeSlot]]:
        """The episodes of each process: per task for LIBERO (in task order), else round-robin over
        up to `workers` processes (an episode is a function of its slot, so the split changes nothing)."""
        if self.process_per_task:
            return [[s for s in slots if s.task == k] for k in sorted({s.task for s in slots})]
        n = max(1, min(workers, len(slots)))
        return [slots[w::n] for w in range(n)]

    def max_steps(self, eval_max_steps: int) -> int:
        return eval_max_steps or self.horizon

    def versions(self) -> dict[str, str]:
        """The simulator's versions: results move with it (LIBERO's pinned too, SPEC section 9)."""
        from . import gl  # noqa: F401  (MUJOCO_GL before robosuite)
        import mujoco
        import robosuite

        found = {"robosuite": robosuite.__version__, "mujoco": mujoco.__version__}
        if self.libero:
            found.update({name: metadata.version(name) for name in ("rpent-libero", "bddl")})
        return found

    def summary(self) -> dict:
        """What eval.json records of the protocol."""
        out = {"tasks": [t.name for t in self.tasks],
               "episode_slot": f"task = i % {len(self.tasks)}, seed = eval.seed + i", "wait_steps": self.wait_steps}
        if self.libero:
            out.update(protocol_summary())
        if self.chance_level is not None:
            out["chance_level"] = self.chance_level
        return out


def protocol_of(cfg: TaskConfig) -> Protocol:
    info = task_info(cfg.name)
    return Protocol(cfg.name, suite_tasks(cfg.name), cfg.horizon, libero=info.libero, shared_scenes=info.shared_scenes,
                    phases=info.phases)
