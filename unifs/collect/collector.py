"""collect(spec): scripted-expert demos into the spec's demo file, resuming an interrupted run.

Attempt i runs episode seed collect.seed + i; the demos are the first `collect.episodes`
successful attempts in order, whatever the number of workers. Every finished attempt is kept
atomically in `<out>.partial/` (a demo file or a `.failed` marker), so an interrupted run resumes
where it stopped; the final file is assembled there and moved onto `<out>` with os.replace.
"""
from __future__ import annotations

from pathlib import Path

from tqdm import tqdm

from unifs.config import Spec
from unifs.envs import make_env, task_info
from unifs.errors import RunFailed, SpecError

from .assemble import finalize
from .attempts import max_attempts, ordered_results, run_attempt
from .partial import Partial, resumed_prefix
from .settings import check_collect_settings, dataset_path, fingerprint


def collect(spec: Spec, out: Path | None = None) -> Path:
    """Collect `spec.collect.episodes` successful demos into `out` (default: dataset_path(spec))."""
    out = Path(out or dataset_path(spec))
    if not task_info(spec.task.name).expert:
        raise SpecError(f"{out}: no such demo file, and task {spec.task.name} has no scripted expert to collect one; "
                        "download LIBERO's demo files (docs/tasks.md, LIBERO) and set data.path to one")
    if spec.collect.episodes < 1:
        raise SpecError(f"collect.episodes={spec.collect.episodes}: must be >= 1")
    if out.exists():
        check_collect_settings(out, spec, required=True)
        print(f"{out}: up to date ({spec.collect.episodes} demos)")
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
