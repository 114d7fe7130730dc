"""What decides the content of a collected demo file (stored in it as `unifs_collect`)."""
from __future__ import annotations

import dataclasses


def fingerprint(spec) -> dict:
    """What decides attempt i of a collection (the number of episodes only decides how many)."""
    out = {"task": dataclasses.asdict(spec.task), "noise": spec.collect.noise, "seed": spec.collect.seed}
    if spec.collect.steps_after_success:  # only when set: files collected before the knob existed still match
        out["steps_after_success"] = spec.collect.steps_after_success
    return out


def collect_settings(spec) -> dict:
    """Everything that decides a finished file: the fingerprint and the number of demos."""
    return {**fingerprint(spec), "episodes": spec.collect.episodes}
