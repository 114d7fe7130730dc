"""python -m unifs.evaluate RUN_DIR [overrides...]  |  python -m unifs.evaluate SPEC.yaml [overrides...]

e.g. eval.episodes=50 eval.schedule=ratio_32x eval.exec_horizon=8 eval.workers=2 eval.videos=3.
Episode i uses seed eval.seed + i for every spec, so rows of a sweep are paired comparisons.
Writes RUN_DIR/eval/<label>/{eval.json, latency.csv, drift.npz, trace.npz, videos/}.

Given a spec instead of a run directory, it evaluates an untrained policy (eval.untrained: random
weights from train.seed, identity action normaliser) as a wiring check, into run.dir (default
runs/<training hash>)/eval/<label>-untrained/, e.g.
    python -m unifs.evaluate experiments/unifs.yaml task=libero_spatial eval.episodes=1 eval.max_steps=16 run.dir=/tmp/x
"""
from __future__ import annotations

from typing import Sequence

from unifs.cli import run_main, spec_parser
from unifs.evaluate.eval_spec import eval_target
from unifs.evaluate.runner import evaluate


def main(argv: Sequence[str] | None = None) -> int:
    parser = spec_parser("python -m unifs.evaluate", "Closed-loop evaluation of a trained run (RUN_DIR), or of an "
                         "untrained policy from a spec file (a wiring check).", target="RUN_DIR",
                         target_help="a run directory (runs/<training hash>/), or a spec file (experiments/*.yaml) to "
                                     "evaluate an untrained policy: a wiring check")
    args = parser.parse_intermixed_args(argv)
    spec, run_dir = eval_target(args.run_dir, args.overrides)
    out = evaluate(spec, run_dir)
    print(f"wrote {out / 'eval.json'}")
    return 0


if __name__ == "__main__":
    run_main(main)
