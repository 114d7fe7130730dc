"""TaskEnv: one robosuite task with unifs observations, rendering only when asked.

The robosuite env is made with `use_camera_obs=False` and `hard_reset=False`; images come from
`sim.render` on demand (pixel-identical to robosuite's camera observations) and are turned
upright. Proprio is eef position (3), eef axis-angle (3), gripper qpos (2), float32.

A suite's env plays one of its tasks at a time (`select(k)`: instruction and success); `achieved()`
says which of the suite's tasks the scene shows done, whatever the selected one.
"""
from __future__ import annotations

import logging

import mujoco
import numpy as np
import robosuite
from robosuite.utils.transform_utils import quat2axisangle

from unifs.config.task_schema import TaskConfig
from unifs.errors import SpecError

from . import cubes, swap  # noqa: F401  (register ThreeCubes and SwapCubes with robosuite)
from .stack_progress import StackProgress
from .swap_progress import SwapProgress
from .tasks import task_info

logging.getLogger("robosuite_logs").setLevel(logging.WARNING)
MAX_SIZE = 480


PROGRESS = {"swap": SwapProgress, "stack": StackProgress}  # TaskInfo.phases -> its tracker


def progress_of(raw, phases: str) -> SwapProgress | StackProgress | None:
    """The tracker of the phases of a new episode of `raw`, for a task that has phases (TaskInfo.phases)."""
    return PROGRESS[phases](raw) if phases else None


class TaskEnv:
    """reset(seed) -> obs; step(action, render) -> (obs | None, reward, done, info); observe(); success();
    select(k), achieved() for a suite's tasks."""

    def __init__(self, cfg: TaskConfig, suite_task: int = 0):
        self.cfg = cfg
        self.info = task_info(cfg.name)
        self.suite_task = self.checked_task(suite_task)
        self.instruction = self.instruction_of(suite_task)
        if not 8 <= cfg.camera_size <= MAX_SIZE:
            raise SpecError(f"task.camera_size={cfg.camera_size}: must be 8 to {MAX_SIZE} pixels "
                            "(robosuite's offscreen buffer is 640 x 480)")
        self.env_kwargs = dict(
            robots="Panda", has_renderer=False, has_offscreen_renderer=True, use_camera_obs=False,
            use_object_obs=True, reward_shaping=False, hard_reset=False, ignore_done=True,
            control_freq=cfg.control_freq, horizon=cfg.horizon,
        )
        self.raw = self.make_raw()
        try:
            self.check_cameras()
        except SpecError:
            self.raw.close()
            raise
        self.t = 0
        self._obs: dict = {}
        self.progress: SwapProgress | StackProgress | None = None
        self.select(suite_task)

    def checked_task(self, k: int) -> int:
        n = len(self.info.tasks) or 1
        if not 0 <= k < n:
            raise SpecError(f"task {self.cfg.name} has suite tasks 0 to {n - 1}, not {k}")
        return k

    def instruction_of(self, k: int) -> str:
        """task.instruction when set, else the (suite) task's own."""
        return self.cfg.instruction or (self.info.tasks[k].instruction if self.info.tasks else self.info.instruction)

    def select(self, k: int) -> None:
        """Play suite task k from the next reset on: its instruction and its success test (a single
        task has only k = 0). The scene of a seed stays the same: only the task changes."""
        self.suite_task = self.checked_task(k)
        self.instruction = self.instruction_of(k)
        if hasattr(self.raw, "select_task"):
            self.raw.select_task(k)

    def make_raw(self):
        """The robosuite environment (a subclass builds another kind)."""
        return robosuite.make(self.info.env_name, seed=0, **self.env_kwargs)

    @property
    def sim(self):
        return self.raw.sim

    @property
    def task_name(self) -> str:
        """The selected task's name: a suite task's own, else task.name."""
        return self.info.tasks[self.suite_task].name if self.info.tasks else self.cfg.name

    def check_cameras(self) -> None:
        if not self.cfg.cameras:
            raise SpecError("task.cameras is empty: name at least one camera, e.g. [agentview]")
        names = [self.sim.model.camera_id2name(i) for i in range(self.sim.model.ncam)]
        for cam in self.cfg.cameras:
            if cam not in names:
                raise SpecError(f"task.cameras: no camera {cam!r} in task {self.cfg.name}; cameras are: {', '.join(names)}")

    def reset(self, seed: int, render: bool = True, init_state: int | None = None) -> dict:
        """Start the episode of `seed`; the observation has images only with `render`. A robosuite
        task has no fixed initial states (the seed decides the scene): `init_state` must be None."""
        if init_state is not None:
            raise ValueError(f"task {self.cfg.name} has no fixed initial states (init_state={init_state})")
        self.reseed(seed)
        self._obs = self.raw.reset()
        self.t = 0
        self.progress = progress_of(self.raw, self.info.phases)
        self.set_render_quality()
        return self.observe() if render else self.state()

    def reseed(self, seed: int) -> None:
        np.random.seed(seed % 2**32)  # for anything outside robosuite's own generator
        # the placement sampler and the robot hold a reference to env.rng: reseed it in place
        self.raw.rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state

    def set_render_quality(self) -> None:
        ctx = self.sim._render_context_offscreen
        on = 1 if self.cfg.render_quality == "full" else 0
        ctx.scn.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = on
        ctx.scn.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = on

    def step(self, action: np.ndarray, render: bool = True) -> tuple[dict | None, float, bool, dict]:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (7,):
            raise ValueError(f"action must have shape (7,), got {action.shape}")
        self._obs, reward, _, _ = self.raw.step(action)
        self.t += 1
        if self.progress:
            self.progress.update()
        success = self.success()
        done = success or self.t >= self.cfg.horizon
        return (self.observe() if render else None), float(reward), done, {"success": success, "t": self.t}

    def success(self) -> bool:
        return bool(self.raw._check_success())

    def milestones(self) -> dict:
        """The phases the episode has reached so far (Swap: unifs.envs.swap_progress, Stack:
        unifs.envs.stack_progress); {} for other tasks."""
        return self.progress.milestones() if self.progress else {}

    def achieved(self) -> int | None:
        """The suite task the scene shows done now (for lift_colors: the cube lifted), or None; a
        task that can only tell its own success says the selected task when it succeeds."""
        if hasattr(self.raw, "achieved_task"):
            return self.raw.achieved_task()
        return self.suite_task if self.success() else None

    def state(self) -> dict[str, np.ndarray]:
        """Low-dimensional values of the current step (no rendering), as stored in the HDF5 layout."""
        return low_dim_state(self._obs)

    def render(self, camera: str) -> np.ndarray:
        size = self.cfg.camera_size
        img = self.sim.render(camera_name=camera, width=size, height=size)
        return np.ascontiguousarray(img[::-1])  # OpenGL rows run bottom-up

    def observe(self) -> dict:
        """Render every camera of task.cameras now, plus the low-dimensional state."""
        obs = {cam: self.render(cam) for cam in self.cfg.cameras}
        obs.update(self.state())
        return obs

    def sim_state(self) -> np.ndarray:
        return np.asarray(self.sim.get_state().flatten())

    def close(self) -> None:
        self.raw.close()


def low_dim_state(o: dict) -> dict[str, np.ndarray]:
    """ee_pos, ee_ori (axis-angle), gripper_states, joint_states and proprio of a robosuite observation."""
    ee_pos = np.asarray(o["robot0_eef_pos"], dtype=np.float64)
    ee_ori = np.asarray(quat2axisangle(np.asarray(o["robot0_eef_quat"])), dtype=np.float64)
    gripper = np.asarray(o["robot0_gripper_qpos"], dtype=np.float64)
    return {
        "ee_pos": ee_pos, "ee_ori": ee_ori, "gripper_states": gripper,
        "joint_states": np.asarray(o["robot0_joint_pos"], dtype=np.float64),
        "proprio": make_proprio(ee_pos, ee_ori, gripper),
    }


def make_proprio(ee_pos, ee_ori, gripper) -> np.ndarray:
    """The 8-dim proprio vector; unifs.data builds the same from the HDF5 keys."""
    return np.concatenate([ee_pos, ee_ori, gripper], axis=-1).astype(np.float32)
