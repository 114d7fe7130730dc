"""python -m unifs.evaluate RUN_DIR [overrides...]

e.g. eval.episodes=50 eval.schedule=ratio_32x eval.exec_horizon=8 eval.workers=2 eval.videos=3.
Episode i uses seed eval.seed + i for every spec, so rows of a sweep are paired comparisons.
Writes RUN_DIR/eval/<label>/{eval.json, latency.csv, drift.npz, trace.npz, videos/}.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from unifs.cli import run_main, spec_parser
from unifs.config import SpecError, load_spec, training_hash
from unifs.evaluate.runner import evaluate
from unifs.runs import CONFIG


def main(argv: Sequence[str] | None = None) -> int:
    parser = spec_parser("python -m unifs.evaluate", "Closed-loop evaluation of a trained run.", target="RUN_DIR")
    args = parser.parse_intermixed_args(argv)
    run_dir = Path(args.run_dir)
    if not (run_dir / CONFIG).is_file():
        raise SpecError(f"{run_dir}: not a run directory (no {CONFIG}); train one with python -m unifs.train")
    saved = load_spec(run_dir)
    spec = load_spec(run_dir, args.overrides)
    if training_hash(spec) != training_hash(saved):
        raise SpecError(f"{run_dir}: evaluation overrides may only change eval.* and run-time fields, "
                        "not what was trained; train a new run for that")
    out = evaluate(spec, run_dir)
    print(f"wrote {out / 'eval.json'}")
    return 0


if __name__ == "__main__":
    run_main(main)
