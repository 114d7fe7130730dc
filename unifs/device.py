"""The torch device of `train.device` (auto | cpu | cuda): the one choice that training,
evaluation and the latency bench all make."""
from __future__ import annotations

import torch

from unifs.errors import SpecError


def pick_device(name: str) -> torch.device:
    """`auto` is CUDA when a CUDA device is available, else the CPU; `cuda` without one is refused."""
    if name == "auto":
        name = "cuda" if torch.cuda.is_available() else "cpu"
    if name == "cuda" and not torch.cuda.is_available():
        raise SpecError("train.device=cuda but no CUDA device is available; set train.device=cpu or auto",
                        "train.device")
    return torch.device(name)
