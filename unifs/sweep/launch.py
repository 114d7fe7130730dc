"""Launchers: run job commands locally (N at a time) or on Slurm through submitit."""
from __future__ import annotations

import os
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Callable

from unifs.config import SpecError
from unifs.sweep.plan import Job


def torchrun(job: Job) -> list[str]:
    """A training with train.gpus > 1 starts under torchrun."""
    if job.kind != "train" or job.gpus <= 1:
        return job.command
    return [job.command[0], "-m", "torch.distributed.run", f"--nproc_per_node={job.gpus}", *job.command[2:]]


def run_logged(command: list[str], log_path, threads: int) -> int:
    log_path.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", str(threads))  # N parallel jobs share the cores
    with open(log_path, "a") as log:
        log.write(f"\n$ {' '.join(command)}\n")
        log.flush()
        return subprocess.run(command, stdout=log, stderr=subprocess.STDOUT, env=env).returncode


class LocalLauncher:
    def __init__(self, jobs: int):
        self.jobs = max(1, jobs)
        self.threads = max(1, (os.cpu_count() or 1) // self.jobs)

    def run(self, jobs: list[Job], report: Callable[[Job, int, float], None]) -> None:
        def one(job: Job) -> None:
            t0 = time.time()
            rc = run_logged(torchrun(job), job.log, self.threads)
            report(job, rc, time.time() - t0)

        with ThreadPoolExecutor(self.jobs) as pool:
            list(pool.map(one, jobs))


def run_in_subprocess(command: list[str], log_path: str) -> int:
    """What a Slurm job executes (must be importable, hence top level)."""
    return run_logged(command, Path(log_path), int(os.environ.get("SLURM_CPUS_PER_TASK", "1")))


class SlurmLauncher:
    """Submits each job as a Slurm job with submitit; waits for all of them."""

    def __init__(self, settings: dict[str, Any], log_dir):
        try:
            import submitit
        except ImportError:
            raise SpecError("--launcher slurm needs submitit: pip install submitit") from None
        self.executor = submitit.AutoExecutor(folder=str(log_dir))
        allowed = {"partition": "slurm_partition", "time_min": "timeout_min", "gpus_per_node": "gpus_per_node",
                   "cpus_per_task": "cpus_per_task", "mem_gb": "mem_gb", "account": "slurm_account"}
        unknown = set(settings) - set(allowed)
        if unknown:
            raise SpecError(f"launcher.slurm: unknown key(s) {sorted(unknown)}; valid: {sorted(allowed)}")
        self.settings = {allowed[k]: v for k, v in settings.items()}

    def run(self, jobs: list[Job], report: Callable[[Job, int, float], None]) -> None:
        submitted = []
        for job in jobs:
            gpus = max(job.gpus, self.settings.get("gpus_per_node", 0)) if job.kind == "train" else self.settings.get("gpus_per_node", 0)
            self.executor.update_parameters(**{**self.settings, "gpus_per_node": gpus}, name=f"unifs-{job.kind}")
            submitted.append((job, time.time(), self.executor.submit(run_in_subprocess, torchrun(job), str(job.log))))
        for job, t0, handle in submitted:
            report(job, handle.result(), time.time() - t0)
