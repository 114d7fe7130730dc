"""SwapCubes: a robosuite task that needs memory (after the paper's real-robot "Exchange Boxes").

Two zones on the table (same colour), each with two slots. A red and a green cube start one per
zone, in a random slot; which colour starts in which zone is a fair coin per episode. Success:
each cube rests in the zone the other one started in, and the gripper holds neither.

The expert (unifs.envs.experts) moves the cube of zone 0 into the free slot of zone 1, returns
to a home pose and waits, then moves the *other* cube to zone 0. At that home pose both cubes sit
in zone 1 in two slots whose colour assignment is again a fair coin, the arm is where it started:
what to pick next is decided only by which cube was moved before. docs/tasks.md explains this.
"""
from __future__ import annotations

import numpy as np
from robosuite.models.arenas import TableArena
from robosuite.utils.mjcf_utils import new_geom

from .table_cubes import CUBE_HALF, CubesOnTable

ZONE_Y = (-0.15, 0.15)  # zone centres in the table frame
SLOT_X = (-0.06, 0.06)  # slot offsets inside a zone
ZONE_HALF = (0.11, 0.07)
JITTER = 0.01  # uniform xy jitter of a starting cube around its slot (about the expert's placing error)


class SwapCubes(CubesOnTable):
    """Swap a red and a green cube between two zones."""

    COLOURS = ("red", "green")

    def __init__(self, robots, **kwargs):
        self.start_zone = (0, 1)  # zone index each cube (red, green) started in
        self.start_slot = (0, 0)
        super().__init__(robots, **kwargs)

    def decorate_arena(self, arena: TableArena) -> None:
        top = self.table_full_size[2] / 2 + 0.0005  # table body frame is the table's centre
        for i, y in enumerate(ZONE_Y):
            arena.table_body.append(new_geom(
                name=f"zone{i}", type="box", size=[ZONE_HALF[0], ZONE_HALF[1], 0.0005], pos=[0, y, top],
                group=1, rgba=[0.25, 0.35, 0.75, 1], contype=0, conaffinity=0,
            ))

    def _reset_internal(self):
        super()._reset_internal()
        red_zone = int(self.rng.integers(2))
        self.start_zone = (red_zone, 1 - red_zone)
        self.start_slot = tuple(int(s) for s in self.rng.integers(2, size=2))
        for cube, zone, slot in zip(self.cubes, self.start_zone, self.start_slot):
            self.place_cube(cube, slot_xy(zone, slot) + self.rng.uniform(-JITTER, JITTER, 2))

    # --- task --------------------------------------------------------------------------------
    def zone_of(self, pos: np.ndarray) -> int | None:
        """The zone whose footprint contains `pos` (x, y), or None."""
        for i, y in enumerate(ZONE_Y):
            if abs(pos[0]) <= ZONE_HALF[0] and abs(pos[1] - y) <= ZONE_HALF[1]:
                return i
        return None

    def _check_success(self):
        for i, cube in enumerate(self.cubes):
            pos = self.cube_pos(i)
            if self.zone_of(pos) != 1 - self.start_zone[i] or pos[2] > self.table_offset[2] + CUBE_HALF + 0.01:
                return False
            if self._check_grasp(gripper=self.robots[0].gripper, object_geoms=cube):
                return False
        return True


def slot_xy(zone: int, slot: int) -> np.ndarray:
    """Centre of a slot, in world x, y (the table is centred at the origin)."""
    return np.array([SLOT_X[slot], ZONE_Y[zone]])
