"""The columns of a sweep's results.csv, in file order: written by unifs.sweep.results, read by
analysis (which imports this module, not the sweep runner).

After the fixed columns come one per suite task seen in the sweep, `success_rate:<task name>`
(blank in the rows of other tasks), in first-seen order: with `mean_task_success_rate` (the mean
over a suite's tasks; a single task's success rate) they give the paper's Table 1 columns.
"""

RESULTS_COLUMNS = (
    "row", "label", "task", "train_seed", "fsa", "lvi", "mls", "mls_weight", "ffr_phase", "schedule", "intervals", "ratio",
    "exec_horizon", "episodes", "successes", "success_rate", "mean_task_success_rate", "latency_mean_ms", "latency_min_ms",
    "latency_max_ms", "latency_p50_ms", "latency_p95_ms", "theoretical_speedup", "train_minutes", "eval_minutes",
    "training_hash", "eval_dir", "refresh", "flops_per_step", "drift_share", "delay", "delay_mean_steps",
)
PER_TASK_PREFIX = "success_rate:"  # + a suite task's name: that task's success rate in the row's evaluation
TIMING_COLUMNS = ("train_minutes", "eval_minutes")  # added after the first sweeps: files without them still read
SUITE_COLUMNS = ("mean_task_success_rate",)  # added with suites: files without it still read
# added with eval.refresh (eval.json's `refresh`): the mode, the mean FLOPs per step of the groups that ran
# (with the drift comparisons'), and the share of slow-group refreshes that drift triggered
REFRESH_COLUMNS = ("refresh", "flops_per_step", "drift_share")
# added with eval.delay (eval.json's `delay`): the mode and the mean env steps that passed per prediction
DELAY_COLUMNS = ("delay", "delay_mean_steps")
# added with components.mls_weight (eval.json's components): blank in files from before it, which trained the mean (1)
MLS_WEIGHT_COLUMNS = ("mls_weight",)
# added with train.ffr_phase (the row's resolved spec): blank in files from before it, which trained at phase zero
FFR_PHASE_COLUMNS = ("ffr_phase",)
LATER_COLUMNS = (TIMING_COLUMNS + SUITE_COLUMNS + REFRESH_COLUMNS + DELAY_COLUMNS + MLS_WEIGHT_COLUMNS
                 + FFR_PHASE_COLUMNS)
REQUIRED_COLUMNS = tuple(c for c in RESULTS_COLUMNS if c not in LATER_COLUMNS)  # what a reader may insist on


def per_task_column(task: str) -> str:
    return PER_TASK_PREFIX + task
