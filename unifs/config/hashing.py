"""The training hash: a stable name for what a spec trains.

Only fields declared with `training=True` (the default of `knob`) enter the hash; evaluation,
run location, device, logging and labels do not. So `eval.*`, `run.*`, an inference schedule,
`train.device`, `train.processes`, `train.log_every`, `train.checkpoint_every`, `collect.workers`
and `schedule.name` map to the same trained run. A knob at its declared neutral value (see
`knob(neutral=…)`) is left out too.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

from .fields import at_neutral, is_training_field


def training_fields(obj: Any) -> dict[str, Any]:
    """The nested dict of the training-defining fields of a schema dataclass."""
    out = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if not is_training_field(f) or at_neutral(f, value):
            continue
        out[f.name] = training_fields(value) if dataclasses.is_dataclass(value) else value
    return out


def training_hash(spec: Any, length: int = 12) -> str:
    canonical = json.dumps(training_fields(spec), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:length]


def flatten(tree: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in tree.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def training_diff(a: Any, b: Any) -> list[str]:
    """Lines 'key: a -> b' for every training field where two specs differ."""
    fa, fb = flatten(training_fields(a)), flatten(training_fields(b))
    return [f"{k}: {fa.get(k)!r} -> {fb.get(k)!r}" for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)]
