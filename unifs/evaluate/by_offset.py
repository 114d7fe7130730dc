"""Success of an evaluation against each episode's initial gripper-to-object offset.

    python -m unifs.evaluate.by_offset RUN_DIR/eval/LABEL [--axis y] [--bins 1,2,3]

Each episode's seed is reset again (no rendering, no policy) to read where the task's target object
and the gripper start; episodes are grouped by the absolute offset along one axis, in cm. On Lift
the sideways (y) offset decides most failures (docs/benchmarks.md). Writes LABEL/by_offset.json.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from unifs.atomic import atomic_write_json
from unifs.cli import run_main
from unifs.config import load_spec
from unifs.errors import SpecError

# robosuite attribute holding the body id of the object a task's expert grasps first
TARGET_BODY = {"lift": "cube_body_id", "stack": "cubeA_body_id"}
AXES = {"x": 0, "y": 1, "z": 2}


def initial_offsets(env, task: str, seeds: list[int]) -> np.ndarray:
    """(len(seeds), 3) target object minus gripper position at reset, in metres."""
    body = getattr(env.raw, TARGET_BODY[task])
    rows = []
    for seed in seeds:
        env.reset(seed, render=False)
        rows.append(np.array(env.sim.data.body_xpos[body]) - env.state()["ee_pos"])
    return np.stack(rows)


def bin_labels(edges: list[float]) -> list[str]:
    bounds = [0.0, *edges]
    return [f"{a:g}-{b:g}" for a, b in zip(bounds, bounds[1:])] + [f">{edges[-1]:g}"]


def by_offset(success: list[bool], offsets_cm: np.ndarray, edges: list[float]) -> list[dict]:
    """Per bin of |offset| (cm; edges ascending, the last bin open): episodes and successes."""
    which = np.searchsorted(np.asarray(edges), np.abs(offsets_cm), side="right")
    ok = np.asarray(success, dtype=bool)
    return [{"bin_cm": label, "episodes": int((which == i).sum()), "successes": int(ok[which == i].sum())}
            for i, label in enumerate(bin_labels(edges))]


def parse_edges(text: str) -> list[float]:
    try:
        edges = [float(v) for v in text.split(",")]
    except ValueError:
        raise SpecError(f"--bins {text!r}: expected ascending numbers in cm, e.g. 1,2,3") from None
    if not edges or any(b <= a for a, b in zip(edges, edges[1:])) or edges[0] <= 0:
        raise SpecError(f"--bins {text!r}: expected positive ascending numbers in cm, e.g. 1,2,3")
    return edges


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m unifs.evaluate.by_offset", description=__doc__.split("\n\n")[1])
    parser.add_argument("eval_dir", type=Path, help="RUN_DIR/eval/LABEL, holding eval.json")
    parser.add_argument("--axis", default="y", choices=sorted(AXES))
    parser.add_argument("--bins", default="1,2,3", help="bin edges in cm (default 1,2,3)")
    args = parser.parse_args(argv)
    edges = parse_edges(args.bins)
    report_path = args.eval_dir / "eval.json"
    if not report_path.is_file():
        raise SpecError(f"{report_path}: no such file (expected RUN_DIR/eval/LABEL)")
    report = json.loads(report_path.read_text())
    spec = load_spec(args.eval_dir.parent.parent / "config.yaml")
    if spec.task.name not in TARGET_BODY:
        raise SpecError(f"task.name={spec.task.name}: no single target object; by_offset knows {sorted(TARGET_BODY)}",
                        "task.name")
    from unifs.envs import make_env

    episodes = report["per_episode"]
    env = make_env(spec.task)
    try:
        offsets = initial_offsets(env, spec.task.name, [e["seed"] for e in episodes])
    finally:
        env.close()
    rows = by_offset([e["success"] for e in episodes], 100 * offsets[:, AXES[args.axis]], edges)
    out = args.eval_dir / "by_offset.json"
    atomic_write_json(out, {"eval": str(report_path), "axis": args.axis, "bins": rows,
                            "offsets_cm": {str(e["seed"]): (100 * o).round(2).tolist() for e, o in zip(episodes, offsets)}})
    for r in rows:
        print(f"|{args.axis} offset| {r['bin_cm']:>6} cm: {r['successes']} / {r['episodes']}")
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    run_main(main)
