"""unifs analysis: figures and tables made from evaluation and sweep result files only.

    python -m analysis.cosine_dynamics RUN_OR_EVAL_DIR [--compare OTHER_DIR] [--rerun] [--spawn]
    python -m analysis.timing EVAL_DIR [--episode E ...]
    python -m analysis.ablation_table SWEEP_OUT_DIR
    python -m analysis.freq_ratio SWEEP_OUT_DIR

Inputs: RUN_DIR/eval/<label>/{eval.json, latency.csv, drift.npz, trace.npz} (python -m unifs.evaluate)
and sweeps_out/NAME/results.csv (make sweep NAME=...). Outputs go to --out, else <input>/analysis/.
See docs/analysis.md.
"""
