"""Pick the MuJoCo OpenGL backend before mujoco or robosuite is imported.

`MUJOCO_GL` is left alone when the user set it. Otherwise: `egl` when an NVIDIA GPU is visible
(/dev/nvidia0 ...), else `osmesa` (software, needs Debian's libosmesa6). `PYOPENGL_PLATFORM`
follows unless set. robosuite reads MUJOCO_GL at import time, so this module must run first:
`unifs.envs` imports it before anything else.
"""
from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path


def has_nvidia_gpu() -> bool:
    return any(Path("/dev").glob("nvidia[0-9]*"))


def choose_gl() -> str:
    """Set (if unset) and return the MuJoCo GL backend."""
    if "MUJOCO_GL" not in os.environ:
        if "mujoco" in sys.modules or "robosuite" in sys.modules:
            warnings.warn("unifs.envs.gl imported after mujoco/robosuite: MUJOCO_GL comes too late", stacklevel=2)
        os.environ["MUJOCO_GL"] = "egl" if has_nvidia_gpu() else "osmesa"
    backend = os.environ["MUJOCO_GL"]
    if backend in ("egl", "osmesa"):
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    return backend


BACKEND = choose_gl()
