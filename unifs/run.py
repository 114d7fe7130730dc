"""python -m unifs.run EXPERIMENT [overrides...]: train (or resume), then evaluate. What `make run` calls."""
from __future__ import annotations

from typing import Sequence

from unifs.cli import run_main, spec_parser
from unifs.config import load_spec
from unifs.evaluate.runner import evaluate
from unifs.run_dirs import claim_run_dir
from unifs.torchrun import train_in_processes, under_torchrun
from unifs.train.loop import train


def main(argv: Sequence[str] | None = None) -> int:
    parser = spec_parser("python -m unifs.run", "Train an experiment, then evaluate it in simulation.")
    args = parser.parse_intermixed_args(argv)
    spec = load_spec(args.experiment, args.overrides)
    run_dir = claim_run_dir(spec)
    if spec.train.processes > 1 and not under_torchrun():  # train data-parallel, then evaluate here
        train_in_processes(spec.train.processes, [args.experiment, *args.overrides, f"run.dir={run_dir}"])
    else:
        train(spec, run_dir)
    out = evaluate(spec, run_dir)
    print(f"wrote {out / 'eval.json'}")
    return 0


if __name__ == "__main__":
    run_main(main)
