"""The robomimic / LIBERO demo HDF5 layout: names, writing one episode, checking a file.

    data                      attrs env_name, problem_info (JSON, language_instruction), env_args (JSON),
                              total, num_demos, macros_image_convention
    data/demo_i/actions       (T, 7) float64
    data/demo_i/obs/agentview_rgb, eye_in_hand_rgb   (T, H, W, 3) uint8
    data/demo_i/obs/ee_pos (T,3), ee_ori (T,3) axis-angle, ee_states (T,6), gripper_states (T,2), joint_states (T,7)
    data/demo_i/rewards, dones (T,), states (T, S)     attrs num_samples, seed

`macros_image_convention` is robosuite's: "opencv" = upright rows (unifs files), "opengl" = rows
bottom-up as MuJoCo renders them (LIBERO's files; also when the attribute is missing). Those are
turned 180 degrees on reading (rows and columns): the LIBERO protocol's image flip (docs/method.md §9),
the same turn unifs.envs.libero_env applies to its renders, so training and evaluation match. unifs files add `data` attrs `action_stats` (JSON) and `unifs_collect` (JSON).
"""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from unifs.errors import SpecError

PROPRIO_KEYS = ("ee_pos", "ee_ori", "gripper_states")
UPRIGHT = "opencv"  # robosuite macros.IMAGE_CONVENTION whose rows run top-down


def obs_key(camera: str) -> str:
    """HDF5 image key of a robosuite camera: agentview -> agentview_rgb, robot0_eye_in_hand -> eye_in_hand_rgb."""
    return re.sub(r"^robot\d+_", "", camera) + "_rgb"


def demo_names(data: h5py.Group) -> list[str]:
    """demo_* groups in numeric order (demo_2 before demo_10)."""
    names = [n for n in data.keys() if re.fullmatch(r"demo_\d+", n)]
    return sorted(names, key=lambda n: int(n.split("_")[1]))


def write_episode(group: h5py.Group, ep: Any, cameras: list[str]) -> None:
    """Write one `unifs.envs.expert_rollout.ExpertEpisode` into `group` (a demo group)."""
    group.create_dataset("actions", data=ep.actions.astype(np.float64))
    obs = group.create_group("obs")
    for cam in cameras:
        obs.create_dataset(obs_key(cam), data=ep.obs[cam], dtype=np.uint8)
    for key in ("ee_pos", "ee_ori", "gripper_states", "joint_states"):
        obs.create_dataset(key, data=ep.obs[key].astype(np.float64))
    obs.create_dataset("ee_states", data=np.concatenate([ep.obs["ee_pos"], ep.obs["ee_ori"]], axis=1))
    group.create_dataset("states", data=ep.states)
    group.create_dataset("rewards", data=ep.rewards)
    dones = np.zeros(ep.steps, dtype=np.uint8)
    dones[-1] = 1
    group.create_dataset("dones", data=dones)
    group.attrs["num_samples"] = ep.steps
    group.attrs["seed"] = ep.seed


def json_attr(group: h5py.Group, key: str, where: str) -> Any:
    if key not in group.attrs:
        return None
    raw = group.attrs[key]
    try:
        return json.loads(raw.decode() if isinstance(raw, bytes) else raw)
    except (json.JSONDecodeError, TypeError) as err:
        raise SpecError(f"{where}: attribute data.{key} is not valid JSON ({err})") from None


def open_demo_file(path: str | Path) -> h5py.File:
    """Open a demo file for reading, or raise a SpecError naming what is wrong with it."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"{path}: no such demo file (collect one with: python -m unifs.collect task=NAME collect.out={path})")
    try:
        f = h5py.File(path, "r")
    except OSError as err:
        raise SpecError(f"{path}: not a readable HDF5 file ({err})") from None
    if "data" not in f or not isinstance(f["data"], h5py.Group):
        f.close()
        raise SpecError(f"{path}: no 'data' group; expected the robomimic/LIBERO layout data/demo_i/...")
    if not demo_names(f["data"]):
        f.close()
        raise SpecError(f"{path}: 'data' holds no demo_i groups")
    return f


def check_demo(f: h5py.File, name: str, image_keys: list[str], where: str) -> int:
    """Check one demo group has what the loader reads; return its length."""
    g = f["data"][name]
    need = ["actions"] + [f"obs/{k}" for k in (*image_keys, *PROPRIO_KEYS)]
    for key in need:
        if key not in g:
            have = ", ".join(sorted(g["obs"].keys())) if "obs" in g else "no obs group"
            raise SpecError(f"{where}: data/{name} has no '{key}' (obs keys: {have})")
    T = g["actions"].shape[0]
    if g["actions"].ndim != 2 or g["actions"].shape[1] != 7:
        raise SpecError(f"{where}: data/{name}/actions has shape {g['actions'].shape}, expected (T, 7)")
    for key in need[1:]:
        if g[key].shape[0] != T:
            raise SpecError(f"{where}: data/{name}/{key} has {g[key].shape[0]} steps but actions has {T}")
    for key in image_keys:
        shape = g[f"obs/{key}"].shape
        if len(shape) != 4 or shape[3] != 3 or g[f"obs/{key}"].dtype != np.uint8:
            raise SpecError(f"{where}: data/{name}/obs/{key} is {g[f'obs/{key}'].dtype}{shape}, expected uint8 (T, H, W, 3)")
    if T < 1:
        raise SpecError(f"{where}: data/{name} is empty")
    return T


def instruction_of(f: h5py.File, where: str) -> str:
    info = json_attr(f["data"], "problem_info", where)
    if not isinstance(info, dict) or not isinstance(info.get("language_instruction"), str):
        raise SpecError(f"{where}: data attribute problem_info has no language_instruction")
    text = info["language_instruction"]
    return text.strip().strip('"')
