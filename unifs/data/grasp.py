"""Grasp points: where each demo's gripper first closes, an auxiliary training target.

In a pick task the end effector's position at the first close command is the picked cube's position.
On a suite whose tasks share one scene (lift_colors) that point is set by the instruction and the image
together, so a policy asked to predict it from every frame (train.grasp_aux_weight) must bind the named
colour to a place in the image, which the action loss alone teaches late or not at all
(docs/benchmarks.md, "lift_colors: why the instruction is ignored").
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unifs.errors import SpecError

GRIPPER = 6  # action dimension of the gripper command: -1 open, +1 close (unifs.envs.experts)
EEF_POS = slice(0, 3)  # proprio's end-effector position (unifs.data.dataset.read_proprio)
EPS = 1e-6


def grasp_point(actions: np.ndarray, proprio: np.ndarray, where: str) -> np.ndarray:
    """(3,) end-effector position at the first step whose gripper command closes."""
    closing = np.flatnonzero(actions[:, GRIPPER] > 0)
    if len(closing) == 0:
        raise SpecError(f"{where}: the gripper never closes, so the demo has no grasp point for "
                        "train.grasp_aux_weight (set it to 0 for tasks without a grasp)", "train.grasp_aux_weight")
    return proprio[closing[0], EEF_POS].astype(np.float64)


@dataclass
class GraspTargets:
    """Grasp points centred on their mean and divided by one scale for all axes, their RMS distance from it:
    one scale keeps an axis along which the points hardly vary (a table's height) from becoming noise."""

    points: np.ndarray  # (trajectories, 3) grasp point of each trajectory, metres
    mean: np.ndarray  # (3,) over the trajectories
    scale: float  # metres
    frames: int = 0  # the target counts at each trajectory's first this many steps only; 0 = at every step

    @classmethod
    def of(cls, dataset, frames: int = 0) -> "GraspTargets":
        """The grasp points of every trajectory of a DemoDataset or DemoFiles, and their statistics."""
        actions = dataset.actions
        points = np.stack([grasp_point(actions[i], dataset.proprio(i, np.arange(dataset.lengths[i])),
                                       f"{getattr(dataset, 'path', 'demo files')}: trajectory {i}")
                           for i in range(len(dataset))])
        mean = points.mean(axis=0)
        return cls(points, mean, float(np.sqrt(((points - mean) ** 2).sum(axis=1).mean())), frames)

    def normalized(self, trajectories: np.ndarray) -> np.ndarray:
        """(len(trajectories), 3) float32: each trajectory's grasp point, centred and scaled."""
        return ((self.points[trajectories] - self.mean) / max(self.scale, EPS)).astype(np.float32)

    def counted(self, steps: np.ndarray) -> np.ndarray:
        """bool, the shape of `steps`: the samples whose grasp target counts (those before `frames`, or all)."""
        return steps < self.frames if self.frames > 0 else np.ones(np.shape(steps), dtype=bool)
