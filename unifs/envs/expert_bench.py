"""Measure the task side: expert success over seeds, and env steps per second.

    python -m unifs.envs.expert_bench task=stack --episodes 100            # expert success (no rendering)
    python -m unifs.envs.expert_bench task=lift --episodes 10 --render-every 8   # eval-style steps/s

Episode i uses seed collect.seed + i and the spec's collect.noise, as collection does. With
--render-every N the expert drives the env and the cameras render only at steps t % N == 0
(what evaluation does at prediction steps); 0 = no rendering.
"""
from __future__ import annotations

import json
import os
import platform
import sys
import time
from typing import Sequence

import numpy as np

from unifs.cli import run_main, spec_parser, with_default_spec
from unifs.config import load_spec

from .experts import make_expert
from .expert_rollout import noisy
from .factory import make_env


def run(env, seed: int, noise: float, render_every: int) -> tuple[bool, int, int]:
    """One expert episode; (success, steps, renders)."""
    rng = np.random.default_rng([seed, 1])
    env.reset(seed, render=render_every > 0)
    expert = make_expert(env)
    renders, done, info = int(render_every > 0), False, {"success": False}
    while not done:
        render = render_every > 0 and (env.t + 1) % render_every == 0
        _, _, done, info = env.step(noisy(expert.act(), rng, noise), render=render)
        renders += int(render)
    return bool(info["success"]), env.t, renders


def main(argv: Sequence[str] | None = None) -> int:
    parser = spec_parser("python -m unifs.envs.expert_bench", "Expert success rate and env steps/s of a spec's task. "
                         "EXPERIMENT may be left out (first argument an override): experiments/unifs.yaml.")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--render-every", type=int, default=0, help="render cameras every N steps; 0 = never")
    args = parser.parse_args(with_default_spec(sys.argv[1:] if argv is None else argv))
    spec = load_spec(args.experiment, args.overrides)
    env = make_env(spec.task)
    successes, steps, renders, lengths = 0, 0, 0, []
    start = time.perf_counter()
    for i in range(args.episodes):
        ok, t, r = run(env, spec.collect.seed + i, spec.collect.noise, args.render_every)
        successes += ok
        steps += t
        renders += r
        lengths.append(t)
    wall = time.perf_counter() - start
    env.close()
    print(json.dumps({
        "task": spec.task.name, "episodes": args.episodes, "seeds": [spec.collect.seed, spec.collect.seed + args.episodes - 1],
        "noise": spec.collect.noise, "successes": successes, "success_rate": successes / args.episodes,
        "mean_steps": float(np.mean(lengths)), "render_every": args.render_every, "renders": renders,
        "camera_size": spec.task.camera_size, "cameras": spec.task.cameras, "render_quality": spec.task.render_quality,
        "wall_s": round(wall, 2), "steps_per_s": round(steps / wall, 1), "gl": os.environ.get("MUJOCO_GL"),
        "cpus": os.cpu_count(), "machine": platform.processor() or platform.machine(),
    }))
    return 0


if __name__ == "__main__":
    run_main(main)
