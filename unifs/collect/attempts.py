"""Collection attempts: attempt i runs the expert from episode seed collect.seed + i and keeps its
result in the partial folder; with workers, attempts run in processes of one env each and come
back in order."""
from __future__ import annotations

import multiprocessing
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Callable, Iterator

import h5py

from unifs.atomic import atomic_path, atomic_write_text
from unifs.config import Spec
from unifs.data.layout import write_episode
from unifs.envs import TaskEnv, make_env
from unifs.envs.expert_rollout import expert_episode
from unifs.signals import sigterm_interrupts

from .partial import Partial


def max_attempts(spec: Spec) -> int:
    return spec.collect.max_attempts or 2 * spec.collect.episodes + 10


def run_attempt(env: TaskEnv, spec: Spec, partial: Partial, i: int) -> bool:
    """Run attempt i and store its result in the partial folder; True on success."""
    ep = expert_episode(env, spec.collect.seed + i, spec.collect.noise, steps_after_success=spec.collect.steps_after_success,
                        grasp_steps=spec.collect.grasp_steps, detour_steps=spec.collect.detour_steps)
    if ep.success:
        with atomic_path(partial.demo_file(i)) as tmp, h5py.File(tmp, "w") as f:
            write_episode(f.create_group("demo"), ep, spec.task.cameras)
    else:
        atomic_write_text(partial.fail_file(i), f"no success within {ep.steps} steps\n")
    return ep.success


# --- worker processes (one env each) ----------------------------------------------------------
_WORKER: dict = {}


def _init_worker(spec: Spec, partial: Partial, suite_task: int) -> None:
    _WORKER.update(env=make_env(spec.task, suite_task), spec=spec, partial=partial)


def _worker_attempt(i: int) -> bool:
    return run_attempt(_WORKER["env"], _WORKER["spec"], _WORKER["partial"], i)


def ordered_results(known: dict[int, bool], run: Callable[[int], bool], limit: int, workers: int,
                    spec: Spec, partial: Partial, suite_task: int = 0) -> Iterator[tuple[int, bool]]:
    """(i, success) for i = 0, 1, ... < limit in order; finished attempts are not rerun (workers play
    suite task `suite_task`)."""
    if workers <= 1:
        for i in range(limit):
            yield i, known[i] if i in known else run(i)
        return
    ctx = multiprocessing.get_context("spawn")  # no GL or MuJoCo state inherited by the workers
    # SIGTERM as KeyboardInterrupt reaches the `finally`: killed by the default handler, this process
    # would leave its workers waiting for work, orphaned, each with its env
    with sigterm_interrupts():
        pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker,
                                   initargs=(spec, partial, suite_task))
        futures: dict[int, Future] = {}
        submitted = 0
        try:
            for i in range(limit):
                while submitted < min(limit, i + 2 * workers):  # keep every worker busy, look ahead a little
                    if submitted not in known:
                        futures[submitted] = pool.submit(_worker_attempt, submitted)
                    submitted += 1
                yield i, known[i] if i in known else futures.pop(i).result()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
