"""What the bench ran on (card, driver, versions), fp32 without TF32, and peak-memory readings."""
from __future__ import annotations

import platform
import subprocess
import sys
from pathlib import Path

import torch

from unifs.machine import processor

REPO = Path(__file__).resolve().parents[2]


def strict_fp32() -> None:
    """fp32 means fp32: no TF32 in matrix products or convolutions (cuDNN allows it by default)."""
    torch.backends.cuda.matmul.allow_tf32 = False
    torch.backends.cudnn.allow_tf32 = False


def command_output(argv: list[str], cwd: Path | None = None) -> str:
    """stdout of a short command, or a sentence saying why there is none (recorded, not hidden)."""
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=30, cwd=cwd)
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"unknown ({argv[0]}: {err})"
    if done.returncode:
        return f"unknown ({argv[0]} exited {done.returncode}: {done.stderr.strip()[:200]})"
    return done.stdout.strip()


def cuda_facts(device: torch.device) -> dict:
    props = torch.cuda.get_device_properties(device)
    query = ["nvidia-smi", f"--id={device.index or 0}", "--query-gpu=driver_version,clocks.max.sm,power.limit",
             "--format=csv,noheader"]
    return {
        "name": props.name, "capability": f"{props.major}.{props.minor}",
        "multiprocessors": props.multi_processor_count, "memory_gib": round(props.total_memory / 2**30, 1),
        "nvidia_smi": command_output(query), "cuda": torch.version.cuda, "cudnn": torch.backends.cudnn.version(),
    }


def cpu_facts() -> dict:
    return {"name": processor(), "torch_threads": torch.get_num_threads()}


def machine_facts(device: torch.device) -> dict:
    import numpy
    import transformers

    return {
        "device": device.type, **(cuda_facts(device) if device.type == "cuda" else cpu_facts()),
        "torch": torch.__version__, "transformers": transformers.__version__, "numpy": numpy.__version__,
        "python": sys.version.split()[0], "platform": platform.platform(),
        "git_commit": command_output(["git", "rev-parse", "HEAD"], cwd=REPO),
    }


def device_name(facts: dict) -> str:
    return facts["name"] if facts["device"] == "cuda" else f"CPU ({facts['name']})"


def reset_peak_memory(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)
        torch.cuda.empty_cache()
        torch.cuda.reset_peak_memory_stats(device)


def peak_memory_mib(device: torch.device) -> float | None:
    """torch.cuda.max_memory_allocated since the last reset; None on a CPU (no such counter)."""
    if device.type != "cuda":
        return None
    torch.cuda.synchronize(device)
    return torch.cuda.max_memory_allocated(device) / 2**20


def synchronize(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)
