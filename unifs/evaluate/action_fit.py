"""How well a trained policy reproduces the actions of demos, per action dimension, offline.

    python -m unifs.evaluate.action_fit RUN_DIR DEMO_FILE [--demos 100:200] [--until 12] [--every 3] [--horizon 4]
                                        [--weights snapshots/step_004000.pt]

For each demo in the range, the policy predicts a chunk at steps 0, every, 2 * every, ... < until,
with every cache fresh (all intervals 1), from the demo's own observations. The first `horizon`
actions of each chunk are compared with the demo's next actions, in the env's units: per dimension
the correlation and the slope of predicted on demo (least squares). A clear correlation with a slope
far below 1 means the policy reads the right cue but shrinks its answer (the Lift y offset in
docs/benchmarks.md). Use demos the run was not trained on, e.g. the second half of a larger file
collected with the same settings. Writes RUN_DIR/action_fit.json, or with --weights (a file under
RUN_DIR, as eval.weights) RUN_DIR/action_fit-<weights stem>.json: a snapshot per file gives the fit
against training steps.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from unifs.atomic import atomic_write_json
from unifs.cli import run_main
from unifs.config import load_spec
from unifs.errors import SpecError

DIMS = ["dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper"]


def demo_range(text: str, available: int) -> range:
    start, _, stop = text.partition(":")
    try:
        picked = range(int(start or 0), int(stop) if stop else available)
    except ValueError:
        raise SpecError(f"--demos {text!r}: expected START:STOP, e.g. 100:200") from None
    if not 0 <= picked.start < picked.stop <= available:
        raise SpecError(f"--demos {text}: the file has demos 0 to {available - 1}")
    return picked


def predicted_and_demo(policy, normalizer, dataset, demos: range, steps: np.ndarray, horizon: int):
    """(predicted, demo) actions, each (samples, action_dim)."""
    from unifs.model.inputs import Observation

    ids = policy.tokenize([dataset.instruction])[0]
    ones = [1] * policy.schedule.num_groups
    pred, true = [], []
    for i in demos:
        at = steps[steps < dataset.lengths[i]]
        obs = Observation(torch.from_numpy(dataset.images(i, at))[None], torch.from_numpy(dataset.proprio(i, at))[None],
                          ids.expand(1, len(at), -1))
        with torch.no_grad():
            chunks = policy.forward_train(obs, ones)[-1][0, :, :horizon].numpy()
        pred.append(normalizer.unnormalize(chunks.reshape(-1, chunks.shape[-1])))
        true.append(dataset.chunks(i, at, horizon).reshape(-1, chunks.shape[-1]))
    return np.concatenate(pred), np.concatenate(true)


def fit(pred: np.ndarray, true: np.ndarray) -> list[dict]:
    """Per dimension: std of both, correlation and slope (None where the demo, or for the
    correlation either side, is constant) and the mean absolute error."""
    rows = []
    for d in range(true.shape[1]):
        t, p = true[:, d].astype(np.float64), pred[:, d].astype(np.float64)
        varies = t.std() > 1e-9 and p.std() > 1e-9
        rows.append({"dim": DIMS[d] if d < len(DIMS) else str(d), "demo_std": float(t.std()), "pred_std": float(p.std()),
                     "corr": float(np.corrcoef(t, p)[0, 1]) if varies else None,
                     "slope": float(np.polyfit(t, p, 1)[0]) if t.std() > 1e-9 else None,
                     "mae": float(np.abs(t - p).mean())})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m unifs.evaluate.action_fit", description=__doc__.split("\n\n")[1])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("demo_file", type=Path)
    parser.add_argument("--demos", default="", help="START:STOP demo indices (default: all)")
    parser.add_argument("--until", type=int, default=12, help="predict at demo steps below this")
    parser.add_argument("--every", type=int, default=3, help="steps between predictions")
    parser.add_argument("--horizon", type=int, default=4, help="actions compared per chunk")
    parser.add_argument("--weights", default="", help="weights file under RUN_DIR (default: the run's eval.weights)")
    args = parser.parse_args(argv)
    from unifs.data.dataset import DemoDataset
    from unifs.evaluate.weights import load_trained

    spec = load_spec(args.run_dir / "config.yaml")
    if args.weights:
        spec.eval.weights = args.weights
    if not 1 <= args.horizon <= spec.model.chunk_size:
        raise SpecError(f"--horizon {args.horizon}: must be 1 to model.chunk_size={spec.model.chunk_size}")
    dataset = DemoDataset(args.demo_file, spec.task.cameras)
    demos = demo_range(args.demos, len(dataset))
    policy, normalizer = load_trained(spec, args.run_dir, torch.device("cpu"))
    steps = np.arange(0, args.until, args.every)
    rows = fit(*predicted_and_demo(policy, normalizer, dataset, demos, steps, args.horizon))
    out = args.run_dir / (f"action_fit-{Path(args.weights).stem}.json" if args.weights else "action_fit.json")
    atomic_write_json(out, {"demo_file": str(args.demo_file), "demos": [demos.start, demos.stop], "steps": steps.tolist(),
                            "horizon": args.horizon, "weights": spec.eval.weights or "checkpoint.pt", "dims": rows})
    show = lambda v: "     -" if v is None else f"{v:6.3f}"  # noqa: E731
    for r in rows:
        print(f"{r['dim']:>8}  corr {show(r['corr'])}  slope {show(r['slope'])}  demo std {r['demo_std']:.3f}  "
              f"pred std {r['pred_std']:.3f}  mae {r['mae']:.3f}")
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    run_main(main)
