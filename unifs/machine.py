"""The machine a process runs on, as trained.json and eval.json record it.

The same spec, code and demos train bitwise the same weights on one machine, but not always on
another: float sums follow the CPU's kernels (docs/benchmarks.md, "Reproducibility"). So a run
names the CPU (vendor, family, model, stepping), the instruction set torch dispatches to, the
threads and any GPU."""
from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import Any

CPUINFO = Path("/proc/cpuinfo")
CPU_FIELDS = {"model name": "name", "vendor_id": "vendor", "cpu family": "family", "model": "model", "stepping": "stepping"}


def cpu_identity(cpuinfo: str) -> dict[str, str]:
    """The first processor's name, vendor, family, model and stepping from /proc/cpuinfo's text."""
    found: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        if not line.strip():
            break  # the end of the first processor's block
        key, _, value = line.partition(":")
        if key.strip() in CPU_FIELDS:
            found[CPU_FIELDS[key.strip()]] = value.strip()
    return found


def processor() -> str:
    """The platform's processor name, or its architecture where it names none (Linux often does not)."""
    return platform.processor() or platform.machine()


def machine() -> dict[str, Any]:
    import torch  # here, so that processor() costs a caller without torch (the expert bench) nothing

    cpu = cpu_identity(CPUINFO.read_text()) if CPUINFO.is_file() else {"name": processor()}
    return {
        "cpu": cpu,
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "cores": os.cpu_count(),
        "threads": torch.get_num_threads(),
        "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
    }
