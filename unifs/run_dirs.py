"""Run directories: where a trained run lives, its saved spec, and refusing a conflicting reuse."""
from __future__ import annotations

import fcntl
import os
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from unifs.atomic import atomic_write_text
from unifs.config import Spec, dump_spec, load_spec, training_diff, training_hash
from unifs.errors import RunFailed, SpecError

CONFIG = "config.yaml"
CHECKPOINT = "checkpoint.pt"
NORMALIZATION = "normalization.json"
TRAIN_LOG = "train_log.csv"
TRAINED = "trained.json"  # written when training reached train.steps
SNAPSHOTS = "snapshots"
LOCK = ".train.lock"  # held (flock) by the process training the run


@contextmanager
def training_lock(run_dir: Path) -> Iterator[None]:
    """Refuse a second process training the same run directory at the same time: both would
    write one checkpoint and log. The lock is released when the process ends, however it ends."""
    handle = open(run_dir / LOCK, "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        owner = handle.read().strip() or "?"
        handle.close()
        raise RunFailed(f"{run_dir} is being trained by another process (pid {owner}); wait for it, or stop it "
                        "(kill sends SIGTERM: it saves a checkpoint) and run the command again to resume") from None
    handle.truncate(0)
    handle.write(str(os.getpid()))
    handle.flush()
    try:
        yield
    finally:
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()


def snapshot_path(run_dir: Path, step: int) -> Path:
    return run_dir / SNAPSHOTS / f"step_{step:06d}.pt"


def evaluation_weights(run_dir: Path, weights: str, device, mmap: bool = False) -> dict:
    """{"model": state dict, "step", "train_seconds", "file"} of what evaluation runs: `weights`
    (relative to the run directory) or checkpoint.pt; a checkpoint's EMA weights when it has them.
    `mmap` maps the file instead of reading it: for callers that only want the metadata."""
    import torch

    path = run_dir / (weights or CHECKPOINT)
    if not path.is_file():
        hint = "train it first with python -m unifs.train" if not weights else f"eval.weights={weights!r} names no file there"
        raise SpecError(f"{run_dir}: no {path.relative_to(run_dir)}; {hint}", "eval.weights" if weights else "")
    ckpt = torch.load(path, map_location=device, weights_only=False, mmap=mmap)
    return {"model": ckpt["ema"] if "ema" in ckpt else ckpt["model"], "step": ckpt.get("step"), "train_seconds": ckpt.get("train_seconds"),
            "file": str(path.relative_to(run_dir)), "ema": "ema" in ckpt}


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
