"""Launchers: run job commands locally (N at a time) or on Slurm through submitit.

    launcher:
      kind: slurm                  # or local (default); --launcher on the command line wins
      jobs: 2                      # local: jobs at once
      slurm: {partition: gpu, time_min: 240, gpus_per_node: 1, cpus_per_task: 8, mem_gb: 32, account: lab}

`launcher.slurm.cluster: local` runs the same submitit jobs as processes on this machine (submitit's
LocalExecutor, all at once): the Slurm path of a sweep file, tried without a cluster.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Callable

from unifs.errors import SpecError
from unifs.signals import sigterm_interrupts
from unifs.sweep.plan import Job
from unifs.sweep.schedule import Schedule
from unifs.torchrun import torchrun_command

Report = Callable[[Job, int, float], None]
LAUNCHER_KEYS = {"kind", "jobs", "slurm"}
KINDS = ("local", "slurm")
# launcher.slurm key -> (submitit AutoExecutor parameter, accepted types, what the user reads)
SLURM_KEYS = {
    "partition": ("slurm_partition", (str,), "a partition name"),
    "time_min": ("timeout_min", (int,), "minutes (an integer)"),
    "gpus_per_node": ("gpus_per_node", (int,), "an integer"),
    "cpus_per_task": ("cpus_per_task", (int,), "an integer"),
    "mem_gb": ("mem_gb", (int, float), "a number of GB"),
    "account": ("slurm_account", (str,), "an account name"),
}
CLUSTERS = ("slurm", "local")  # submitit's "debug" executor is left out: it opens pdb when a job fails
POLL_S = 1.0  # how often finished jobs are looked for (submitit throttles its own sacct calls)
NOT_FINISHED = 1  # the exit status reported for a job that submitit could not submit or finish


def torchrun(job: Job) -> list[str]:
    """A training with train.processes > 1 starts under torchrun."""
    if job.kind != "train" or job.processes <= 1:
        return job.command
    python, _, module, *args = job.command  # [python, -m, unifs.train, ...]
    return torchrun_command(job.processes, module, args, python)


def run_logged(command: list[str], log_path: Path, threads: int, cwd: str | None = None,
               started: Callable[[subprocess.Popen], None] = lambda proc: None) -> int:
    log_path.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", str(threads))  # N parallel jobs share the cores
    with open(log_path, "a") as log:
        log.write(f"\n$ {' '.join(command)}\n")
        log.flush()
        with subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=cwd) as proc:
            started(proc)
            return proc.wait()


class LocalLauncher:
    """N jobs at once. Interrupted (Ctrl-C, or SIGTERM to the sweep), it sends SIGTERM to the running
    jobs, so that a training saves its checkpoint, waits for them and starts no other job."""

    def __init__(self, jobs: int):
        self.jobs = max(1, jobs)
        self.parallel = self.jobs  # jobs at once, for the ETA
        self.threads = max(1, (os.cpu_count() or 1) // self.jobs)
        self.running: set[subprocess.Popen] = set()
        self.lock = threading.Lock()
        self.changed = threading.Condition()  # a job finished, or the sweep is stopping
        self.stopping = False

    def run(self, schedule: Schedule, report: Report) -> None:
        pool = ThreadPoolExecutor(self.jobs)
        try:
            with sigterm_interrupts():
                for worker in [pool.submit(self.work, schedule, report) for _ in range(self.jobs)]:
                    worker.result()
        except KeyboardInterrupt:
            self.stop_running()
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)

    def work(self, schedule: Schedule, report: Report) -> None:
        """One of the N slots: runs jobs until the schedule is over or the sweep is stopped."""
        while (job := self.take(schedule)) is not None:
            t0 = time.time()
            threads = max(1, self.threads // job.processes)  # a torchrun job's processes share its cores
            try:
                rc = run_logged(torchrun(job), job.log, threads, started=self.track)
            except BaseException:  # e.g. the command cannot start: no slot starts another job
                self.stop_running()
                raise
            with self.changed:  # one slot at a time updates the schedule and the progress report
                schedule.finished(job, rc)
                report(job, rc, time.time() - t0)
                self.changed.notify_all()

    def take(self, schedule: Schedule) -> Job | None:
        """The next job, waiting while only a running training could release one; None: stop this slot."""
        with self.changed:
            while not self.stopping:
                job = schedule.next()
                if job is not None or schedule.idle:
                    return job
                self.changed.wait()
            return None

    def track(self, proc: subprocess.Popen) -> None:
        with self.lock:
            self.running = {p for p in self.running if p.poll() is None}  # forget finished jobs
            self.running.add(proc)
            if self.stopping:  # started while the sweep was being stopped
                proc.terminate()

    def stop_running(self) -> None:
        with self.lock:
            self.stopping = True
            for proc in self.running:
                if proc.poll() is None:
                    proc.terminate()
        with self.changed:
            self.changed.notify_all()


def run_in_subprocess(command: list[str], log_path: str, cwd: str) -> int:
    """What a Slurm job executes (must be importable, hence top level): the command, logged.
    Interrupted (submitit's cancel of a local job sends SIGINT to this process alone), it passes
    SIGTERM on to the command, which would otherwise be left running."""
    running: list[subprocess.Popen] = []
    try:
        return run_logged(command, Path(log_path), int(os.environ.get("SLURM_CPUS_PER_TASK", "1")), cwd,
                          started=running.append)
    except KeyboardInterrupt:
        for proc in running:
            if proc.poll() is None:
                proc.terminate()
        raise


def import_submitit():
    try:
        import submitit
    except ImportError:
        raise SpecError("--launcher slurm needs submitit: pip install -e '.[slurm]'") from None
    return submitit


def slurm_parameters(settings: Any) -> dict[str, Any]:
    """launcher.slurm of a sweep file as submitit parameters (the `cluster` key is not one)."""
    if not isinstance(settings, dict):
        raise SpecError(f"launcher.slurm: expected a mapping of {sorted(SLURM_KEYS)}, got {settings!r}")
    unknown = set(settings) - set(SLURM_KEYS) - {"cluster"}
    if unknown:
        raise SpecError(f"launcher.slurm: unknown key(s) {sorted(unknown)}; valid: {sorted(SLURM_KEYS) + ['cluster']}")
    params = {}
    for key, value in settings.items():
        if key == "cluster":
            continue
        name, types, expected = SLURM_KEYS[key]
        if isinstance(value, bool) or not isinstance(value, types):
            raise SpecError(f"launcher.slurm.{key}: expected {expected}, got {value!r}")
        params[name] = value
    return params


def job_parameters(launcher: dict[str, Any], job: Job) -> dict[str, Any]:
    """One job's submitit parameters: the sweep file's, its name, and a GPU per torchrun process."""
    params = {**launcher, "name": f"unifs-{job.kind}-{job.run_dir.name}"}
    if job.kind == "train" and job.processes > 1:
        params["gpus_per_node"] = max(job.processes, launcher.get("gpus_per_node", 0))
    return params


def make_executor(folder: Path, cluster: str = "slurm"):
    """submitit's executor: sbatch on a Slurm cluster, or cluster="local" for local processes."""
    submitit = import_submitit()
    if cluster not in CLUSTERS:
        raise SpecError(f"launcher.slurm.cluster: {cluster!r} is not one of {list(CLUSTERS)}")
    if cluster == "slurm" and shutil.which("srun") is None:
        raise SpecError("--launcher slurm: no srun on PATH, this is not a Slurm machine "
                        "(launcher.slurm.cluster: local runs the submitit jobs here)")
    return submitit.AutoExecutor(folder=str(folder), cluster=cluster)


class SlurmLauncher:
    """Submits each job as a Slurm job with submitit as soon as the schedule lets it start (an evaluation
    when its training has finished), and reports each job as it finishes."""

    parallel = 0  # every job is submitted at once (the ETA assumes the cluster runs them together)

    def __init__(self, settings: dict[str, Any], log_dir: Path):
        self.submitit = import_submitit()
        self.parameters = slurm_parameters(settings)
        self.cluster = settings.get("cluster", "slurm")
        self.folder = Path(log_dir).resolve()
        make_executor(self.folder, self.cluster)  # a missing srun or a bad cluster fails before any job

    def submit(self, job: Job):
        """One job, on a fresh executor: update_parameters accumulates, a job must not inherit another's GPUs."""
        executor = make_executor(self.folder, self.cluster)
        executor.update_parameters(**job_parameters(self.parameters, job))
        return executor.submit(run_in_subprocess, torchrun(job), str(job.log.resolve()), os.getcwd())

    def run(self, schedule: Schedule, report: Report) -> None:
        submitted: dict[str, tuple[Job, float, Any]] = {}
        try:
            self.submit_ready(schedule, submitted, report)
            while submitted:
                done = [job_id for job_id, (_, _, handle) in submitted.items() if handle.done()]
                if not done:
                    time.sleep(POLL_S)
                for job_id in done:
                    job, t0, handle = submitted.pop(job_id)
                    self.finish(job, self.outcome(job, handle), t0, schedule, report)
                self.submit_ready(schedule, submitted, report)
        except KeyboardInterrupt:  # Ctrl-C stops the sweep's jobs, as it does locally; a rerun resumes them
            for _, _, handle in submitted.values():
                if not handle.done():
                    handle.cancel(check=False)
            raise

    def submit_ready(self, schedule: Schedule, submitted: dict, report: Report) -> None:
        """Every job the schedule can start now (a cluster runs them together)."""
        while (job := schedule.next()) is not None:
            self.submit_or_report(job, submitted, schedule, report)

    @staticmethod
    def finish(job: Job, rc: int, t0: float, schedule: Schedule, report: Report) -> None:
        schedule.finished(job, rc)
        report(job, rc, time.time() - t0)

    def submit_or_report(self, job: Job, submitted: dict, schedule: Schedule, report: Report) -> None:
        errors = self.submitit.core.utils
        t0 = time.time()
        try:
            handle = self.submit(job)
        except (errors.FailedJobError, errors.FailedSubmissionError) as err:  # e.g. sbatch refused it
            self.finish(job, not_finished(job, f"submission failed: {err}"), t0, schedule, report)
            return
        submitted[handle.job_id] = (job, t0, handle)

    def outcome(self, job: Job, handle) -> int:
        """The command's exit status, or NOT_FINISHED when the job died, timed out or was cancelled."""
        try:
            return handle.result()
        except self.submitit.core.utils.UncompletedJobError as err:
            return not_finished(job, f"submitit job {handle.job_id} did not finish (submitit logs: "
                                     f"{handle.paths.stdout}, {handle.paths.stderr}):\n{err}")


def not_finished(job: Job, why: str) -> int:
    """Say why in the job's log (what the failure report points to) and on stderr."""
    job.log.parent.mkdir(parents=True, exist_ok=True)
    with open(job.log, "a") as log:
        log.write(f"\n[unifs.sweep] {why}\n")
    print(f"{job.kind} {job.name}: {why.splitlines()[0]}", file=sys.stderr, flush=True)
    return NOT_FINISHED


def launcher_of(settings: Any, kind: str | None, jobs: int | None, out_dir: Path):
    """The launcher a sweep file's `launcher:` section and the command line ask for."""
    if not isinstance(settings, dict):
        raise SpecError(f"launcher: expected a mapping of {sorted(LAUNCHER_KEYS)}, got {settings!r}")
    unknown = set(settings) - LAUNCHER_KEYS
    if unknown:
        raise SpecError(f"launcher: unknown key(s) {sorted(unknown)}; valid: {sorted(LAUNCHER_KEYS)}")
    kind = kind or settings.get("kind", "local")
    if kind not in KINDS:
        raise SpecError(f"launcher.kind: {kind!r} is not one of {list(KINDS)}")
    if kind == "slurm":
        return SlurmLauncher(settings.get("slurm") or {}, out_dir / "slurm")
    jobs = jobs or settings.get("jobs", 1)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise SpecError(f"launcher.jobs: expected a positive integer, got {jobs!r}")
    return LocalLauncher(jobs)
