"""`knob()`: a dataclass field with a default, a one-line doc and a training flag.

Every field of the schema is declared through `knob` so that the doc is data (shown by
`python -m unifs.config --explain`) and the training hash knows which fields define training.
"""
from __future__ import annotations

import copy
import dataclasses
from typing import Any


NO_NEUTRAL = object()


def knob(default: Any, doc: str, *, training: bool = True, neutral: Any = NO_NEUTRAL) -> Any:
    """A schema field. `training=False` marks fields that do not change what is trained.

    `neutral` is for knobs added after runs were already trained or evaluated: the value that means
    "what happened before this knob existed". At that value the knob is left out of the training
    hash (an eval knob: of a sweep's evaluation hash, unifs.sweep.plan.eval_hash), so adding it keeps
    every existing run's hash and a sweep reuses those runs and evaluations.
    """
    meta = {"doc": doc, "training": training}
    if neutral is not NO_NEUTRAL:
        meta["neutral"] = neutral
    if isinstance(default, (list, dict)) or dataclasses.is_dataclass(default):
        return dataclasses.field(default_factory=lambda: copy.deepcopy(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def section(cls: type, doc: str, *, training: bool = True) -> Any:
    """A nested section (another schema dataclass) with its defaults."""
    return dataclasses.field(default_factory=cls, metadata={"doc": doc, "training": training})


def field_doc(f: dataclasses.Field) -> str:
    return f.metadata.get("doc", "")


def is_training_field(f: dataclasses.Field) -> bool:
    return bool(f.metadata.get("training", True))


def at_neutral(f: dataclasses.Field, value: Any) -> bool:
    """The knob declares a neutral value and holds it."""
    return "neutral" in f.metadata and value == f.metadata["neutral"]


def knob_at_neutral(section: Any, name: str) -> bool:
    """`at_neutral` for the knob `name` of a schema section instance."""
    field = next(f for f in dataclasses.fields(section) if f.name == name)
    return at_neutral(field, getattr(section, name))
