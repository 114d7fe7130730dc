# Three training seeds per cell, for mean +- standard error and one combined test over seeds
# (python -m analysis.paired: per-seed McNemar, the exact stratified test over seeds, Holm).
# Lift: all four ablation rows, UniFS with MLS weighted 0.1 (experiments/unifs_mls_w01.yaml) and the same
# with sampled FFR phases (what `make run` trains, experiments/unifs_mls_w01_phase.yaml), and +FSA+LVI
# with sampled phases, the row that differs from `make run`'s recipe by MLS alone (+FSA+LVI trains at
# phase 0). Stack: the baseline, +FSA+LVI, UniFS and `make run`'s recipe (+FSA is left out there: at the
# previous default it collapsed on Lift; at this recipe it loses 6 points, docs/results.md).
# Swap: left out until a row places its first cube in >= 50 % of episodes (docs/results.md). Every
# cell is evaluated on the same 100 episodes, so rows are paired: seeds 180000 - 180099, never used before
# 2026-12-21 (100000 - 100099, the earlier choice, chose the weight).
# Run it in segments, e.g. --jobs 2 --rows 'baseline/lift/*' --rows 'UniFS-w0.1-phase/lift/*' (the first,
# 2026-12-24: docs/benchmarks.md, "Sweeps"); results.csv gathers every row evaluated so far.
name: seeds
base: experiments/unifs.yaml
overrides: [eval.episodes=100, eval.seed=180000]
grid:
  row:
    baseline: [components.fsa=false, components.lvi=false, components.mls=false]
    +FSA: [components.fsa=true, components.lvi=false, components.mls=false]
    +FSA+LVI: [components.fsa=true, components.lvi=true, components.mls=false]
    +FSA+LVI-phase: [components.fsa=true, components.lvi=true, components.mls=false, train.ffr_phase=sampled]
    UniFS: [components.fsa=true, components.lvi=true, components.mls=true]
    UniFS-w0.1: [components.fsa=true, components.lvi=true, components.mls=true, components.mls_weight=0.1]
    UniFS-w0.1-phase: [components.fsa=true, components.lvi=true, components.mls=true, components.mls_weight=0.1,
                       train.ffr_phase=sampled]
  task:
    lift: task=lift
    stack: task=stack
  seed:
    s0: train.seed=0
    s1: train.seed=1
    s2: train.seed=2
exclude:
  - {row: +FSA, task: stack}
  - {row: UniFS-w0.1, task: stack}
  - {row: +FSA+LVI-phase, task: stack}
