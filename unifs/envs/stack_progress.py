"""The phases of a Stack episode, to tell where a failed one stopped: the red cube reached, grasped,
lifted, then stacked.

    tracker = StackProgress(env.raw)     # after reset
    tracker.update()                     # after every env step
    tracker.milestones()                 # {"reached": bool, "grasped": bool, "lifted": bool, "lifted_step": int | None}

*Reached*: the gripper's grip site within 2 cm of the red cube's centre (the cube is 4 cm wide).
*Grasped*: robosuite's `_check_grasp` of the red cube (both fingers touch it). *Lifted* is robosuite's own
lift test of its staged rewards: grasped and the cube's centre more than 4 cm above the table top.
Success (stacked) is robosuite's `_check_success`: released, lifted and touching the green cube.
"""
from __future__ import annotations

import numpy as np

REACHED = 0.02  # metres from the grip site to the red cube's centre
LIFTED = 0.04  # metres of the red cube's centre above the table top: robosuite Stack's `cubeA_lifted`


class StackProgress:
    def __init__(self, raw):
        self.raw = raw
        self.reached = self.grasped = False
        self.lifted_at: int | None = None
        self.steps = 0

    def update(self) -> None:
        self.steps += 1
        if self.lifted_at is not None:
            return
        data, raw = self.raw.sim.data, self.raw
        cube = data.body_xpos[raw.cubeA_body_id]
        grip = data.site_xpos[raw.robots[0].eef_site_id[raw.robots[0].arms[0]]]
        self.reached |= bool(np.linalg.norm(grip - cube) < REACHED)
        grasped = bool(raw._check_grasp(gripper=raw.robots[0].gripper, object_geoms=raw.cubeA))
        self.grasped |= grasped
        if grasped and cube[2] - raw.table_offset[2] > LIFTED:
            self.lifted_at = self.steps

    def milestones(self) -> dict:
        return {"reached": self.reached, "grasped": self.grasped, "lifted": self.lifted_at is not None,
                "lifted_step": self.lifted_at}
