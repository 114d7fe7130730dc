"""Run directories: where a trained run lives, its saved spec, and refusing a conflicting reuse."""
from __future__ import annotations

from pathlib import Path

from unifs.atomic import atomic_write_text
from unifs.config import Spec, SpecError, dump_spec, load_spec, training_diff, training_hash

CONFIG = "config.yaml"
CHECKPOINT = "checkpoint.pt"
NORMALIZATION = "normalization.json"
TRAIN_LOG = "train_log.csv"
TRAINED = "trained.json"  # written when training reached train.steps


def is_trained(run_dir: Path) -> bool:
    return (run_dir / TRAINED).is_file()


def run_dir_of(spec: Spec) -> Path:
    """`run.dir`, or runs/<run name>-<training hash>."""
    return Path(spec.run.dir) if spec.run.dir else Path("runs") / f"{spec.run.name}-{training_hash(spec)}"


def claim_run_dir(spec: Spec) -> Path:
    """Create the run directory with the resolved spec, or check that an existing one trains the same thing."""
    run_dir = run_dir_of(spec)
    saved = run_dir / CONFIG
    if saved.is_file():
        diff = training_diff(load_spec(saved), spec)
        if diff:
            raise SpecError(
                f"{run_dir}: this run directory was trained with a different spec; training fields differ:\n  "
                + "\n  ".join(diff)
                + "\nchoose another run.dir, or delete the directory to start over"
            )
    run_dir.mkdir(parents=True, exist_ok=True)
    spec.run.dir = str(run_dir)
    atomic_write_text(saved, dump_spec(spec))
    return run_dir
