"""What decides the content of a collected demo file: stored in it as `unifs_collect`, checked
against a spec by `check_collect_settings` (the one reader of that attribute)."""
from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

from unifs.config.fields import knob_at_neutral
from unifs.data.layout import json_attr, open_demo_file
from unifs.errors import SpecError


def fingerprint(spec) -> dict:
    """What decides attempt i of a collection (the number of episodes only decides how many)."""
    out = {"task": dataclasses.asdict(spec.task), "noise": spec.collect.noise, "seed": spec.collect.seed}
    if spec.collect.steps_after_success:  # only when set: files collected before the knob existed still match
        out["steps_after_success"] = spec.collect.steps_after_success
    if not knob_at_neutral(spec.collect, "grasp_steps"):  # the same, at the knob's declared neutral value
        out["grasp_steps"] = spec.collect.grasp_steps
    return out


def collect_settings(spec) -> dict:
    """Everything that decides a finished file: the fingerprint and the number of demos."""
    return {**fingerprint(spec), "episodes": spec.collect.episodes}


def default_path(spec) -> Path:
    """`data/<task>-<digest of the collect settings>.hdf5`: specs that collect differently never
    share (and never refuse) one another's file."""
    canonical = json.dumps(collect_settings(spec), sort_keys=True, separators=(",", ":"))
    return Path(f"data/{spec.task.name}-{hashlib.sha256(canonical.encode()).hexdigest()[:8]}.hdf5")


def dataset_path(spec) -> Path:
    """The one demo file of a spec: collected into and trained from (`Spec.validate` refuses a
    `data.path` and a `collect.out` that name different files)."""
    return Path(spec.data.path or spec.collect.out or default_path(spec))


def check_collect_settings(path: Path, spec, required: bool) -> None:
    """The demo file at `path` was collected with the spec's collect settings (they are part of
    the training hash). A file unifs did not collect (LIBERO's: no `unifs_collect`) passes unless
    `required`."""
    with open_demo_file(path) as f:
        made = json_attr(f["data"], "unifs_collect", str(path))
    if made is None:
        if required:
            raise SpecError(f"{path}: exists but is not a unifs demo file (no data attribute unifs_collect); "
                            "remove it or choose collect.out")
        return
    want = flat(collect_settings(spec))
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
