"""The phases of a Stack episode, to tell where a failed one stopped: the red cube lifted, then stacked.

    tracker = StackProgress(env.raw)     # after reset
    tracker.update()                     # after every env step
    tracker.milestones()                 # {"lifted": bool, "lifted_step": int | None}

*Lifted* is robosuite's own lift test of its staged rewards: the red cube (cubeA) grasped and its centre
more than 4 cm above the table top. Success (stacked) is robosuite's `_check_success`: released,
lifted and touching the green cube.
"""
from __future__ import annotations

LIFTED = 0.04  # metres of the red cube's centre above the table top: robosuite Stack's `cubeA_lifted`


class StackProgress:
    def __init__(self, raw):
        self.raw = raw
        self.lifted_at: int | None = None
        self.steps = 0

    def lifted(self) -> bool:
        height = self.raw.sim.data.body_xpos[self.raw.cubeA_body_id][2] - self.raw.table_offset[2]
        grasped = self.raw._check_grasp(gripper=self.raw.robots[0].gripper, object_geoms=self.raw.cubeA)
        return bool(height > LIFTED and grasped)

    def update(self) -> None:
        self.steps += 1
        if self.lifted_at is None and self.lifted():
            self.lifted_at = self.steps

    def milestones(self) -> dict:
        return {"lifted": self.lifted_at is not None, "lifted_step": self.lifted_at}
