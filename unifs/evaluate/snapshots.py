"""python -m unifs.evaluate.snapshots RUN_DIR [overrides...]

Evaluate every kept weight snapshot of a run (RUN_DIR/snapshots/step_*.pt, written when trained with
train.snapshot_every=N) with the same episodes and overrides, for a learning curve; snapshots whose
evaluation already exists are skipped. Then plot it: python -m analysis.learning_curve RUN_DIR.
With train.tensorboard (the run's, or train.tensorboard=true here) each snapshot's success rate and
mean latency also go to the run's TensorBoard events, at the snapshot's training step
(tags eval/<label>/success_rate, eval/<label>/latency_mean_ms).
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Sequence

from unifs.cli import run_main, spec_parser
from unifs.errors import SpecError
from unifs.evaluate.eval_spec import load_eval_spec
from unifs.evaluate.runner import eval_label, evaluate
from unifs.run_dirs import SNAPSHOTS, tensorboard_writer


def main(argv: Sequence[str] | None = None) -> int:
    parser = spec_parser("python -m unifs.evaluate.snapshots", "Evaluate every weight snapshot of a run.", target="RUN_DIR")
    args = parser.parse_intermixed_args(argv)
    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise SpecError(f"{run_dir}: does not exist; give a run directory (runs/<training hash>/, trained with "
                        "train.snapshot_every=N)")
    base = load_eval_spec(run_dir, args.overrides)  # not a run directory, or overrides that change the training: said first
    snapshots = sorted((run_dir / SNAPSHOTS).glob("step_*.pt"))
    if not snapshots:
        raise SpecError(f"{run_dir}: no {SNAPSHOTS}/step_*.pt; train with train.snapshot_every=N to keep snapshots")
    events = tensorboard_writer(run_dir) if base.train.tensorboard else None
    try:
        for path in snapshots:
            overrides = [*args.overrides, f"eval.weights={SNAPSHOTS}/{path.name}"]
            if base.eval.label:  # a given label names the setting; each snapshot's evaluation gets its own folder
                overrides.append(f"eval.label={base.eval.label}-{path.stem}")
            spec = load_eval_spec(run_dir, overrides)
            done = run_dir / "eval" / eval_label(spec) / "eval.json"
            if done.is_file():
                print(f"done already: {done}")
            else:
                evaluate(spec, run_dir)
                print(f"wrote {done}")
            if events:
                log_success(events, spec, json.loads(done.read_text()))
    finally:
        if events:
            events.close()
    return 0


def log_success(events, spec, result: dict) -> None:
    """One evaluation's success rate and mean latency at its snapshot's training step."""
    label = eval_label(dataclasses.replace(spec, eval=dataclasses.replace(spec.eval, weights="")))  # without -step_N
    step = int(result["weights"]["step"])
    events.add_scalar(f"eval/{label}/success_rate", result["success_rate"], step)
    events.add_scalar(f"eval/{label}/latency_mean_ms", result["latency_ms"]["mean"], step)


if __name__ == "__main__":
    run_main(main)
