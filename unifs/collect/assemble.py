"""The finished demo file: the successful attempts in order, with the attributes of the layout."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np

from unifs.atomic import atomic_path
from unifs.config import Spec
from unifs.data.layout import UPRIGHT
from unifs.data.normalize import ActionNormalizer
from unifs.envs import TaskEnv

from .partial import Partial
from .settings import collect_settings


def finalize(out: Path, partial: Partial, attempts: list[int], spec: Spec, instruction: str, env: TaskEnv,
             suite_task: str = "") -> None:
    """Assemble the demos of `attempts` (in order) into `out`, atomically, then drop the partial folder."""
    with atomic_path(out) as tmp, h5py.File(tmp, "w") as f:
        data = f.create_group("data")
        actions = []
        for k, i in enumerate(attempts):
            with h5py.File(partial.demo_file(i), "r") as src:
                src.copy(src["demo"], data, name=f"demo_{k}")
                actions.append(src["demo/actions"][()])
        stats = ActionNormalizer.fit(np.concatenate(actions))
        data.attrs.update(dataset_attrs(spec, instruction, env, sum(len(a) for a in actions), stats, suite_task))
    shutil.rmtree(partial.dir)


def dataset_attrs(spec: Spec, instruction: str, env: TaskEnv, total: int, stats: ActionNormalizer,
                  suite_task: str = "") -> dict:
    """The `data` attributes; a suite task's file names it as its problem (and in unifs_collect)."""
    env_kwargs = {**env.env_kwargs, "camera_names": spec.task.cameras, "camera_heights": spec.task.camera_size,
                  "camera_widths": spec.task.camera_size, "controller": "BASIC (arm OSC_POSE delta, GRIP)"}
    problem = {"problem_name": suite_task or spec.task.name, "domain_name": "unifs", "language_instruction": instruction}
    return {
        "env_name": env.info.env_name,
        "problem_info": json.dumps(problem),
        "env_args": json.dumps({"env_name": env.info.env_name, "type": 1, "env_kwargs": env_kwargs}),
        "total": total,
        "num_demos": spec.collect.episodes,
        "tag": "unifs",
        "macros_image_convention": UPRIGHT,
        "action_stats": json.dumps(stats.to_dict()),
        "unifs_collect": json.dumps(collect_settings(spec, suite_task)),
    }
