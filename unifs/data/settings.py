"""What decides the content of a collected demo file (stored in it as `unifs_collect`)."""
from __future__ import annotations

import dataclasses


def fingerprint(spec) -> dict:
    """What decides attempt i of a collection (the number of episodes only decides how many)."""
    return {"task": dataclasses.asdict(spec.task), "noise": spec.collect.noise, "seed": spec.collect.seed}


def collect_settings(spec) -> dict:
    """Everything that decides a finished file: the fingerprint and the number of demos."""
    return {**fingerprint(spec), "episodes": spec.collect.episodes}
