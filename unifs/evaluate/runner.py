"""Evaluate a trained run: episodes (optionally in worker processes), then the result files.

A LIBERO suite runs each of its tasks in a fresh worker process (one LIBERO env per process);
`eval.untrained` evaluates randomly initialised weights instead of a checkpoint (a wiring check).
"""
from __future__ import annotations

import subprocess
import time
from concurrent.futures import ProcessPoolExecutor
from importlib import metadata
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import torch

from unifs.config import Spec, training_hash
from unifs.device import pick_device
from unifs.evaluate.closed_loop import ClosedLoopEpisode, run_episode
from unifs.evaluate.outputs import eval_report, write_drift, write_eval_json, write_latency_csv, write_trace, write_video
from unifs.run_dirs import NORMALIZATION, evaluation_weights

REPO = Path(__file__).resolve().parents[2]


def eval_label(spec: Spec) -> str:
    if spec.eval.label:
        return spec.eval.label
    if spec.eval.intervals and spec.eval.schedule in ("", "custom"):
        schedule = "n" + "-".join(map(str, spec.eval.intervals))
    else:
        schedule = spec.eval.schedule or ("train" if spec.components.fsa else "full")
    weights = f"-{Path(spec.eval.weights).stem}" if spec.eval.weights else ""
    untrained = "-untrained" if spec.eval.untrained else ""
    return f"{schedule}-h{spec.eval.exec_horizon}{weights}{untrained}"


def load_trained(spec: Spec, run_dir: Path, device: torch.device):
    """The policy with its checkpoint weights, and the action normaliser of its training data."""
    from unifs.data import ActionNormalizer
    from unifs.model import build_policy

    if spec.eval.untrained:
        return untrained_policy(spec, device)
    weights = evaluation_weights(run_dir, spec.eval.weights, device)
    policy = build_policy(spec).to(device)
    policy.load_state_dict(weights["model"])
    policy.eval()
    return policy, ActionNormalizer.load(run_dir / NORMALIZATION)


def untrained_policy(spec: Spec, device: torch.device):
    """The policy with random weights from train.seed (pretrained_dir towers still load), and an
    identity action normaliser: there are no training data to take statistics from."""
    from unifs.data import ActionNormalizer
    from unifs.model import build_policy

    torch.manual_seed(spec.train.seed)
    policy = build_policy(spec).to(device)
    policy.eval()
    return policy, ActionNormalizer.identity(spec.model.action_dim)


def weights_info(spec: Spec, run_dir: Path) -> dict:
    """What eval.json says about the weights it evaluated."""
    if spec.eval.untrained:
        return {"file": None, "step": 0, "train_seconds": 0.0, "ema": False, "untrained": True,
                "seed": spec.train.seed, "normalizer": "identity"}
    weights = evaluation_weights(run_dir, spec.eval.weights, "cpu", mmap=True)  # the tensors stay on disk
    return {k: weights[k] for k in ("file", "step", "train_seconds", "ema")}


def is_suite(spec: Spec) -> bool:
    from unifs.envs import task_info

    return task_info(spec.task.name).suite


def episode_plan(spec: Spec, indices: list[int]) -> tuple[int, list[int | None]]:
    """(suite task, initial state of each episode) of `indices`; (0, [None, ...]) for a robosuite task."""
    from unifs.envs.libero_protocol import episode_slot

    if not is_suite(spec):
        return 0, [None] * len(indices)
    slots = [episode_slot(i) for i in indices]
    tasks = {task for task, _ in slots}
    if len(tasks) != 1:
        raise ValueError(f"episodes {indices} belong to LIBERO tasks {sorted(tasks)}: one task per process")
    return tasks.pop(), [init_state for _, init_state in slots]


def evaluate_episodes(spec: Spec, run_dir: Path, indices: list[int], threads: int = 0) -> list[ClosedLoopEpisode]:
    """Episodes `indices` in this process: one env, one engine (worker entry point)."""
    from unifs.envs import make_env
    from unifs.model import InferenceEngine

    if threads:
        torch.set_num_threads(threads)
    device = pick_device(spec.train.device)
    policy, normalizer = load_trained(spec, run_dir, device)
    engine = InferenceEngine(policy, spec.inference_intervals(), capture=spec.eval.capture)
    suite_task, init_states = episode_plan(spec, indices)
    env = make_env(spec.task, suite_task)
    text_ids = policy.tokenize([env.instruction])[0]
    make_obs = lambda obs: to_observation(obs, spec.task.cameras, text_ids)  # noqa: E731
    max_steps = spec.eval.max_steps or spec.task.horizon
    try:
        return [run_episode(env, engine, normalizer, make_obs, cameras=spec.task.cameras, index=i, seed=spec.eval.seed + i, max_steps=max_steps,
                            exec_horizon=spec.eval.exec_horizon, keep_frames=i == 0 or i < spec.eval.videos, init_state=init_state)
                for i, init_state in zip(indices, init_states)]
    finally:
        env.close()


def to_observation(obs: dict, cameras: list[str], text_ids: torch.Tensor):
    """An env observation dict as the policy's single (no leading dims) Observation."""
    from unifs.model.inputs import Observation

    images = torch.from_numpy(np.stack([obs[c] for c in cameras]))
    return Observation(images, torch.from_numpy(obs["proprio"]), text_ids)


def run_all(spec: Spec, run_dir: Path) -> list[ClosedLoopEpisode]:
    indices = list(range(spec.eval.episodes))
    if is_suite(spec):
        return run_suite(spec, run_dir, indices)
    workers = max(1, min(spec.eval.workers, len(indices)))
    if workers == 1:
        return evaluate_episodes(spec, run_dir, indices)
    shards = [indices[w::workers] for w in range(workers)]
    threads = max(1, torch.get_num_threads() // workers)
    with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:  # one env per process
        parts = list(pool.map(evaluate_episodes, [spec] * workers, [run_dir] * workers, shards, [threads] * workers))
    return sorted((ep for part in parts for ep in part), key=lambda ep: ep.index)


def run_suite(spec: Spec, run_dir: Path, indices: list[int]) -> list[ClosedLoopEpisode]:
    """A LIBERO suite: the episodes of each task in a fresh spawned process (maxtasksperchild=1), up to
    eval.workers at a time; a second LIBERO env in one process can render wrong images."""
    from unifs.envs.libero_protocol import episodes_by_task

    shards = list(episodes_by_task(indices).values())
    workers = max(1, min(spec.eval.workers, len(shards)))
    threads = max(1, torch.get_num_threads() // workers)
    with get_context("spawn").Pool(workers, maxtasksperchild=1) as pool:
        parts = pool.starmap(evaluate_episodes, [(spec, run_dir, shard, threads) for shard in shards], chunksize=1)
    return sorted((ep for part in parts for ep in part), key=lambda ep: ep.index)


def schedule_speedup(spec: Spec, intervals: list[int]) -> float:
    """Full-step FLOPs over mean FLOPs per step of one cycle, counted on an untrained copy of the model."""
    from unifs.model import build_policy
    from unifs.model.flops import example_observation, group_flops, theoretical_speedup, unit_flops

    policy = build_policy(spec)
    per_group = group_flops(policy, unit_flops(policy, example_observation(policy, cams=len(spec.task.cameras))))
    return theoretical_speedup(per_group, intervals)


def git_commit() -> str:
    """HEAD, with "+dirty" when tracked files differ from it (the code that ran is not that commit)."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True, check=True)
        changed = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
                                 capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return "unknown (not a git checkout)"
    return head.stdout.strip() + ("+dirty" if changed.stdout.strip() else "")


def versions(spec: Spec) -> dict[str, str]:
    import unifs.envs  # noqa: F401  (picks MUJOCO_GL before robosuite is imported)
    import mujoco
    import robosuite

    found = {"torch": torch.__version__, "robosuite": robosuite.__version__, "mujoco": mujoco.__version__}
    if is_suite(spec):  # LIBERO results move with the simulator: pin all of it (SPEC section 9)
        found.update({name: metadata.version(name) for name in ("rpent-libero", "bddl")})
    return found


def evaluate(spec: Spec, run_dir: Path) -> Path:
    """Run spec.eval.episodes episodes and write RUN_DIR/eval/<label>/."""
    out = run_dir / "eval" / eval_label(spec)
    weights = weights_info(spec, run_dir)
    start = time.perf_counter()
    episodes = run_all(spec, run_dir)
    seconds = time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)  # only now: a failed evaluation leaves no empty directory
    intervals = spec.inference_intervals()
    meta = {
        "label": out.name, "run_dir": str(run_dir), "training_hash": training_hash(spec), "task": spec.task.name,
        "schedule": {"name": (spec.eval.schedule or spec.schedule.name) if spec.components.fsa else "none (FSA off)",
                     "intervals": intervals},
        "weights": weights, "untrained": spec.eval.untrained, "capture": spec.eval.capture,
        "eval_seconds": round(seconds, 1), "workers": spec.eval.workers,
        "exec_horizon": spec.eval.exec_horizon, "seed": spec.eval.seed, "max_steps": spec.eval.max_steps or spec.task.horizon,
        "components": {"fsa": spec.components.fsa, "lvi": spec.components.lvi, "mls": spec.components.mls},
        "theoretical_speedup": schedule_speedup(spec, intervals),
        "versions": versions(spec), "git_commit": git_commit(), "device": pick_device(spec.train.device).type,
    }
    if is_suite(spec):
        from unifs.envs.libero_protocol import protocol_summary

        meta["protocol"] = protocol_summary()
    write_latency_csv(out / "latency.csv", episodes)
    write_drift(out / "drift.npz", episodes, len(intervals))
    write_trace(out / "trace.npz", episodes[0], spec.task.cameras)
    for ep in episodes[: spec.eval.videos]:
        (out / "videos").mkdir(exist_ok=True)
        write_video(out / "videos" / f"episode_{ep.index:03d}_{'success' if ep.success else 'failure'}.mp4", ep)
    write_eval_json(out / "eval.json", eval_report(episodes, meta))
    return out
