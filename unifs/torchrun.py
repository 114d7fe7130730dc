"""The torchrun command line, and a training run under it started from a process that is not itself
one of its processes (`python -m unifs.run` with `train.processes` > 1). Imports no torch, so that
sweeps build the command cheaply."""
from __future__ import annotations

import os
import subprocess
import sys
from typing import Sequence

from unifs.errors import RunFailed
from unifs.signals import sigterm_interrupts


def under_torchrun() -> bool:
    return "RANK" in os.environ


def torchrun_command(processes: int, module: str, args: Sequence[str], python: str = sys.executable) -> list[str]:
    """`python -m module args` as `processes` torchrun processes; --standalone: a free local port for
    the rendezvous, so parallel jobs on one node do not collide."""
    return [python, "-m", "torch.distributed.run", "--standalone", f"--nproc_per_node={processes}", "-m", module, *args]


def train_in_processes(processes: int, args: Sequence[str]) -> None:
    """`python -m unifs.train ARGS` under torchrun, waited for, the cores split between the processes.
    Ctrl-C or SIGTERM here stops it (each process saves the checkpoint first); its failure is this one's."""
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", str(max(1, (os.cpu_count() or 1) // processes)))
    with sigterm_interrupts():
        proc = subprocess.Popen(torchrun_command(processes, "unifs.train", args), env=env)
        try:
            code = proc.wait()
        except KeyboardInterrupt:
            proc.terminate()  # torchrun passes SIGTERM on to its processes
            proc.wait()
            raise
    if code:
        raise RunFailed(f"the training under torchrun ({processes} processes) exited with status {code}")
