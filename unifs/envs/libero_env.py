"""LiberoEnv: one task of a LIBERO suite behind the TaskEnv interface (LIBERO on robosuite 1.5).

    env = make_env(spec.task, suite_task=3)           # task.name = libero_spatial | ... | libero_10
    obs = env.reset(seed, init_state=7)               # fixed initial state 7 of 50, then 10 no-op steps
    obs, reward, done, info = env.step(action, render=False)

Built like TaskEnv: LIBERO's OffScreenRenderEnv with use_camera_obs=False and a soft reset; images
come from sim.render only when asked (evaluation renders at prediction steps), turned 180 degrees
(the protocol, unifs.envs.libero_protocol); `task.render_quality: fast` turns reflections and
shadows off. Needs the LIBERO extra (make install-libero); its config file is written before
libero is first imported (unifs.envs.libero_setup). One env per process (see unifs.envs.factory.make_env).
"""
from __future__ import annotations

import numpy as np

from unifs.config.task_schema import TaskConfig
from unifs.errors import SpecError

from .libero_protocol import NOOP_ACTION, SUITE_TASKS, WAIT_STEPS, turn_180
from .libero_setup import prepare_libero
from .task_env import TaskEnv


def load_suite(name: str):
    """The LIBERO benchmark object of suite `name` (its ten tasks in LIBERO's standard order)."""
    prepare_libero()
    from libero.libero import benchmark  # only after prepare_libero: the import reads the config

    give_floor_robot_a_base()
    suites = benchmark.get_benchmark_dict()
    if name not in suites:
        raise SpecError(f"task.name={name!r}: not a LIBERO suite; suites are: {', '.join(sorted(suites))}")
    return suites[name]()


def give_floor_robot_a_base() -> None:
    """rpent-libero 0.2.0's OnTheGroundPanda (the floor-standing robot of the LIBERO-Object and
    LIBERO-10 scenes) names no base, which robosuite 1.5 cannot build ("'str' object is not
    callable"); robosuite 1.4 then added no mount. Give it robosuite 1.5's NullMount, its "no mount"."""
    from libero.libero.envs.robots import OnTheGroundPanda

    if OnTheGroundPanda.default_base.fget(None) is None:  # the property ignores self
        OnTheGroundPanda.default_base = property(lambda self: "NullMount")


class LiberoEnv(TaskEnv):
    """Task `suite_task` of suite task.name; reset(seed, render, init_state) -> obs."""

    def __init__(self, cfg: TaskConfig, suite_task: int = 0):
        self.suite = load_suite(cfg.name)
        if not 0 <= suite_task < self.suite.n_tasks:
            raise SpecError(f"{cfg.name} has tasks 0 to {self.suite.n_tasks - 1}, not {suite_task}")
        self.task = self.suite.get_task(suite_task)
        known = SUITE_TASKS[cfg.name][suite_task]
        if (self.task.name, self.task.language) != known:
            raise SpecError(f"{cfg.name} task {suite_task} is {self.task.name!r} ({self.task.language!r}) in the "
                            f"installed LIBERO, but unifs.envs.libero_protocol.SUITE_TASKS has {known}: update the table")
        self.init_states = np.asarray(self.suite.get_task_init_states(suite_task))
        super().__init__(cfg, suite_task)

    def make_raw(self):
        from libero.libero.envs import OffScreenRenderEnv

        size = self.cfg.camera_size
        self.wrapper = OffScreenRenderEnv(
            bddl_file_name=self.suite.get_task_bddl_file_path(self.suite_task), use_camera_obs=False,
            camera_heights=size, camera_widths=size, hard_reset=False, ignore_done=True,
            control_freq=self.cfg.control_freq, horizon=self.cfg.horizon, seed=0,
        )
        return self.wrapper.env  # the robosuite env: step, sim, _check_success, close as in TaskEnv

    def select(self, k: int) -> None:
        """A LIBERO env plays the one task it was made for."""
        if k != self.suite_task:
            raise ValueError(f"this LIBERO env plays {self.cfg.name} task {self.suite_task}, not {k}: one task per env "
                             "(and per process)")
        super().select(k)

    def reset(self, seed: int, render: bool = True, init_state: int | None = 0) -> dict:
        """Fixed initial state `init_state` of this task, then WAIT_STEPS uncounted no-op steps.

        `seed` decides what the initial state does not: LIBERO places its fixtures (cabinets,
        stoves) with numpy's global generator at every reset.
        """
        if init_state is None or not 0 <= init_state < len(self.init_states):
            raise ValueError(f"init_state={init_state}: {self.task.name} has initial states 0 to {len(self.init_states) - 1}")
        self.reseed(seed)
        self.wrapper.reset()
        self._obs = self.wrapper.set_init_state(self.init_states[init_state])
        for _ in range(WAIT_STEPS):
            self._obs, _, _, _ = self.raw.step(NOOP_ACTION)
        self.t = 0
        self.set_render_quality()
        return self.observe() if render else self.state()

    def render(self, camera: str) -> np.ndarray:
        size = self.cfg.camera_size
        return turn_180(self.sim.render(camera_name=camera, width=size, height=size))
