"""python -m unifs.sweep sweeps/NAME.yaml [key=value ...] [--jobs N] [--rows GLOB] [--dry-run] [--launcher local|slurm] [--runs-dir runs] [--out DIR]

Prints the plan (every job, what it trains or evaluates, the demos it collects first, the expected
wall time from the job times of runs already measured), trains what is missing, evaluates every row
(each as soon as its training has finished), and writes results.{csv,md} and the analysis tables and
plots into sweeps_out/NAME/ (--out DIR).
Trained runs live in runs/<training hash>, the same directory `make run` and `python -m unifs.train`
use, and are shared across sweeps; a rerun redoes nothing finished. Exits 1 when any job failed (the
others still run).
"""
from __future__ import annotations

import argparse
import math
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Sequence

from unifs.cli import INTERRUPTED, run_main
from unifs.sweep.estimate import forecast
from unifs.sweep.expand import load_sweep
from unifs.sweep.launch import launcher_of
from unifs.sweep.plan import Job, describe, jobs_of, plan_rows, select_rows
from unifs.sweep.results import write_results
from unifs.sweep.schedule import Schedule


class Progress:
    """Prints one line per finished job with overall progress and an ETA: for each kind (train, eval),
    the waves of `parallel` jobs left times the mean time of that kind's finished jobs (kinds take very
    different times). parallel=0: every job at once (a cluster)."""

    def __init__(self, jobs: Sequence[Job], parallel: int = 1):
        self.parallel = parallel
        self.left = Counter(j.kind for j in jobs)
        self.total, self.finished, self.failed = len(jobs), 0, []
        self.seconds: dict[str, list[float]] = {}

    def __call__(self, job: Job, rc: int, seconds: float) -> None:
        self.finished += 1
        self.left[job.kind] -= 1
        self.seconds.setdefault(job.kind, []).append(seconds)
        if rc != 0:
            self.failed.append(job)
        print(f"[{self.finished}/{self.total}] {job.kind} {job.name}: {outcome(job, rc)} in {seconds:.0f} s; {self.eta()}", flush=True)

    def eta(self) -> str:
        waves = lambda n: math.ceil(n / self.parallel) if self.parallel else 1  # noqa: E731
        timed = sum(waves(n) * sum(self.seconds[k]) / len(self.seconds[k]) for k, n in self.left.items() if n and k in self.seconds)
        untimed = [f"{n} {k}" for k, n in self.left.items() if n and k not in self.seconds]
        return f"ETA for the rest {timed / 60:.1f} min" + (f" + {', '.join(untimed)} not yet timed" if untimed else "")


# run_main's exit for Ctrl-C/SIGTERM, and Popen's -N for a job ended by SIGINT/SIGTERM before its handler
STOPPED = {INTERRUPTED, -signal.SIGINT, -signal.SIGTERM}


def outcome(job: Job, rc: int) -> str:
    """ok; stopped (Ctrl-C or SIGTERM: a training kept its checkpoint, a rerun resumes); or FAILED,
    which includes any other signal (SIGKILL from the out-of-memory killer saves nothing)."""
    if rc == 0:
        return "ok"
    if rc in STOPPED:
        return f"stopped (exit {rc}), resumable: rerun the sweep; log: {job.log}"
    return f"FAILED (exit {rc}), log: {job.log}"


def run_analysis(out_dir: Path, rows: list[dict]) -> list[str]:
    """The sweep's tables and plots, where the results have what they need; returns the analyses that failed."""
    commands = []
    cells = [(r["row"], r["task"], r["train_seed"]) for r in rows]
    components = {(r["fsa"], r["lvi"], r["mls"], r["mls_weight"], r["ffr_phase"]) for r in rows}
    if len(components) > 1 and len(set(cells)) == len(cells):  # rows differ in components, one result per cell
        commands.append("analysis.ablation_table")
    adaptive = any(r.get("refresh") in ("drift", "random") for r in rows)  # eval.refresh beside fixed schedules
    if len(components) == 1 and len({r["ratio"] for r in rows}) > 1 and not adaptive:  # one method, several schedules
        commands.append("analysis.freq_ratio")
    if adaptive and len({r["task"] for r in rows}) == 1:
        commands.append("analysis.frontier")
    if len(rows) > len({(r["task"], r["train_seed"]) for r in rows}):  # rows to compare on the same episodes
        commands.append("analysis.paired")
    failed = []
    for module in commands:
        proc = subprocess.run([sys.executable, "-m", module, str(out_dir)], capture_output=True, text=True)
        if proc.returncode != 0:
            print(f"{module} FAILED (exit {proc.returncode}): {proc.stderr.strip()}\n"
                  f"  rerun it alone: python -m {module} {out_dir}", file=sys.stderr)
            failed.append(module)
    return failed


def planned_parallel(sweep, args: argparse.Namespace) -> int:
    """Jobs at once for the estimate (0: a cluster runs them all together), without starting a launcher."""
    if (args.launcher or (sweep.launcher or {}).get("kind", "local")) == "slurm":
        return 0
    jobs = args.jobs or (sweep.launcher or {}).get("jobs", 1)
    return jobs if isinstance(jobs, int) and not isinstance(jobs, bool) and jobs > 0 else 1


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m unifs.sweep", description=__doc__.split("\n\n")[1])
    parser.add_argument("sweep", help="sweep file, e.g. sweeps/freq_ratio.yaml")
    parser.add_argument("overrides", nargs="*", metavar="key=value",
                        help="overrides applied to every row after its own (e.g. eval.seed=110000 eval.episodes=100); "
                             "give --out DIR to keep these results apart from the sweep's usual ones")
    parser.add_argument("--jobs", type=int, default=None, help="parallel local jobs (default: launcher.jobs or 1)")
    parser.add_argument("--dry-run", action="store_true", help="print the plan and exit")
    parser.add_argument("--launcher", choices=["local", "slurm"], default=None)
    parser.add_argument("--runs-dir", default="runs", help="the trained runs, one directory per training hash (default: runs)")
    parser.add_argument("--rows", action="append", default=[], metavar="GLOB",
                        help="run only the rows whose label matches (e.g. 'baseline/lift/*'; repeatable): a segment of a "
                             "long sweep; results.csv still lists every row evaluated so far")
    parser.add_argument("--out", metavar="DIR", help="output directory of this sweep's results (default: sweeps_out/NAME/)")
    args = parser.parse_intermixed_args(argv)
    started = time.time()
    sweep = load_sweep(args.sweep, args.overrides)
    runs_root = Path(args.runs_dir)
    planned = plan_rows(sweep, runs_root)
    trains, evals = jobs_of(sweep, select_rows(planned, args.rows))
    out_dir = Path(args.out) if args.out else Path("sweeps_out") / sweep.name
    per_job, summary = forecast(trains, evals, planned_parallel(sweep, args), runs_root)
    chosen = f", {len(evals)} chosen by --rows" if args.rows else ""
    print(f"sweep {sweep.name}: {len(sweep.rows)} rows{chosen} ({args.sweep})\n{describe(trains, evals, per_job)}\n{summary}\n"
          f"results: {out_dir / 'results.csv'} and results.md; tables and plots in {out_dir / 'analysis'}/", flush=True)
    if args.dry_run:
        return 0
    out_dir.mkdir(parents=True, exist_ok=True)
    launcher = launcher_of(sweep.launcher, args.launcher, args.jobs, out_dir)
    schedule = Schedule([j for j in trains if not j.done], [j for j in evals if not j.done])
    progress = Progress([j for j in trains + evals if not j.done], launcher.parallel)
    try:
        launcher.run(schedule, progress)
    finally:  # a stopped sweep still writes the rows evaluated so far
        rows = write_results(out_dir, planned)
    failed_analyses = run_analysis(out_dir, rows)
    skipped = len(schedule.skipped)
    print(f"results: {out_dir / 'results.csv'} ({len(rows)} of {len(planned)} rows); "
          f"this run took {(time.time() - started) / 60:.1f} min")
    if progress.failed or skipped:
        print(f"{len(progress.failed)} job(s) failed, {skipped} evaluation(s) skipped:", file=sys.stderr)
        for j in progress.failed:
            print(f"  {j.kind} {j.name}: see {j.log}", file=sys.stderr)
        return 1
    return 1 if failed_analyses else 0  # results.csv is complete; the failed analysis is named above


if __name__ == "__main__":
    run_main(main)
