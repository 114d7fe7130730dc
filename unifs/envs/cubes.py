"""ThreeCubes: a red, a green and a blue cube on the table; the task `lift_colors` lifts one of them.

The scene does not depend on the task: three slots in a row across the table (y = -0.15, 0, +0.15 m),
the colours in a uniformly random order over the slots, each cube jittered by up to ±2 cm in x and
y and turned by up to ±45° about the vertical. Neighbouring cubes stay at least 11 cm apart
(centre to centre), so the open fingers (about 5.5 cm from the grasped cube's centre along the row)
never touch one. Which cube to lift is decided only by the instruction: "lift the red cube",
"lift the green cube", "lift the blue cube" (unifs.envs.tasks). A cube counts as lifted when its
centre is more than 4 cm above the table top (2 cm off the table), robosuite Lift's test.
"""
from __future__ import annotations

import numpy as np

from .table_cubes import CubesOnTable

SLOT_Y = (-0.15, 0.0, 0.15)  # slot centres across the table (world y)
JITTER = 0.02  # uniform x, y jitter of a cube around its slot
LIFTED = 0.04  # centre height above the table top that counts as lifted (robosuite Lift's)


class ThreeCubes(CubesOnTable):
    """Lift the target cube (`select_task(k)`: 0 red, 1 green, 2 blue) of three."""

    COLOURS = ("red", "green", "blue")

    def __init__(self, robots, **kwargs):
        self.target = 0
        self.slots = (0, 1, 2)  # the slot of each cube (red, green, blue) in this episode
        super().__init__(robots, **kwargs)

    def _reset_internal(self):
        super()._reset_internal()
        self.slots = tuple(int(s) for s in self.rng.permutation(len(self.cubes)))
        for cube, slot in zip(self.cubes, self.slots):
            self.place_cube(cube, np.array([0.0, SLOT_Y[slot]]) + self.rng.uniform(-JITTER, JITTER, 2))

    # --- task --------------------------------------------------------------------------------
    def select_task(self, k: int) -> None:
        """Lift cube k from the next step on (the scene is the same for every k)."""
        if not 0 <= k < len(self.cubes):
            raise ValueError(f"ThreeCubes has tasks 0 to {len(self.cubes) - 1}, not {k}")
        self.target = k

    def lifted(self, i: int) -> bool:
        return bool(self.cube_pos(i)[2] > self.table_offset[2] + LIFTED)

    def achieved_task(self) -> int | None:
        """The task whose cube is lifted now (the first, if several), or None."""
        return next((i for i in range(len(self.cubes)) if self.lifted(i)), None)

    def _check_success(self):
        return self.lifted(self.target)
