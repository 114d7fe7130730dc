"""What decides the content of a collected demo file: stored in it as `unifs_collect`, checked
against a spec by `check_collect_settings` (the one reader of that attribute); and which demo files
a spec trains on (`demo_files`: one file, a list of files, or a suite's folder of one file per task).

The training hash covers every file's fingerprint: a collected file's is the spec's `task` and
`collect` sections (both in the hash) and, for a suite's file, the suite task's name (from the
registry, decided by task.name); the paths are data.path, data.paths or data.folder (in the hash)
or derived from those sections.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from unifs.config.fields import knob_at_neutral
from unifs.data.layout import json_attr, open_demo_file
from unifs.envs import TASKS, task_info
from unifs.envs.libero_protocol import DEMO_SUFFIX
from unifs.errors import SpecError


def fingerprint(spec, suite_task: str = "") -> dict:
    """What decides attempt i of a collection (the number of episodes only decides how many); a
    suite's file also names its suite task."""
    out = {"task": dataclasses.asdict(spec.task), "noise": spec.collect.noise, "seed": spec.collect.seed}
    if suite_task:
        out["suite_task"] = suite_task
    if spec.collect.steps_after_success:  # only when set: files collected before the knob existed still match
        out["steps_after_success"] = spec.collect.steps_after_success
    if not knob_at_neutral(spec.collect, "grasp_steps"):  # the same, at the knob's declared neutral value
        out["grasp_steps"] = spec.collect.grasp_steps
    if spec.collect.detour_steps:
        out["detour_steps"] = spec.collect.detour_steps
    return out


def collect_settings(spec, suite_task: str = "") -> dict:
    """Everything that decides a finished file: the fingerprint and the number of demos."""
    return {**fingerprint(spec, suite_task), "episodes": spec.collect.episodes}


def digest(spec) -> str:
    canonical = json.dumps(collect_settings(spec), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:8]


def default_path(spec) -> Path:
    """`data/<task>-<digest of the collect settings>.hdf5`: specs that collect differently never
    share (and never refuse) one another's file; `data/<task>-debug-<px>px.hdf5` in debug mode."""
    if spec.train.debug:
        return Path(f"data/{spec.task.name}-debug-{spec.task.camera_size}px.hdf5")
    return Path(f"data/{spec.task.name}-{digest(spec)}.hdf5")


def default_folder(spec) -> Path:
    """A suite's demo folder when data.folder is empty: LIBERO's download layout `data/libero/<suite>`,
    else `data/<task>-<digest>` (`data/<task>-debug-<px>px` in debug mode)."""
    if task_info(spec.task.name).libero:
        return Path("data/libero") / spec.task.name
    if spec.train.debug:
        return Path(f"data/{spec.task.name}-debug-{spec.task.camera_size}px")
    return Path(f"data/{spec.task.name}-{digest(spec)}")


def dataset_path(spec) -> Path:
    """The one demo file of a single-file spec: collected into and trained from (`Spec.validate`
    refuses a `data.path` and a `collect.out` that name different files)."""
    return Path(spec.data.path or spec.collect.out or default_path(spec))


@dataclass(frozen=True)
class DemoFile:
    path: Path
    suite_task: int | None = None  # the suite task whose file it is (a suite's folder); None: data.path(s)


def demo_files(spec) -> list[DemoFile]:
    """The demo files a spec trains on, in order: data.paths; a suite's folder (data.folder, or its
    default when data.path and collect.out are empty): `<folder>/<suite task name>_demo.hdf5` for each
    suite task; else the one file of `dataset_path`."""
    if spec.data.paths:
        return [DemoFile(Path(p)) for p in spec.data.paths]
    info = task_info(spec.task.name)
    if spec.data.folder and not info.suite:
        raise SpecError(f"data.folder={spec.data.folder!r}: task {spec.task.name} is not a suite (suites: "
                        f"{', '.join(n for n, t in TASKS.items() if t.suite)}); set data.path or data.paths",
                        "data.folder")
    if spec.data.folder or (info.suite and not spec.data.path and not spec.collect.out):
        folder = Path(spec.data.folder) if spec.data.folder else default_folder(spec)
        return [DemoFile(folder / f"{t.name}{DEMO_SUFFIX}", k) for k, t in enumerate(info.tasks)]
    return [DemoFile(dataset_path(spec))]


def dataset_paths(spec) -> list[Path]:
    return [f.path for f in demo_files(spec)]


def check_collectable(spec, files: list[DemoFile]) -> None:
    """Refuse a collection that cannot be: data.paths (files to train on, never collected), or a task
    without a scripted expert (LIBERO: its demo files are downloaded). Names the first missing file."""
    path = next((f.path for f in files if not f.path.exists()), files[0].path)
    where = f"{path}: no such demo file" if not path.exists() else f"{path}: exists"
    if spec.data.paths:
        raise SpecError(f"data.paths: {where}; data.paths lists files to train on and never collects: collect a "
                        "suite into data.folder, or one file with collect.out", "data.paths")
    if not task_info(spec.task.name).expert:
        raise SpecError(f"{where}, and task {spec.task.name} has no scripted expert to collect one; download LIBERO's "
                        "demo files (docs/tasks.md, LIBERO) and set data.folder to a suite's folder, or data.path to "
                        "one file")


def check_collect_settings(path: Path, spec, required: bool, suite_task: str | None = None) -> None:
    """The demo file at `path` was collected with the spec's collect settings (they are part of
    the training hash), for suite task `suite_task` (a suite's folder), or for any one task of the
    spec's (None: a file of data.path or data.paths). A file unifs did not collect (LIBERO's: no
    `unifs_collect`) passes unless `required`."""
    with open_demo_file(path) as f:
        made = json_attr(f["data"], "unifs_collect", str(path))
    if made is None:
        if required:
            raise SpecError(f"{path}: exists but is not a unifs demo file (no data attribute unifs_collect); "
                            "remove it or choose collect.out")
        return
    want = flat(collect_settings(spec, made.get("suite_task", "") if suite_task is None else suite_task))
    diff = [f"{k}: file {flat(made).get(k)!r}, spec {v!r}" for k, v in want.items() if flat(made).get(k) != v]
    if diff:
        raise SpecError(f"{path}: collected with other settings ({'; '.join(diff)}); "
                        "use the file's settings, or another data.path / collect.out")


def flat(d: dict, prefix: str = "") -> dict:
    """{"task": {"name": "lift"}} -> {"task.name": "lift"}."""
    out = {}
    for k, v in d.items():
        out.update(flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out
