"""DemoFiles: several demo files as one dataset, one task (one instruction) per file.

Trajectories are numbered file by file (file 0's demos first); each keeps its file's instruction
(`task_of(i)` indexes `instructions`), so a temporal batch, which samples within one trajectory,
always has one instruction per trajectory. The interface is DemoDataset's: lengths, images,
proprio, chunks, instructions, task_of.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from unifs.errors import SpecError

from .dataset import DemoDataset


class DemoFiles:
    def __init__(self, datasets: list[DemoDataset]):
        if not datasets:
            raise ValueError("DemoFiles needs at least one demo file")
        shapes = {tuple(ds.image_shape) for ds in datasets}
        if len(shapes) > 1:
            found = ", ".join(f"{ds.path} {tuple(ds.image_shape)}" for ds in datasets)
            raise SpecError(f"demo files with different image shapes cannot train one policy: {found}")
        self.datasets = datasets
        self.index = [(f, j) for f, ds in enumerate(datasets) for j in range(len(ds))]
        self.lengths = [datasets[f].lengths[j] for f, j in self.index]
        self.file_of = np.array([f for f, _ in self.index], dtype=np.int64)
        self.image_shape = datasets[0].image_shape
        self.paths = [ds.path for ds in datasets]

    def __len__(self) -> int:
        return len(self.index)

    @property
    def instructions(self) -> list[str]:
        """The instruction of each file, in file order (the same text may appear twice)."""
        return [ds.instruction for ds in self.datasets]

    def task_of(self, i: int) -> int:
        return int(self.file_of[i])

    def demos_per_file(self) -> list[int]:
        return [len(ds) for ds in self.datasets]

    def images(self, i: int, steps: np.ndarray) -> np.ndarray:
        f, j = self.index[i]
        return self.datasets[f].images(j, steps)

    def proprio(self, i: int, steps: np.ndarray) -> np.ndarray:
        f, j = self.index[i]
        return self.datasets[f].proprio(j, steps)

    def chunks(self, i: int, steps: np.ndarray, size: int) -> np.ndarray:
        f, j = self.index[i]
        return self.datasets[f].chunks(j, steps, size)

    @property
    def actions(self) -> list[np.ndarray]:
        return [a for ds in self.datasets for a in ds.actions]

    def close(self) -> None:
        for ds in self.datasets:
            ds.close()


def open_files(paths: list[str | Path], cameras: list[str], num_demos: int, cache_images_mb: float) -> DemoFiles:
    """The files as one dataset; their images cached when all of them together fit in `cache_images_mb`."""
    datasets = [DemoDataset(p, cameras, num_demos) for p in paths]
    if cache_images_mb > 0 and sum(ds.image_bytes() for ds in datasets) <= cache_images_mb * 2**20:
        for ds in datasets:
            ds.cache_images()
    return DemoFiles(datasets)
