"""collect(spec): scripted-expert demos into the spec's demo files, resuming an interrupted run.

A single task collects one file; a suite one file per task, `<data.folder>/<task name>_demo.hdf5`
(LIBERO's layout), each with its task's instruction, on the same seeds (the suites' tasks that
share a scene distribution then see the same scenes). Attempt i runs episode seed collect.seed + i;
a file's demos are the first `collect.episodes` successful attempts in order, whatever the number
of workers. Every finished attempt is kept atomically in `<out>.partial/` (a demo file or a
`.failed` marker), so an interrupted run resumes where it stopped; the final file is assembled
there and moved onto `<out>` with os.replace.
"""
from __future__ import annotations

from pathlib import Path

from tqdm import tqdm

from unifs.config import Spec
from unifs.envs import TaskEnv, make_env, task_info
from unifs.errors import RunFailed, SpecError

from .assemble import finalize
from .attempts import max_attempts, ordered_results, run_attempt
from .partial import Partial, resumed_prefix
from .settings import DemoFile, check_collect_settings, check_collectable, demo_files, fingerprint


def collect(spec: Spec, out: Path | None = None) -> list[Path]:
    """Collect `spec.collect.episodes` successful demos into `out`, or into each of the spec's demo
    files (`demo_files`: a suite's folder holds one per task)."""
    if spec.collect.episodes < 1:
        raise SpecError(f"collect.episodes={spec.collect.episodes}: must be >= 1")
    files = [DemoFile(Path(out))] if out is not None else demo_files(spec)
    check_collectable(spec, files)
    shared: list[TaskEnv] = []  # one env serves every task of a robosuite suite (env.select)
    try:
        return [collect_file(spec, f.path, f.suite_task, shared) for f in files]
    finally:
        for env in shared:
            env.close()


def collect_file(spec: Spec, out: Path, suite_task: int | None, shared: list[TaskEnv]) -> Path:
    """One demo file: of suite task `suite_task`, or of the spec's single task (None). The env, made
    for the first file that needs one and kept in `shared`, fails early on an unknown task or camera,
    before any worker starts."""
    info = task_info(spec.task.name)
    if info.suite and suite_task is None:
        raise SpecError(f"{out}: task {spec.task.name} is a suite; it collects one file per task into data.folder "
                        "(leave data.path and collect.out empty for its default folder)", "collect.out")
    name = info.tasks[suite_task].name if info.suite else ""
    if out.exists():
        check_collect_settings(out, spec, required=True, suite_task=name)
        print(f"{out}: up to date ({spec.collect.episodes} demos)")
        return out
    k = suite_task or 0
    if not shared:
        shared.append(make_env(spec.task, k))
    env = shared[0]
    env.select(k)
    partial = Partial(out, fingerprint(spec, name))
    known = partial.known()
    need, workers = spec.collect.episodes, spec.collect.workers
    wins: list[int] = []
    prefix = resumed_prefix(known)
    resumed = min(need, sum(known[i] for i in range(prefix)))
    bar = tqdm(total=need, initial=resumed, desc=f"collect {name or spec.task.name}", unit="demo", dynamic_ncols=True)
    results = ordered_results(known, lambda i: run_attempt(env, spec, partial, i), max_attempts(spec), workers,
                              spec, partial, k)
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
    if len(wins) < need:
        raise RunFailed(f"only {len(wins)} of {need} episodes succeeded in {max_attempts(spec)} attempts "
                           f"(collect.max_attempts); finished attempts are kept in {partial.dir}")
    finalize(out, partial, wins, spec, env.instruction, env, name)
    print(f"{out}: {need} demos ({max(wins) + 1} attempts)")
    return out
