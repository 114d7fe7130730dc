"""The order a sweep's jobs start in.

An evaluation starts as soon as its training has finished, ahead of the trainings still waiting: results
come in while a long sweep runs, and a sweep stopped part way keeps every evaluation that its finished
trainings allowed. An evaluation whose training failed never starts. The launchers ask `next()` for a
job whenever they have room, and tell `finished()` each outcome.
"""
from __future__ import annotations

from collections import deque

from unifs.sweep.plan import Job


class Schedule:
    def __init__(self, trains: list[Job], evals: list[Job]):
        self.trains = deque(trains)
        to_train = {j.run_dir.name for j in trains}
        self.ready = deque(j for j in evals if j.needs not in to_train)  # their training is done already
        self.blocked: dict[str, list[Job]] = {}  # training hash -> the evaluations that wait for it
        for j in evals:
            if j.needs in to_train:
                self.blocked.setdefault(j.needs, []).append(j)
        self.skipped: list[Job] = []  # evaluations of a failed training
        self.running = 0

    def next(self) -> Job | None:
        """The next job to start, or None when none can start now (see `idle`)."""
        queue = self.ready or self.trains
        if not queue:
            return None
        self.running += 1
        return queue.popleft()

    def finished(self, job: Job, rc: int) -> None:
        self.running -= 1
        if job.kind != "train":
            return
        released = self.blocked.pop(job.run_dir.name, [])
        (self.ready if rc == 0 else self.skipped).extend(released)

    @property
    def idle(self) -> bool:
        """Nothing left to start and nothing running that could release more: the sweep is over."""
        return self.running == 0 and not self.ready and not self.trains
