"""DemoDataset: a demo HDF5 file read by index, images lazily (or cached when small).

Actions and proprio of every demo are small and held in memory; images are read from the file
per request (h5py opened once per process), unless all of them fit in `cache_images_mb`.
"""
from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np

from unifs.errors import SpecError

from .layout import PROPRIO_KEYS, UPRIGHT, check_demo, demo_names, instruction_of, obs_key, open_demo_file


class DemoDataset:
    def __init__(self, path: str | Path, cameras: list[str], num_demos: int = 0, cache_images_mb: float = 0):
        self.path = Path(path)
        self.cameras = list(cameras)
        self.image_keys = [obs_key(c) for c in self.cameras]
        with open_demo_file(self.path) as f:
            names = demo_names(f["data"])
            if num_demos > len(names):
                raise SpecError(f"data.num_demos={num_demos}: {self.path} has only {len(names)} demos")
            self.names = names[:num_demos] if num_demos > 0 else names
            self.lengths = [check_demo(f, n, self.image_keys, str(self.path)) for n in self.names]
            self.instruction = instruction_of(f, str(self.path))
            self.upright = attr_str(f["data"], "macros_image_convention") == UPRIGHT
            self.env_name = str(f["data"].attrs.get("env_name", ""))
            self.actions = [f["data"][n]["actions"][()].astype(np.float32) for n in self.names]
            self.proprios = [read_proprio(f["data"][n]["obs"]) for n in self.names]
            first = f["data"][self.names[0]]["obs"]
            self.image_shape = first[self.image_keys[0]].shape[1:] if self.image_keys else (0, 0, 3)
        self._file: h5py.File | None = None
        self._pid = -1
        self._cache: list[np.ndarray] | None = None
        if cache_images_mb > 0 and self.image_bytes() <= cache_images_mb * 2**20:
            self.cache_images()

    def cache_images(self) -> None:
        """Read every image into memory once (later reads come from there)."""
        if self._cache is None:
            self._cache = [self._read_all_images(i) for i in range(len(self))]

    def __len__(self) -> int:
        return len(self.names)

    @property
    def instructions(self) -> list[str]:
        """The instruction of each task (one file: one task)."""
        return [self.instruction]

    def task_of(self, i: int) -> int:
        """The task of trajectory i: its index in `instructions`."""
        return 0

    def image_bytes(self) -> int:
        return sum(self.lengths) * len(self.image_keys) * int(np.prod(self.image_shape))

    def file(self) -> h5py.File:
        if self._file is None or self._pid != os.getpid():  # h5py handles do not survive fork
            self._file = h5py.File(self.path, "r")
            self._pid = os.getpid()
        return self._file

    def _read_all_images(self, i: int) -> np.ndarray:
        return self.images(i, np.arange(self.lengths[i]))

    def images(self, i: int, steps: np.ndarray) -> np.ndarray:
        """(len(steps), n_cams, H, W, 3) uint8 as the policy sees them (upright; LIBERO's turned 180
        degrees, as unifs.envs.libero_env renders); steps may repeat and be in any order."""
        steps = np.asarray(steps)
        if self._cache is not None:
            return self._cache[i][steps]
        unique, inverse = np.unique(steps, return_inverse=True)  # h5py wants increasing, distinct indices
        obs = self.file()["data"][self.names[i]]["obs"]
        views = [obs[k][unique] for k in self.image_keys]
        out = np.stack(views, axis=1)[inverse]
        return out if self.upright else np.ascontiguousarray(out[:, :, ::-1, ::-1])  # the LIBERO protocol's turn

    def proprio(self, i: int, steps: np.ndarray) -> np.ndarray:
        return self.proprios[i][np.asarray(steps)]

    def chunks(self, i: int, steps: np.ndarray, size: int) -> np.ndarray:
        """(len(steps), size, 7): the next `size` actions from each step, clamped at the episode end."""
        idx = np.minimum(np.asarray(steps)[:, None] + np.arange(size)[None, :], self.lengths[i] - 1)
        return self.actions[i][idx]

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_file"] = None
        return state


def attr_str(group: h5py.Group, key: str) -> str:
    value = group.attrs.get(key, "")
    return value.decode() if isinstance(value, bytes) else str(value)


def read_proprio(obs: h5py.Group) -> np.ndarray:
    """eef pos (3), eef axis-angle (3), gripper qpos (2) as float32, like TaskEnv's proprio."""
    return np.concatenate([obs[k][()] for k in PROPRIO_KEYS], axis=1).astype(np.float32)


def all_actions(dataset: DemoDataset) -> np.ndarray:
    return np.concatenate(dataset.actions, axis=0)
