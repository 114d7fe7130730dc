"""What an evaluation records about where its numbers come from: the code (git commit), the
software (torch and the simulator's versions, from the task's protocol), the device and the machine,
and the schedule's theoretical speedup (FLOPs counted on an untrained copy of the model)."""
from __future__ import annotations

import subprocess
from pathlib import Path

import torch

from unifs.config import Spec
from unifs.device import pick_device
from unifs.envs import Protocol
from unifs.machine import machine

REPO = Path(__file__).resolve().parents[2]


def git_commit() -> str:
    """HEAD, with "+dirty" when tracked files differ from it (the code that ran is not that commit)."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, check=True)
        changed = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
                                 capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return head.stdout.strip() + ("+dirty" if changed.stdout.strip() else "")


def versions(protocol: Protocol) -> dict[str, str]:
    """torch and the simulator (LIBERO's packages too for a LIBERO suite)."""
    return {"torch": torch.__version__, **protocol.versions()}


def group_costs(spec: Spec) -> list[int]:
    """FLOPs of each frequency group for one observation, counted on an untrained copy of the model."""
    from unifs.model import build_policy
    from unifs.model.flops import example_observation, group_flops, unit_flops

    policy = build_policy(spec)
    return group_flops(policy, unit_flops(policy, example_observation(policy, cams=len(spec.task.cameras))))


def provenance(spec: Spec, protocol: Protocol, intervals: list[int]) -> dict:
    """The eval.json fields of this module: `theoretical_speedup` is full-step FLOPs over the mean FLOPs
    per step of one cycle of `intervals`; `group_flops` the FLOPs of each group."""
    from unifs.model.flops import theoretical_speedup

    per_group = group_costs(spec)
    return {"theoretical_speedup": theoretical_speedup(per_group, intervals), "group_flops": per_group,
            "versions": versions(protocol), "git_commit": git_commit(), "device": pick_device(spec.train.device).type,
            "machine": machine()}
