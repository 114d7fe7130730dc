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
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv
from robosuite.models.arenas import TableArena
from robosuite.models.objects import BoxObject
from robosuite.models.tasks import ManipulationTask

CUBE_HALF = 0.02
SLOT_Y = (-0.15, 0.0, 0.15)  # slot centres across the table (world y)
JITTER = 0.02  # uniform x, y jitter of a cube around its slot
LIFTED = 0.04  # centre height above the table top that counts as lifted (robosuite Lift's)
RGBA = {"red": [0.9, 0.1, 0.1, 1], "green": [0.1, 0.8, 0.1, 1], "blue": [0.1, 0.2, 0.9, 1]}


class ThreeCubes(ManipulationEnv):
    """Lift the target cube (`select_task(k)`: 0 red, 1 green, 2 blue) of three."""

    def __init__(self, robots, table_full_size=(0.8, 0.8, 0.05), table_friction=(1.0, 5e-3, 1e-4), **kwargs):
        self.table_full_size = table_full_size
        self.table_friction = table_friction
        self.table_offset = np.array((0, 0, 0.8))
        self.target = 0
        self.slots = (0, 1, 2)  # the slot of each cube (red, green, blue) in this episode
        kwargs.pop("use_object_obs", None)
        kwargs.pop("reward_shaping", None)
        super().__init__(robots=robots, **kwargs)

    # --- model -----------------------------------------------------------------------------
    def _load_model(self):
        super()._load_model()
        xpos = self.robots[0].robot_model.base_xpos_offset["table"](self.table_full_size[0])
        self.robots[0].robot_model.set_base_xpos(xpos)
        arena = TableArena(table_full_size=self.table_full_size, table_friction=self.table_friction,
                           table_offset=self.table_offset)
        arena.set_origin([0, 0, 0])
        self.cubes = [BoxObject(name=f"{c}_cube", size=[CUBE_HALF] * 3, rgba=rgba) for c, rgba in RGBA.items()]
        self.model = ManipulationTask(mujoco_arena=arena, mujoco_robots=[r.robot_model for r in self.robots],
                                      mujoco_objects=self.cubes)

    def _setup_references(self):
        super()._setup_references()
        self.cube_body_ids = [self.sim.model.body_name2id(c.root_body) for c in self.cubes]

    def _reset_internal(self):
        super()._reset_internal()
        self.slots = tuple(int(s) for s in self.rng.permutation(len(self.cubes)))
        for cube, slot in zip(self.cubes, self.slots):
            xy = np.array([0.0, SLOT_Y[slot]]) + self.rng.uniform(-JITTER, JITTER, 2)
            yaw = self.rng.uniform(-np.pi / 4, np.pi / 4)
            pos = np.array([xy[0], xy[1], self.table_offset[2] + CUBE_HALF])
            quat = np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)])  # wxyz
            self.sim.data.set_joint_qpos(cube.joints[0], np.concatenate([pos, quat]))

    # --- task --------------------------------------------------------------------------------
    def select_task(self, k: int) -> None:
        """Lift cube k from the next step on (the scene is the same for every k)."""
        if not 0 <= k < len(self.cubes):
            raise ValueError(f"ThreeCubes has tasks 0 to {len(self.cubes) - 1}, not {k}")
        self.target = k

    def cube_pos(self, i: int) -> np.ndarray:
        return np.array(self.sim.data.body_xpos[self.cube_body_ids[i]])

    def lifted(self, i: int) -> bool:
        return bool(self.cube_pos(i)[2] > self.table_offset[2] + LIFTED)

    def achieved_task(self) -> int | None:
        """The task whose cube is lifted now (the first, if several), or None."""
        return next((i for i in range(len(self.cubes)) if self.lifted(i)), None)

    def _check_success(self):
        return self.lifted(self.target)

    def reward(self, action=None):
        return 1.0 if self._check_success() else 0.0
