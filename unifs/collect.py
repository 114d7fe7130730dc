"""Collect scripted-expert demonstrations into the robomimic/LIBERO HDF5 layout.

    python -m unifs.collect experiments/unifs.yaml collect.episodes=100
    python -m unifs.collect task=lift collect.episodes=100 collect.out=data/lift.hdf5   (base spec: experiments/unifs.yaml)

Attempt i runs episode seed collect.seed + i; the demos are the first `collect.episodes`
successful attempts in order, whatever the number of workers. Every finished attempt is kept
atomically in `<out>.partial/` (a demo file or a `.failed` marker), so an interrupted run resumes
where it stopped; the final file is assembled there and moved onto `<out>` with os.replace.
"""
from __future__ import annotations

import json
import multiprocessing
import shutil
import sys
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Callable, Iterator, Sequence

import h5py
import numpy as np
from tqdm import tqdm

from unifs.atomic import atomic_path, atomic_write_json, atomic_write_text
from unifs.cli import run_main, spec_parser, with_default_spec
from unifs.config import Spec, load_spec
from unifs.data.layout import UPRIGHT, demo_names, write_episode
from unifs.data.normalize import ActionNormalizer
from unifs.data.settings import collect_settings, dataset_path, fingerprint
from unifs.envs import TaskEnv, make_env, task_info
from unifs.envs.rollout import expert_episode
from unifs.errors import RunFailed, SpecError


def max_attempts(spec: Spec) -> int:
    return spec.collect.max_attempts or 2 * spec.collect.episodes + 10


class Partial:
    """`<out>.partial/`: collect.json (the fingerprint) and one result file per finished attempt."""

    def __init__(self, out: Path, fp: dict):
        self.dir = out.with_name(out.name + ".partial")
        self.dir.mkdir(parents=True, exist_ok=True)
        meta = self.dir / "collect.json"
        if meta.is_file():
            old = json.loads(meta.read_text())
            if old != fp:
                diff = [k for k in fp if old.get(k) != fp[k]]
                raise SpecError(f"{self.dir}: an unfinished collection with other settings ({', '.join(diff)}) is "
                                "there; rerun with the same settings to resume it, or delete the folder")
        else:
            atomic_write_json(meta, fp)

    def demo_file(self, i: int) -> Path:
        return self.dir / f"attempt_{i:06d}.h5"

    def fail_file(self, i: int) -> Path:
        return self.dir / f"attempt_{i:06d}.failed"

    def known(self) -> dict[int, bool]:
        """Attempt index -> success, for every attempt already finished."""
        out = {int(p.stem.split("_")[1]): True for p in self.dir.glob("attempt_*.h5")}
        out.update({int(p.stem.split("_")[1]): False for p in self.dir.glob("attempt_*.failed")})
        return out


def resumed_prefix(known: dict[int, bool]) -> int:
    """How many attempts 0, 1, ... are finished already."""
    n = 0
    while n in known:
        n += 1
    return n


def run_attempt(env: TaskEnv, spec: Spec, partial: Partial, i: int) -> bool:
    """Run attempt i and store its result in the partial folder; True on success."""
    ep = expert_episode(env, spec.collect.seed + i, spec.collect.noise, steps_after_success=spec.collect.steps_after_success,
                        grasp_steps=spec.collect.grasp_steps)
    if ep.success:
        with atomic_path(partial.demo_file(i)) as tmp, h5py.File(tmp, "w") as f:
            write_episode(f.create_group("demo"), ep, spec.task.cameras)
    else:
        atomic_write_text(partial.fail_file(i), f"no success within {ep.steps} steps\n")
    return ep.success


# --- worker processes (one env each) ----------------------------------------------------------
_WORKER: dict = {}


def _init_worker(spec: Spec, partial: Partial) -> None:
    _WORKER.update(env=make_env(spec.task), spec=spec, partial=partial)


def _worker_attempt(i: int) -> bool:
    return run_attempt(_WORKER["env"], _WORKER["spec"], _WORKER["partial"], i)


def ordered_results(known: dict[int, bool], run: Callable[[int], bool], limit: int, workers: int,
                    spec: Spec, partial: Partial) -> Iterator[tuple[int, bool]]:
    """(i, success) for i = 0, 1, ... < limit in order; finished attempts are not rerun."""
    if workers <= 1:
        for i in range(limit):
            yield i, known[i] if i in known else run(i)
        return
    ctx = multiprocessing.get_context("spawn")  # no GL or MuJoCo state inherited by the workers
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init_worker, initargs=(spec, partial))
    futures: dict[int, Future] = {}
    submitted = 0
    try:
        for i in range(limit):
            while submitted < min(limit, i + 2 * workers):  # keep every worker busy, look ahead a little
                if submitted not in known:
                    futures[submitted] = pool.submit(_worker_attempt, submitted)
                submitted += 1
            yield i, known[i] if i in known else futures.pop(i).result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def finalize(out: Path, partial: Partial, attempts: list[int], spec: Spec, instruction: str, env: TaskEnv) -> None:
    """Assemble the demos of `attempts` (in order) into `out`, atomically, then drop the partial folder."""
    with atomic_path(out) as tmp, h5py.File(tmp, "w") as f:
        data = f.create_group("data")
        actions = []
        for k, i in enumerate(attempts):
            with h5py.File(partial.demo_file(i), "r") as src:
                src.copy(src["demo"], data, name=f"demo_{k}")
                actions.append(src["demo/actions"][()])
        stats = ActionNormalizer.fit(np.concatenate(actions))
        data.attrs.update(dataset_attrs(spec, instruction, env, sum(len(a) for a in actions), stats))
    shutil.rmtree(partial.dir)


def dataset_attrs(spec: Spec, instruction: str, env: TaskEnv, total: int, stats: ActionNormalizer) -> dict:
    env_kwargs = {**env.env_kwargs, "camera_names": spec.task.cameras, "camera_heights": spec.task.camera_size,
                  "camera_widths": spec.task.camera_size, "controller": "BASIC (arm OSC_POSE delta, GRIP)"}
    problem = {"problem_name": spec.task.name, "domain_name": "unifs", "language_instruction": instruction}
    return {
        "env_name": env.info.env_name,
        "problem_info": json.dumps(problem),
        "env_args": json.dumps({"env_name": env.info.env_name, "type": 1, "env_kwargs": env_kwargs}),
        "total": total,
        "num_demos": spec.collect.episodes,
        "tag": "unifs",
        "macros_image_convention": UPRIGHT,
        "action_stats": json.dumps(stats.to_dict()),
        "unifs_collect": json.dumps(collect_settings(spec)),
    }


def check_existing(out: Path, spec: Spec) -> None:
    """An existing output is accepted only when it was collected with the same settings."""
    try:
        with h5py.File(out, "r") as f:
            made = json.loads(f["data"].attrs["unifs_collect"])
            count = len(demo_names(f["data"]))
    except (OSError, KeyError, json.JSONDecodeError) as err:
        raise SpecError(f"{out}: exists but is not a unifs demo file ({err}); remove it or choose collect.out") from None
    want = collect_settings(spec)
    if made != want:
        diff = [k for k in want if made.get(k) != want[k]]
        raise SpecError(f"{out}: exists with other settings ({', '.join(diff)}); remove it or choose collect.out")
    print(f"{out}: up to date ({count} demos)")


def collect(spec: Spec, out: Path | None = None) -> Path:
    """Collect `spec.collect.episodes` successful demos into `out` (default: dataset_path(spec))."""
    out = Path(out or dataset_path(spec))
    if not task_info(spec.task.name).expert:
        raise SpecError(f"{out}: no such demo file, and task {spec.task.name} has no scripted expert to collect one; "
                        "download LIBERO's demo files (docs/tasks.md, LIBERO) and set data.path to one")
    if spec.collect.episodes < 1:
        raise SpecError(f"collect.episodes={spec.collect.episodes}: must be >= 1")
    if out.exists():
        check_existing(out, spec)
        return out
    env = make_env(spec.task)  # fails early on an unknown task or camera, before any worker starts
    partial = Partial(out, fingerprint(spec))
    known = partial.known()
    need, workers = spec.collect.episodes, spec.collect.workers
    wins: list[int] = []
    prefix = resumed_prefix(known)
    resumed = min(need, sum(known[i] for i in range(prefix)))
    bar = tqdm(total=need, initial=resumed, desc=f"collect {spec.task.name}", unit="demo", dynamic_ncols=True)
    results = ordered_results(known, lambda i: run_attempt(env, spec, partial, i), max_attempts(spec), workers,
                              spec, partial)
    try:
        for i, ok in results:
            wins += [i] if ok else []
            bar.set_postfix(tried=i + 1, failed=i + 1 - len(wins), refresh=False)
            bar.update(1 if ok and i >= prefix else 0)  # resumed demos are in `initial`, not in the ETA
            if len(wins) == need:
                break
    finally:
        results.close()
        bar.close()
        env.close()
    if len(wins) < need:
        raise RunFailed(f"only {len(wins)} of {need} episodes succeeded in {max_attempts(spec)} attempts "
                           f"(collect.max_attempts); finished attempts are kept in {partial.dir}")
    finalize(out, partial, wins, spec, env.instruction, env)
    print(f"{out}: {need} demos ({max(wins) + 1} attempts)")
    return out


def parse_args(argv: Sequence[str]) -> tuple[str, list[str]]:
    parser = spec_parser("python -m unifs.collect", "Collect scripted-expert demos (HDF5) for a spec's task. "
                         "EXPERIMENT may be left out (first argument an override): experiments/unifs.yaml.")
    args = parser.parse_args(with_default_spec(argv))
    return args.experiment, args.overrides


def main(argv: Sequence[str] | None = None) -> int:
    experiment, overrides = parse_args(sys.argv[1:] if argv is None else argv)
    spec = load_spec(experiment, overrides)
    try:
        collect(spec)
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished demos are kept in {dataset_path(spec)}.partial; "
              "run the same command again to resume", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    run_main(main)
