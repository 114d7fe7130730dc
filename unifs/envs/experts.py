"""Scripted experts: a proportional controller on the OSC_POSE delta action, in phases.

    expert = make_expert(env)   # after env.reset(seed); make_expert(env, grasp_steps=0) closes until the fingers stop
    make_expert(env, detour_steps=8, seed=s)  # lift_colors: first 8 steps towards a cube the seed draws, then its task
    action = expert.act()       # clean (7,) action: [dx dy dz] in [-1, 1], rotation, gripper -1 open / +1 close

Rotation is commanded only where a task needs it (Stack turns the fingers away from a close
neighbour cube); Lift, lift_colors and Swap send zero rotation. A suite's expert does the task its
env has selected (`env.select(k)`).

Each task is a generator of actions built from three moves: `move` (go to a target point),
`hold` (keep a point with a gripper command for n steps), and `pick` / `place` made of them.
Experts read privileged simulator state (object positions); the policy never sees it.
"""
from __future__ import annotations

import itertools
from typing import Callable, Iterator

import numpy as np
from robosuite.utils import transform_utils as T

from unifs.errors import SpecError

from .swap import CUBE_HALF, slot_xy
from .task_env import TaskEnv

GAIN = 10.0  # action units per metre of error; the controller maps 1.0 to 5 cm per step
OPEN, CLOSE = -1.0, 1.0
HOVER = 0.10
Point = Callable[[], np.ndarray]
Actions = Iterator[np.ndarray]


def action_towards(env: TaskEnv, target: np.ndarray, gripper: float, ori: np.ndarray | None = None) -> np.ndarray:
    """Position P-control; with `ori` (a 3x3 world rotation) also turn towards that orientation."""
    a = np.zeros(7)
    a[:3] = np.clip(GAIN * (target - env.state()["ee_pos"]), -1.0, 1.0)
    if ori is not None:
        a[3:6] = np.clip(rotation_error(env, ori), -1.0, 1.0)  # 1.0 = 0.5 rad: half the error per step
    a[6] = gripper
    return a


def rotation_error(env: TaskEnv, ori: np.ndarray) -> np.ndarray:
    """Axis-angle (world frame) that turns the current eef orientation into `ori`."""
    current = T.quat2mat(T.axisangle2quat(env.state()["ee_ori"]))
    return T.quat2axisangle(T.mat2quat(ori @ current.T))


def move(env: TaskEnv, target: Point, gripper: float, tol: float = 0.01, max_steps: int = 60,
         ori: np.ndarray | None = None) -> Actions:
    for _ in range(max_steps):
        goal = target()
        turned = ori is None or np.linalg.norm(rotation_error(env, ori)) < 0.05
        if np.linalg.norm(goal - env.state()["ee_pos"]) < tol and turned:
            return
        yield action_towards(env, goal, gripper, ori)


def hold(env: TaskEnv, point: np.ndarray, gripper: float, steps: int, ori: np.ndarray | None = None) -> Actions:
    for _ in range(steps):
        yield action_towards(env, point, gripper, ori)


SETTLED = 5e-4  # metres per step: fingers moving less than this have closed on the object
FIXED_GRASP = 10  # steps of the original expert's closing hold (collect.grasp_steps' default)


def close_gripper(env: TaskEnv, point: np.ndarray, steps: int, ori: np.ndarray | None = None,
                  limit: int = 20) -> Actions:
    """Close at `point`: a fixed `steps`-step hold, or (steps=0) until the fingers stop moving.

    The fixed hold leaves frames where the grasp is finished but the arm still waits; a policy
    cannot tell them from the first lifting frames, and it may learn to wait forever.
    """
    if steps:
        yield from hold(env, point, CLOSE, steps, ori)
        return
    fingers = env.state()["gripper_states"].copy()
    for i in range(limit):
        yield action_towards(env, point, CLOSE, ori)
        now = env.state()["gripper_states"].copy()
        if i > 0 and np.abs(now - fingers).max() < SETTLED:
            return
        fingers = now


def above(point: Point, height: float) -> Point:
    return lambda: point() + np.array([0.0, 0.0, height])


def pick(env: TaskEnv, obj: Point, grasp_steps: int, ori: np.ndarray | None = None) -> Actions:
    yield from move(env, above(obj, HOVER), OPEN, ori=ori)
    yield from move(env, above(obj, -0.005), OPEN, tol=0.008, ori=ori)
    yield from close_gripper(env, env.state()["ee_pos"], grasp_steps, ori=ori)


def place(env: TaskEnv, spot: np.ndarray, ori: np.ndarray | None = None) -> Actions:
    """Carry the grasped object so its centre lands on `spot`, release, back off upwards."""
    here = env.state()["ee_pos"]
    yield from move(env, lambda: np.array([here[0], here[1], spot[2] + HOVER]), CLOSE, tol=0.02, ori=ori)
    yield from move(env, lambda: spot + np.array([0, 0, HOVER]), CLOSE, ori=ori)
    yield from move(env, lambda: spot, CLOSE, tol=0.008, ori=ori)
    yield from hold(env, env.state()["ee_pos"], OPEN, 8, ori=ori)
    yield from move(env, lambda: spot + np.array([0, 0, 0.08]), OPEN, tol=0.02, ori=ori)


def body(env: TaskEnv, body_id: int) -> Point:
    return lambda: np.array(env.sim.data.body_xpos[body_id])


def lift(env: TaskEnv, grasp_steps: int) -> Actions:
    yield from lift_body(env, env.raw.cube_body_id, grasp_steps)


def lift_color(env: TaskEnv, grasp_steps: int) -> Actions:
    """lift_colors: Lift's expert on the cube of the selected task (its neighbours are 11 cm away or more)."""
    yield from lift_body(env, env.raw.cube_body_ids[env.suite_task], grasp_steps)


def lift_body(env: TaskEnv, body_id: int, grasp_steps: int) -> Actions:
    cube = body(env, body_id)
    yield from pick(env, cube, grasp_steps)
    grasped = env.state()["ee_pos"]
    yield from move(env, lambda: grasped + np.array([0, 0, 0.15]), CLOSE, max_steps=100)


def detour(env: TaskEnv, decoy: int, steps: int) -> Actions:
    """`steps` steps towards the hover point above cube `decoy` of a lift_colors scene (DART-like data:
    after it the arm's position no longer tells which cube the task wants, so a policy that copies its
    own motion, as behaviour cloning tends to, cannot; it has to read the instruction)."""
    ids = getattr(env.raw, "cube_body_ids", None)
    if ids is None:
        raise SpecError(f"collect.detour_steps={steps}: task {env.cfg.name} has no cubes to detour to "
                        "(only lift_colors has)", "collect.detour_steps")
    yield from hold(env, above(body(env, ids[decoy]), HOVER)(), OPEN, steps)


def decoy_of(env: TaskEnv, seed: int) -> int:
    """The cube an episode's detour heads for: uniform over the scene's cubes, from the seed alone."""
    cubes = len(getattr(env.raw, "cube_body_ids", [0]))
    return int(np.random.default_rng([seed, 2]).integers(cubes))


def clear_grasp_yaw(obj: np.ndarray, other: np.ndarray, near: float = 0.10) -> float:
    """Yaw turn (about world z) that puts the fingers' line across the direction to a close neighbour.

    The fingers open along world y at the start; a neighbour within `near` along that line would
    be hit by a finger on the way down. Far neighbours need no turn.
    """
    d = other[:2] - obj[:2]
    if np.linalg.norm(d) > near:
        return 0.0
    return float(np.arctan(d[1] / d[0])) if abs(d[0]) > 1e-9 else np.pi / 2


def stack(env: TaskEnv, grasp_steps: int) -> Actions:
    red, green = body(env, env.raw.cubeA_body_id), body(env, env.raw.cubeB_body_id)
    yaw = clear_grasp_yaw(red(), green())
    start = T.quat2mat(T.axisangle2quat(env.state()["ee_ori"]))
    ori = None if yaw == 0.0 else T.euler2mat(np.array([0.0, 0.0, yaw])) @ start
    yield from pick(env, red, grasp_steps, ori)
    # green half-size 0.025, red half-size 0.02, 5 mm clearance
    yield from place(env, green() + np.array([0, 0, 0.025 + 0.02 + 0.005]), ori)


def swap(env: TaskEnv, grasp_steps: int) -> Actions:
    raw = env.raw
    home = env.state()["ee_pos"].copy()
    first = raw.start_zone.index(0)  # the cube that starts in zone 0 moves first
    second = 1 - first
    table_z = raw.table_offset[2] + CUBE_HALF + 0.003
    free_slot = 1 - raw.start_slot[second]
    yield from pick(env, body(env, raw.cube_body_ids[first]), grasp_steps)
    yield from place(env, np.append(slot_xy(1, free_slot), table_z))
    yield from move(env, lambda: home, OPEN)
    yield from hold(env, home, OPEN, 8)  # the ambiguous moment: both cubes in zone 1
    yield from pick(env, body(env, raw.cube_body_ids[second]), grasp_steps)
    yield from place(env, np.append(slot_xy(0, raw.start_slot[first]), table_z))


SCRIPTS: dict[str, Callable[[TaskEnv, int], Actions]] = {"LiftExpert": lift, "StackExpert": stack, "SwapExpert": swap,
                                                         "LiftColorExpert": lift_color}


class Expert:
    """Steps a task script (after a detour, if any); once it is finished, sends no motion and keeps the
    last gripper command."""

    def __init__(self, env: TaskEnv, grasp_steps: int = FIXED_GRASP, detour_steps: int = 0, seed: int = 0):
        self.env = env
        script = SCRIPTS[env.info.expert](env, grasp_steps)
        if detour_steps:
            script = itertools.chain(detour(env, decoy_of(env, seed), detour_steps), script)
        self.script = script
        self.last = np.zeros(7)

    def act(self) -> np.ndarray:
        action = next(self.script, None)
        if action is None:
            action = np.zeros(7)
            action[6] = self.last[6]
        self.last = action
        return action.copy()


def make_expert(env: TaskEnv, grasp_steps: int = FIXED_GRASP, detour_steps: int = 0, seed: int = 0) -> Expert:
    """An expert for the episode `env` was just reset to (from `seed`; `grasp_steps`: see `close_gripper`;
    `detour_steps`: see `detour`, its cube drawn from `seed` by `decoy_of`)."""
    return Expert(env, grasp_steps, detour_steps, seed)
