"""The columns of a sweep's results.csv, in file order: written by unifs.sweep.results, read by
analysis (which imports this module, not the sweep runner)."""

RESULTS_COLUMNS = (
    "row", "label", "task", "train_seed", "fsa", "lvi", "mls", "schedule", "intervals", "ratio", "exec_horizon",
    "episodes", "successes", "success_rate", "latency_mean_ms", "latency_min_ms", "latency_max_ms", "latency_p50_ms",
    "latency_p95_ms", "theoretical_speedup", "train_minutes", "eval_minutes", "training_hash", "eval_dir",
)
TIMING_COLUMNS = ("train_minutes", "eval_minutes")  # added after the first sweeps: files without them still read
REQUIRED_COLUMNS = tuple(c for c in RESULTS_COLUMNS if c not in TIMING_COLUMNS)  # what a reader may insist on
