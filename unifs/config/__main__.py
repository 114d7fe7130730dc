"""python -m unifs.config EXPERIMENT [overrides...] [--explain] [--hash]: print the resolved spec."""
from __future__ import annotations

from typing import Sequence

from unifs.cli import run_main, spec_parser
from unifs.config.hashing import training_hash
from unifs.config.load import dump_spec, explain_spec, load_with_provenance


def main(argv: Sequence[str] | None = None) -> int:
    parser = spec_parser("python -m unifs.config", "Print the resolved experiment spec as YAML.")
    parser.add_argument("--explain", action="store_true", help="show which file or override set each value")
    parser.add_argument("--hash", action="store_true", help="print only the training hash")
    args = parser.parse_intermixed_args(argv)
    spec, prov, _ = load_with_provenance(args.experiment, args.overrides)
    if args.hash:
        print(training_hash(spec))
    elif args.explain:
        print(explain_spec(spec, prov))
    else:
        print(f"# training hash: {training_hash(spec)}")
        print(dump_spec(spec), end="")
    return 0


if __name__ == "__main__":
    run_main(main)
