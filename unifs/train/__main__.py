"""python -m unifs.train EXPERIMENT [overrides...]

Trains into run.dir (default runs/<training hash>, where sweeps look too). An existing run directory resumes from its
checkpoint; one whose spec differs in a training field is refused with the difference.
Under `torchrun --nproc_per_node=N` the global batch stays the same (split across processes).
"""
from __future__ import annotations

from typing import Sequence

from unifs.cli import run_main, spec_parser
from unifs.config import load_spec
from unifs.run_dirs import claim_run_dir
from unifs.train.distributed import from_main, joined_world
from unifs.train.loop import train


def main(argv: Sequence[str] | None = None) -> int:
    parser = spec_parser("python -m unifs.train", "Train a policy from an experiment spec.")
    args = parser.parse_intermixed_args(argv)
    spec = load_spec(args.experiment, args.overrides)
    with joined_world(spec.train.device) as world:
        run_dir = from_main(world, claim_run_dir(spec) if world.is_main else None)
        step = train(spec, run_dir, world)
    if world.is_main:
        print(f"trained {step} steps: {run_dir}")
    return 0


if __name__ == "__main__":
    run_main(main)
