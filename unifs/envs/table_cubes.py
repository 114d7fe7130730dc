"""CubesOnTable: the robosuite scene that ThreeCubes (lift_colors) and SwapCubes (swap) share.

A Panda at robosuite's table (0.8 × 0.8 m, its top 0.8 m high at the world origin), 4 cm cubes set
flat on the top at an x, y position with a random yaw (±45°), and a 0/1 reward from the task's
success test. A subclass names its cubes' colours (`COLOURS`), may add geoms to the arena
(`decorate_arena`) and places the cubes in `_reset_internal`.
"""
from __future__ import annotations

import numpy as np
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv
from robosuite.models.arenas import TableArena
from robosuite.models.objects import BoxObject
from robosuite.models.tasks import ManipulationTask

CUBE_HALF = 0.02
RGBA = {"red": [0.9, 0.1, 0.1, 1], "green": [0.1, 0.8, 0.1, 1], "blue": [0.1, 0.2, 0.9, 1]}


class CubesOnTable(ManipulationEnv):
    """The shared scene; not a task of its own (no `_check_success`)."""

    COLOURS: tuple[str, ...] = ()  # one cube `<colour>_cube` per colour, in this order

    def __init__(self, robots, table_full_size=(0.8, 0.8, 0.05), table_friction=(1.0, 5e-3, 1e-4), **kwargs):
        self.table_full_size = table_full_size
        self.table_friction = table_friction
        self.table_offset = np.array((0, 0, 0.8))
        kwargs.pop("use_object_obs", None)
        kwargs.pop("reward_shaping", None)
        super().__init__(robots=robots, **kwargs)

    def decorate_arena(self, arena: TableArena) -> None:
        """Geoms a task adds to the table (none by default)."""

    def _load_model(self):
        super()._load_model()
        xpos = self.robots[0].robot_model.base_xpos_offset["table"](self.table_full_size[0])
        self.robots[0].robot_model.set_base_xpos(xpos)
        arena = TableArena(table_full_size=self.table_full_size, table_friction=self.table_friction,
                           table_offset=self.table_offset)
        arena.set_origin([0, 0, 0])
        self.decorate_arena(arena)
        self.cubes = [BoxObject(name=f"{c}_cube", size=[CUBE_HALF] * 3, rgba=RGBA[c]) for c in self.COLOURS]
        self.model = ManipulationTask(mujoco_arena=arena, mujoco_robots=[r.robot_model for r in self.robots],
                                      mujoco_objects=self.cubes)

    def _setup_references(self):
        super()._setup_references()
        self.cube_body_ids = [self.sim.model.body_name2id(c.root_body) for c in self.cubes]

    def place_cube(self, cube: BoxObject, xy: np.ndarray) -> None:
        """Set `cube` flat on the table top at world x, y, turned by a yaw drawn from the episode's rng."""
        yaw = self.rng.uniform(-np.pi / 4, np.pi / 4)
        pos = np.array([xy[0], xy[1], self.table_offset[2] + CUBE_HALF])
        quat = np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])  # wxyz
        self.sim.data.set_joint_qpos(cube.joints[0], np.concatenate([pos, quat]))

    def cube_pos(self, i: int) -> np.ndarray:
        return np.array(self.sim.data.body_xpos[self.cube_body_ids[i]])

    def reward(self, action=None):
        return 1.0 if self._check_success() else 0.0
