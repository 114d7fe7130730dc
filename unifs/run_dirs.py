"""Run directories: where a trained run lives, its saved spec, and refusing a conflicting reuse.

Every command names a trained run the same way: `runs/<training hash>/` (or `run.dir`), so `make run`,
`python -m unifs.train` and every sweep find one another's runs. Directories named the older way,
`runs/<experiment name>-<training hash>/`, are still found and used in place; one command gives
them the current names (checking each one's spec against its hash first):

    python -m unifs.run_dirs migrate [--runs-dir runs] [--dry-run]
"""
from __future__ import annotations

import argparse
import fcntl
import os
import re
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Sequence

from unifs.atomic import atomic_write_text
from unifs.cli import run_main
from unifs.config import Spec, dump_spec, load_spec, training_diff, training_hash
from unifs.errors import RunFailed, SpecError

CONFIG = "config.yaml"
CHECKPOINT = "checkpoint.pt"
NORMALIZATION = "normalization.json"
TRAIN_LOG = "train_log.csv"
TRAINED = "trained.json"  # written when training reached train.steps
SNAPSHOTS = "snapshots"
LOCK = ".train.lock"  # held (flock) by the process training the run
RUNS = Path("runs")  # where trained runs live, one directory per training hash
LEGACY_NAME = re.compile(r"^(?P<name>.+)-(?P<hash>[0-9a-f]{12})$")  # runs/<name>-<hash>, the older naming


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


def tensorboard_writer(run_dir: Path, purge_step: int | None = None):
    """A TensorBoard SummaryWriter writing events into the run directory (train.tensorboard), so that
    `tensorboard --logdir runs` shows every run by its training hash. `purge_step`: a resumed training
    hides the events of the steps it trains again, as train_log.csv drops its rows past the checkpoint."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        raise SpecError("train.tensorboard=true needs the tensorboard package: pip install -e '.[tensorboard]' "
                        "(or pip install tensorboard)", "train.tensorboard") from None
    return SummaryWriter(str(run_dir), purge_step=purge_step, flush_secs=10)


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


def run_dir_of(spec: Spec, root: Path = RUNS) -> Path:
    """`run.dir`, or root/<training hash> (an existing root/<name>-<training hash> of the older naming)."""
    return Path(spec.run.dir) if spec.run.dir else find_run_dir(root, training_hash(spec))


def find_run_dir(root: Path, hash_: str) -> Path:
    """root/<hash>; where only a run directory of the older naming root/<name>-<hash> exists, that one."""
    canonical = root / hash_
    if canonical.exists():
        return canonical
    legacy = sorted(p for p in root.glob(f"*-{hash_}") if (p / CONFIG).is_file())
    return legacy[0] if legacy else canonical


def migrate(root: Path, dry_run: bool = False) -> list[str]:
    """Rename every root/<name>-<hash> whose saved spec still has that training hash to root/<hash>.
    Returns one line per directory of the older naming: moved, or left and why."""
    lines = []
    for path in sorted(p for p in root.iterdir() if p.is_dir()) if root.is_dir() else []:
        m = LEGACY_NAME.match(path.name)
        if not m or not (path / CONFIG).is_file():
            continue
        target = root / m["hash"]
        try:
            now = training_hash(load_spec(path))
        except SpecError as err:
            lines.append(f"left {path}: its config.yaml no longer loads ({err})")
            continue
        if now != m["hash"]:
            lines.append(f"left {path}: its spec now has training hash {now}, not {m['hash']} "
                         f"(compare: python -m unifs.config {path} --hash)")
        elif target.exists():
            lines.append(f"left {path}: {target} exists already")
        else:
            if not dry_run:
                path.rename(target)
            lines.append(f"{'would move' if dry_run else 'moved'} {path} -> {target}")
    return lines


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


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m unifs.run_dirs", description="Run directories. migrate: rename "
                                     "runs/<name>-<training hash>/ (the older naming) to runs/<training hash>/, "
                                     "where every command looks.")
    parser.add_argument("command", choices=["migrate"])
    parser.add_argument("--runs-dir", default=str(RUNS), help="the folder of run directories (default: runs)")
    parser.add_argument("--dry-run", action="store_true", help="say what would move, move nothing")
    args = parser.parse_args(argv)
    lines = migrate(Path(args.runs_dir), args.dry_run)
    print("\n".join(lines) if lines else f"nothing to migrate in {args.runs_dir}")
    return 0


if __name__ == "__main__":
    run_main(main)
