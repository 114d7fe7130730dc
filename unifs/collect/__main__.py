"""Collect scripted-expert demonstrations into the robomimic/LIBERO HDF5 layout.

    python -m unifs.collect experiments/unifs.yaml collect.episodes=100
    python -m unifs.collect task=lift collect.episodes=100 collect.out=data/lift.hdf5   (base spec: experiments/unifs.yaml)
    python -m unifs.collect task=lift_colors collect.workers=2     # a suite: <data.folder>/<task>_demo.hdf5 per task

An interrupted collection resumes where it stopped (unifs.collect.collector).
"""
from __future__ import annotations

import sys
from typing import Sequence

from unifs.cli import INTERRUPTED, run_main, spec_parser, with_default_spec
from unifs.config import load_spec

from .settings import dataset_paths


def parse_args(argv: Sequence[str]) -> tuple[str, list[str]]:
    parser = spec_parser("python -m unifs.collect", "Collect scripted-expert demos (HDF5) for a spec's task. "
                         "EXPERIMENT may be left out (first argument an override): experiments/unifs.yaml.")
    args = parser.parse_args(with_default_spec(argv))
    return args.experiment, args.overrides


def main(argv: Sequence[str] | None = None) -> int:
    experiment, overrides = parse_args(sys.argv[1:] if argv is None else argv)
    spec = load_spec(experiment, overrides)
    from .collector import collect  # the simulator, imported only to collect (--help and bad input stay quiet)

    try:
        collect(spec)
    except KeyboardInterrupt:
        partial = next((f"{p}.partial" for p in dataset_paths(spec) if not p.exists()), "<file>.partial")
        print(f"\ninterrupted: finished demos are kept in {partial}; run the same command again to resume",
              file=sys.stderr)
        return INTERRUPTED
    return 0


if __name__ == "__main__":
    run_main(main)
