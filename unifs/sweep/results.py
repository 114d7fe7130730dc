"""results.csv and results.md of a sweep, from the rows' eval.json files; a suite's row also has its
mean over tasks and one column per task (unifs.results_schema)."""
from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from unifs.atomic import atomic_write_text
from unifs.results_schema import PER_TASK_PREFIX, RESULTS_COLUMNS, per_task_column
from unifs.sweep.plan import Planned


def result_row(p: Planned) -> dict | None:
    path = p.eval_dir / "eval.json"
    if not path.is_file():
        return None
    ev = json.loads(path.read_text())
    lat = ev["latency_ms"]
    intervals = ev["schedule"]["intervals"]
    tasks = ev.get("per_task", {})
    suite = {per_task_column(t): round(v["success_rate"], 4) for t, v in tasks.items()} if len(tasks) > 1 else {}
    return {
        "row": p.row.axes.get("row", p.row.label), "label": p.row.label, "task": ev["task"],
        "train_seed": p.spec.train.seed, **{k: str(v).lower() for k, v in ev["components"].items()},
        "mls_weight": ev["components"].get("mls_weight", 1.0),  # evaluations from before the knob trained the mean
        "ffr_phase": p.spec.train.ffr_phase,
        "schedule": ev["schedule"]["name"], "intervals": "-".join(map(str, intervals)),
        "ratio": max(intervals) // min(intervals) if intervals else 0, "exec_horizon": ev["exec_horizon"], "episodes": ev["episodes"],
        "successes": sum(e["success"] for e in ev["per_episode"]), "success_rate": round(ev["success_rate"], 4),
        "mean_task_success_rate": round(ev.get("mean_task_success_rate", ev["success_rate"]), 4),
        **{f"latency_{k}_ms": round(lat[k], 3) for k in ("mean", "min", "max", "p50", "p95")},
        "theoretical_speedup": round(ev["theoretical_speedup"], 3),
        "train_minutes": minutes(ev["weights"].get("train_seconds")), "eval_minutes": minutes(ev.get("eval_seconds")),
        "training_hash": p.hash, "eval_dir": str(p.eval_dir), **refresh_columns(ev), **delay_columns(ev), **suite,
    }


def refresh_columns(ev: dict) -> dict:
    """The REFRESH_COLUMNS of an eval.json (blank where it predates eval.refresh)."""
    refresh = ev.get("refresh")
    if not refresh:
        return {"refresh": "", "flops_per_step": "", "drift_share": ""}
    return {"refresh": refresh["mode"], "flops_per_step": round(refresh["flops_per_step"]),
            "drift_share": round(refresh["drift_share"], 4)}


def delay_columns(ev: dict) -> dict:
    """The DELAY_COLUMNS of an eval.json (blank where it predates eval.delay)."""
    delay = ev.get("delay")
    if not delay:
        return {"delay": "", "delay_mean_steps": ""}
    return {"delay": delay["mode"], "delay_mean_steps": round(delay["mean_steps"], 3)}


def minutes(seconds: float | None) -> float | str:
    """Measured job time in minutes; blank where the file predates the field."""
    return "" if seconds is None else round(seconds / 60, 3)


def compute_summary(rows: list[dict]) -> str:
    """Measured compute of the evaluated rows: each training once (rows share trained runs)."""
    trainings = {r["training_hash"]: r["train_minutes"] for r in rows}
    train = [m for m in trainings.values() if m != ""]
    evals = [r["eval_minutes"] for r in rows if r["eval_minutes"] != ""]
    return (f"Measured compute: {sum(train):.1f} min of training ({len(train)} of {len(trainings)} trained runs "
            f"timed), {sum(evals):.1f} min of evaluation ({len(evals)} of {len(rows)} rows timed).")


def write_results(out_dir: Path, planned: list[Planned]) -> list[dict]:
    rows = [r for r in (result_row(p) for p in planned) if r]
    per_task = list(dict.fromkeys(k for r in rows for k in r if k.startswith(PER_TASK_PREFIX)))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, [*RESULTS_COLUMNS, *per_task], restval="", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(out_dir / "results.csv", buf.getvalue())
    atomic_write_text(out_dir / "results.md", markdown(rows, len(planned)))
    return rows


def per_task_text(r: dict) -> str:
    return ", ".join(f"{k[len(PER_TASK_PREFIX):]} {100 * v:.0f}%" for k, v in r.items() if k.startswith(PER_TASK_PREFIX))


def markdown(rows: list[dict], planned: int) -> str:
    head = ("| label | task | schedule | episodes | success | task mean | per task | latency mean (ms) | p95 (ms) | "
            "theor. speedup |")
    lines = [f"{len(rows)} of {planned} rows evaluated.", "", head, "|" + "---|" * 10]
    for r in rows:
        lines.append(f"| {r['label']} | {r['task']} | {r['schedule']} ({r['intervals']}) | {r['episodes']} | "
                     f"{100 * r['success_rate']:.1f}% | {100 * r['mean_task_success_rate']:.1f}% | {per_task_text(r)} | "
                     f"{r['latency_mean_ms']:.2f} | {r['latency_p95_ms']:.2f} | {r['theoretical_speedup']:.2f} |")
    if rows:
        lines += ["", compute_summary(rows)]
    return "\n".join(lines) + "\n"
