"""Measure the task side: expert success over seeds, and env steps per second.

    python -m unifs.envs.expert_bench task=stack --episodes 100            # expert success (no rendering)
    python -m unifs.envs.expert_bench task=lift --episodes 10 --render-every 8   # eval-style steps/s

Episode i uses seed collect.seed + i, the spec's collect.noise and collect.grasp_steps, as
collection does. A suite (task=lift_colors) runs --episodes episodes of every task, on the same
seeds, and reports each task and the mean. With --render-every N the expert drives the env and
the cameras render only at steps t % N == 0 (what evaluation does at prediction steps); 0 = no
rendering.
"""
from __future__ import annotations

import json
import os
import sys
import time
from typing import Sequence

import numpy as np

from unifs.cli import run_main, spec_parser, with_default_spec
from unifs.config import load_spec
from unifs.errors import SpecError
from unifs.machine import processor

from .experts import FIXED_GRASP, make_expert
from .expert_rollout import noisy
from .factory import make_env
from .tasks import suite_tasks, task_info


def run(env, seed: int, noise: float, render_every: int, grasp_steps: int = FIXED_GRASP,
        detour_steps: int = 0) -> tuple[bool, int, int]:
    """One expert episode, as collection runs it (expert_rollout.expert_episode); (success, steps, renders)."""
    rng = np.random.default_rng([seed, 1])
    env.reset(seed, render=render_every > 0)
    expert = make_expert(env, grasp_steps, detour_steps, seed)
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
    if args.episodes < 1:
        raise SpecError(f"--episodes {args.episodes}: must be >= 1")
    if not task_info(spec.task.name).expert:
        raise SpecError(f"task.name={spec.task.name}: has no scripted expert to measure")
    env = make_env(spec.task)
    tasks, per_task = suite_tasks(spec.task.name), {}
    successes, steps, renders, lengths = 0, 0, 0, []
    start = time.perf_counter()
    for k, task in enumerate(tasks):
        env.select(k)
        wins, task_lengths = 0, []
        for i in range(args.episodes):
            ok, t, r = run(env, spec.collect.seed + i, spec.collect.noise, args.render_every, spec.collect.grasp_steps,
                           spec.collect.detour_steps)
            wins += ok
            steps += t
            renders += r
            task_lengths.append(t)
        per_task[task.name] = {"successes": wins, "success_rate": wins / args.episodes,
                               "mean_steps": float(np.mean(task_lengths))}
        successes += wins
        lengths += task_lengths
    wall = time.perf_counter() - start
    env.close()
    total = args.episodes * len(tasks)
    report = {
        "task": spec.task.name, "episodes": total, "seeds": [spec.collect.seed, spec.collect.seed + args.episodes - 1],
        "noise": spec.collect.noise, "grasp_steps": spec.collect.grasp_steps,
        "detour_steps": spec.collect.detour_steps, "successes": successes,
        "success_rate": successes / total, "mean_steps": float(np.mean(lengths)), "render_every": args.render_every,
        "renders": renders, "camera_size": spec.task.camera_size, "cameras": spec.task.cameras,
        "render_quality": spec.task.render_quality, "wall_s": round(wall, 2), "steps_per_s": round(steps / wall, 1),
        "gl": os.environ.get("MUJOCO_GL"), "cpus": os.cpu_count(), "machine": processor(),
    }
    if len(tasks) > 1:
        report["per_task"] = per_task
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    run_main(main)
