"""results.csv and results.md of a sweep, from the rows' eval.json files."""
from __future__ import annotations

import csv
import io
import json
from pathlib import Path

from unifs.atomic import atomic_write_text
from unifs.sweep.plan import Planned

COLUMNS = ["row", "label", "task", "train_seed", "fsa", "lvi", "mls", "schedule", "intervals", "ratio",
           "exec_horizon", "episodes", "successes", "success_rate", "latency_mean_ms", "latency_min_ms",
           "latency_max_ms", "latency_p50_ms", "latency_p95_ms", "theoretical_speedup", "training_hash", "eval_dir"]


def result_row(p: Planned) -> dict | None:
    path = p.eval_dir / "eval.json"
    if not path.is_file():
        return None
    ev = json.loads(path.read_text())
    lat = ev["latency_ms"]
    intervals = ev["schedule"]["intervals"]
    return {
        "row": p.row.axes.get("row", p.row.label), "label": p.row.label, "task": ev["task"],
        "train_seed": p.spec.train.seed, **{k: str(v).lower() for k, v in ev["components"].items()},
        "schedule": ev["schedule"]["name"], "intervals": "-".join(map(str, intervals)),
        "ratio": max(intervals) // min(intervals), "exec_horizon": ev["exec_horizon"], "episodes": ev["episodes"],
        "successes": sum(e["success"] for e in ev["per_episode"]), "success_rate": round(ev["success_rate"], 4),
        **{f"latency_{k}_ms": round(lat[k], 3) for k in ("mean", "min", "max", "p50", "p95")},
        "theoretical_speedup": round(ev["theoretical_speedup"], 3), "training_hash": p.hash, "eval_dir": str(p.eval_dir),
    }


def write_results(out_dir: Path, planned: list[Planned]) -> list[dict]:
    rows = [r for r in (result_row(p) for p in planned) if r]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(out_dir / "results.csv", buf.getvalue())
    atomic_write_text(out_dir / "results.md", markdown(rows, len(planned)))
    return rows


def markdown(rows: list[dict], planned: int) -> str:
    head = "| label | task | schedule | episodes | success | latency mean (ms) | p95 (ms) | theor. speedup |"
    lines = [f"{len(rows)} of {planned} rows evaluated.", "", head, "|" + "---|" * 8]
    for r in rows:
        lines.append(f"| {r['label']} | {r['task']} | {r['schedule']} ({r['intervals']}) | {r['episodes']} | "
                     f"{100 * r['success_rate']:.1f}% | {r['latency_mean_ms']:.2f} | {r['latency_p95_ms']:.2f} | "
                     f"{r['theoretical_speedup']:.2f} |")
    return "\n".join(lines) + "\n"
