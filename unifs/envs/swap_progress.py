"""The phases of a Swap episode, for the memory measure: the first cube placed, then which cube the
policy lifts next (the memory decision), then success.

    tracker = SwapProgress(env.raw)      # after reset
    tracker.update()                     # after every env step
    tracker.milestones()                 # {"first_placed": bool, "second_pick": "correct" | "wrong" | None}

The first cube is the one that started in zone 0 (the expert moves it first). It is *placed* once it
rests in zone 1, on the table, released. The *choice* is the first cube lifted after that (grasped and
2 cm off the table): "correct" when it is the other cube, the one that started in zone 1; "wrong" when
the policy lifts the first cube again. Both cubes then sit in zone 1 and look alike in colour
assignment, so without memory a policy picks correctly half of the time (docs/tasks.md).
"""
from __future__ import annotations

from .swap import CUBE_HALF

LIFTED = 0.02  # metres above resting height that count as lifted
RESTING = 0.01  # metres above resting height that still count as on the table


class SwapProgress:
    def __init__(self, raw):
        self.raw = raw
        self.first = raw.start_zone.index(0)
        self.placed_at: int | None = None
        self.second_pick: str | None = None
        self.steps = 0

    def height(self, i: int) -> float:
        return float(self.raw.cube_pos(i)[2] - (self.raw.table_offset[2] + CUBE_HALF))

    def grasped(self, i: int) -> bool:
        return bool(self.raw._check_grasp(gripper=self.raw.robots[0].gripper, object_geoms=self.raw.cubes[i]))

    def update(self) -> None:
        self.steps += 1
        if self.placed_at is None:
            pos = self.raw.cube_pos(self.first)
            if self.raw.zone_of(pos) == 1 and self.height(self.first) < RESTING and not self.grasped(self.first):
                self.placed_at = self.steps
            return
        if self.second_pick is None:
            for i in (1 - self.first, self.first):
                if self.height(i) > LIFTED and self.grasped(i):
                    self.second_pick = "correct" if i != self.first else "wrong"
                    return

    def milestones(self) -> dict:
        return {"first_placed": self.placed_at is not None, "first_placed_step": self.placed_at,
                "second_pick": self.second_pick}
