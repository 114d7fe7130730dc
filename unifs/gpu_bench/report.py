"""The bench's targets, the paper's figures beside ours, and the Markdown table.

Paper figures: "UniFS: Unified Fast-to-Slow Hierarchical Architecture for Vision-Language-Action
Models" (Sun et al.) reports these GPU latencies without naming the card.
"""
from __future__ import annotations

PAPER = {"full_ms": 32.6, "mean_ms": 17.8, "fastest_ms": 12.3, "vla_adapter_ms": 36.5}
TARGETS = {"mean_vs_baseline": 0.5, "efficiency": 0.9, "captured_mean_ms": 10.0}


def run_key(model: str, dtype: str, capture: str) -> str:
    """'unifs-bf16-eager', 'baseline-fp32-graphs', ...: capture 'none' is the eager engine."""
    return f"{model}-{dtype}-{'eager' if capture == 'none' else capture}"


def target(name: str, value: float | None, threshold: float, passed: bool | None, where: str, gpu: bool) -> dict:
    return {"target": name, "value": value, "threshold": threshold, "passed": passed, "measured_on": where,
            "judged": gpu and passed is not None}


def at_most(value: float | None, limit: float) -> bool | None:
    return None if value is None else bool(value <= limit)


def best_captured(runs: dict) -> tuple[str, dict | None]:
    """(key, run) of UniFS's fastest captured bf16 run by mean step; ('', None) without one."""
    captured = {k: r for k, r in runs.items() if k.startswith("unifs-bf16-") and r["capture"] != "none" and "error" not in r}
    if not captured:
        return "", None
    key = min(captured, key=lambda k: captured[k]["mean_ms"])
    return key, captured[key]


def targets(runs: dict, gpu: bool) -> list[dict]:
    """The issue's three targets, on bf16 runs (value and passed None where the runs are missing).
    `judged` is False off a GPU: a CPU smoke run checks the code path, not the targets."""
    unifs, base = runs.get(run_key("unifs", "bf16", "none")), runs.get(run_key("baseline", "bf16", "none"))
    ratio = unifs["mean_ms"] / base["full_ms"] if unifs and base else None
    efficiency = unifs["efficiency"] if unifs else None
    key, captured = best_captured(runs)
    captured_mean = captured["mean_ms"] if captured else None
    return [
        target("UniFS mean step <= 0.5 x baseline full step (bf16, eager)", ratio, TARGETS["mean_vs_baseline"],
               at_most(ratio, TARGETS["mean_vs_baseline"]), "unifs-bf16-eager / baseline-bf16-eager", gpu),
        target("eager efficiency >= 0.9 (bf16)", efficiency, TARGETS["efficiency"],
               None if efficiency is None else bool(efficiency >= TARGETS["efficiency"]), "unifs-bf16-eager", gpu),
        target("captured mean step <= 10 ms (bf16)", captured_mean, TARGETS["captured_mean_ms"],
               at_most(captured_mean, TARGETS["captured_mean_ms"]), key or "no captured bf16 run", gpu),
    ]


def cell(value, digits: int = 2) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}e}" if value and abs(value) < 10 ** -digits else f"{value:.{digits}f}"
    return str(value)


def run_cell(run: dict | None, field: str) -> str:
    if run is None:
        return "–"
    return "failed (error in the JSON)" if "error" in run else cell(run.get(field))


def verdict(t: dict) -> str:
    if t["passed"] is None:
        return "not measured"
    word = "pass" if t["passed"] else "fail"
    return f"**{word}**" if t["judged"] else f"({word}; not a GPU run, not judged)"


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header), *("| " + " | ".join(r) + " |" for r in rows)]


UNIFS_ROWS = [("full step (ms)", "full_ms", "full_ms"), ("mean step over the cycle (ms)", "mean_ms", "mean_ms"),
              ("fastest step (ms)", "fastest_ms", "fastest_ms"), ("slowest step (ms)", "slowest_ms", None),
              ("p50 step (ms)", "p50_ms", None), ("p90 step (ms)", "p90_ms", None),
              ("measured speedup (×)", "measured_speedup", None), ("theoretical speedup (×)", "theoretical_speedup", None),
              ("efficiency", "efficiency", None), ("full step TFLOP/s", "full_tflops", None),
              ("peak memory (MiB)", "peak_memory_mib", None), ("max \\|captured − eager\\|", "max_abs_diff_vs_eager", None)]
BASELINE_ROWS = [("baseline (FSA off) full step (ms)", "full_ms", "vla_adapter_ms"), ("baseline p90 step (ms)", "p90_ms", None),
                 ("baseline peak memory (MiB)", "peak_memory_mib", None)]


COLUMN_ORDER = ("bf16", "fp32", "eager", "graphs", "compile")


def columns(runs: dict, model: str) -> list[str]:
    """The model's run keys, bf16 before fp32, eager before captured."""
    keys = [k for k in runs if k.startswith(model + "-")]
    return sorted(keys, key=lambda k: [COLUMN_ORDER.index(part) for part in k.split("-")[1:]])


def results_table(result: dict) -> list[str]:
    runs = result["runs"]
    keys = columns(runs, "unifs")
    base_by_column = {k: runs.get(k.replace("unifs-", "baseline-", 1)) for k in keys}
    rows = [[label, cell(PAPER.get(paper)) if paper else "–", *(run_cell(runs[k], field) for k in keys)]
            for label, field, paper in UNIFS_ROWS]
    rows += [[label, cell(PAPER.get(paper)) if paper else "–", *(run_cell(base_by_column[k], field) for k in keys)]
             for label, field, paper in BASELINE_ROWS]
    header = ["batch 1", "paper (card not named; baseline = VLA-Adapter)", *(k.replace("unifs-", "", 1) for k in keys)]
    return table(header, rows)


def machine_line(m: dict) -> str:
    card = (f"driver, max SM clock, power limit: {m['nvidia_smi']}; CUDA {m['cuda']}" if m["device"] == "cuda"
            else f"{m['name']}, {m['torch_threads']} torch threads")
    return f"{card}; torch {m['torch']}, transformers {m['transformers']}, python {m['python']}; commit {m['git_commit']}"


def markdown(result: dict) -> str:
    p = result["protocol"]
    smoke = [] if result["mode"] == "gpu" else [
        f"**{result['mode']} run** (model={result['model']}): it checks that every code path of the bench runs; its "
        "numbers and verdicts say nothing about a GPU.", ""]
    lines = [
        f"# GPU bench: {result['device_name']}, model={result['model']}", "", *smoke,
        f"{result['started_utc']}; {machine_line(result['machine'])}; bench wall {result['wall_s']:.0f} s.", "",
        f"Intervals {result['intervals']}, {result['patterns']} groups-ran patterns; a step = {p['step']}; "
        f"{p['warmup_cycles']} warm-up and {p['cycles']} timed cycles, {p['full_per_cycle']} full steps interleaved per cycle. "
        "Columns: dtype-capture (eager = no capture).", "",
        *results_table(result), "",
        f"max |engine − FFR training forward|, fp32, {result['exactness']['positions']} positions: "
        f"{cell(result['exactness']['max_abs_diff_engine_ffr_fp32'])}", "",
    ]
    if result.get("train"):
        t = result["train"]
        lines += table(["training step", "batch", "median ms", "peak memory (MiB)", "losses finite"],
                       [[t["precision"], f"{t['batch'][0]} × {t['batch'][1]}", cell(t["step_ms"]),
                         cell(t["peak_memory_mib"]), str(t["finite"])]]) + [""]
    lines += table(["target", "value", "threshold", "runs", "result"],
                   [[t["target"], cell(t["value"]), cell(t["threshold"]), t["measured_on"], verdict(t)]
                    for t in result["targets"]])
    return "\n".join(lines) + "\n"
