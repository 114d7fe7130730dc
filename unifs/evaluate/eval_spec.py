"""The spec an evaluation command runs: a run directory's saved spec with evaluation overrides, or
a spec file's untrained policy (a wiring check)."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from unifs.config import Spec, load_spec, training_hash
from unifs.errors import SpecError
from unifs.run_dirs import CONFIG, run_dir_of


def load_eval_spec(run_dir: Path, overrides: Sequence[str]) -> Spec:
    """The run's saved spec with evaluation overrides, refusing overrides that change what was trained."""
    if not (run_dir / CONFIG).is_file():
        raise SpecError(f"{run_dir}: not a run directory (no {CONFIG}); train one with python -m unifs.train")
    spec = load_spec(run_dir, overrides)
    if training_hash(spec) != training_hash(load_spec(run_dir)):
        raise SpecError(f"{run_dir}: evaluation overrides may only change eval.* and run-time fields, "
                        "not what was trained; train a new run for that")
    return spec


def eval_target(target: str, overrides: Sequence[str]) -> tuple[Spec, Path]:
    """(spec, run directory) for a command's RUN_DIR argument; a spec file instead evaluates its
    untrained policy (eval.untrained) in the run directory of its training hash."""
    if Path(target).is_dir():
        return load_eval_spec(Path(target), overrides), Path(target)
    spec = load_spec(target, [*overrides, "eval.untrained=true"])
    return spec, run_dir_of(spec)
