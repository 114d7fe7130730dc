"""Schema of the task side: `task` (env), `data` (demonstrations, sampler), `collect`."""
from __future__ import annotations

from dataclasses import dataclass

from .fields import knob


@dataclass
class TaskConfig:
    """The simulated task."""

    name: str = knob("lift", "task id: lift | stack | swap (memory task) | lift_colors (language suite of 3 tasks) | "
                             "libero_spatial | libero_object | libero_goal | libero_10 (suites of 10)")
    instruction: str = knob("", "language instruction; empty = the task's own")
    cameras: list[str] = knob(["agentview", "robot0_eye_in_hand"], "robosuite camera names, third-person first")
    camera_size: int = knob(64, "rendered image side in pixels (stored in demos)")
    render_quality: str = knob("fast", "fast (reflections and shadows off) | full")
    control_freq: int = knob(20, "controller frequency in Hz")
    horizon: int = knob(200, "max env steps of an episode")


@dataclass
class DataConfig:
    """Demonstrations and the temporal batch sampler (paper Algorithm 1)."""

    path: str = knob("", "HDF5 file of demos (one file, one instruction); empty = collect.out, else "
                     "data/<task.name>-<collect digest>.hdf5; a suite: data.folder")
    paths: list[str] = knob(
        [], "HDF5 demo files trained as one policy, one per task, each with the instruction of its own problem_info; "
        "empty = data.folder (a suite) or data.path", neutral=[],
    )
    folder: str = knob(
        "", "a suite's demo folder, one file per suite task named as LIBERO distributes them "
        "(<task name>_demo.hdf5); empty = data/libero/<task.name> (LIBERO) or data/<task.name>-<collect digest> "
        "(collected)", neutral="",
    )
    task_sampling: str = knob(
        "demos", "with several demo files: demos (every demo equally likely: tasks in proportion to their demos) | "
        "balanced (every file equally likely, then one of its demos)", neutral="demos",
    )
    num_demos: int = knob(0, "demos to use (the first N, of each file); 0 = all in the file")
    window: int = knob(128, "W_max: temporal window in env steps")
    samples_per_traj: int = knob(16, "K': sorted samples drawn per trajectory window")
    early_steps: int = knob(
        0, "the first this many steps of every trajectory are drawn data.early_weight times as often as the "
        "others (where a suite's tasks part ways from one scene); 0 = every step of the window alike", neutral=0,
    )
    early_weight: float = knob(1.0, "relative sampling weight of the data.early_steps first steps", neutral=1.0)
    shift_pixels: int = knob(
        0, "random-shift augmentation in training: pad by this many pixels and crop back at a random "
        "offset, one per trajectory and camera of a batch; 0 = off",
    )
    clip_actions: bool = knob(
        True, "clip normalised training targets to [-1, 1] (OpenVLA's 1st-99th percentile range); false = keep "
        "the tail beyond it, e.g. Lift's fast sideways moves of the demos that start far off", neutral=True,
    )
    cache_images_mb: int = knob(1024, "hold all images in memory when they take at most this many MiB; 0 = never",
                                training=False)


@dataclass
class CollectConfig:
    """Scripted-expert demonstration collection."""

    episodes: int = knob(100, "successful demos to collect")
    out: str = knob("", "output HDF5; empty = data.path, else data/<task.name>-<collect digest>.hdf5 (a suite "
                        "collects into data.folder)")
    noise: float = knob(0.05, "std of Gaussian noise on executed translation (labels stay clean)")
    seed: int = knob(0, "seed of the first attempt (attempt i uses seed + i; keep clear of eval.seed)")
    steps_after_success: int = knob(
        0, "keep running (and recording) the expert this many steps after the task first succeeds, so a "
        "demo does not end at its first successful frame; 0 = stop at success",
    )
    grasp_steps: int = knob(
        10, "steps the expert holds still closing the gripper before it lifts; 0 = until the fingers stop "
        "(they move under 0.5 mm in a step), so no demo frame holds a finished grasp still", neutral=10,
    )
    detour_steps: int = knob(
        0, "lift_colors: the expert first heads for a cube drawn per episode (its own a third of the time) for this "
        "many steps, then does its task, so the arm's motion does not tell the task; 0 = straight to its task",
        neutral=0,
    )
    workers: int = knob(1, "parallel worker processes, one env each", training=False)
    max_attempts: int = knob(0, "give up after this many attempts; 0 = 2 x episodes + 10", training=False)
