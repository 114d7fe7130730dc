"""Experiment specs: composition, typed schema, validation, training hash.

    spec = load_spec("experiments/unifs.yaml", ["train.steps=5", "schedule=ratio_32x"])
"""
from unifs.errors import SpecError  # re-exported: it is the spec system's error

from .hashing import training_diff, training_hash
from .load import dump_spec, explain_spec, load_spec, named_schedule, resolve_spec_path, spec_to_dict
from .schema import Spec

__all__ = [
    "Spec", "SpecError", "dump_spec", "explain_spec", "load_spec", "named_schedule",
    "resolve_spec_path", "spec_to_dict", "training_diff", "training_hash",
]
