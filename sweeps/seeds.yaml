# Three training seeds per cell, for mean +- standard error and one combined test over seeds
# (python -m analysis.paired: per-seed McNemar, the exact stratified test over seeds, Holm).
# Lift: all four ablation rows. Stack: the baseline, +FSA+LVI and UniFS (+FSA's collapse is clear on
# Lift). Swap: left out until a row places its first cube in >= 50 % of episodes (docs/results.md).
# Every cell is evaluated on the same 100 episodes (seeds 100000 - 100099), so rows are paired.
name: seeds
base: experiments/unifs.yaml
overrides: [eval.episodes=100, eval.seed=100000]
grid:
  row:
    baseline: [components.fsa=false, components.lvi=false, components.mls=false]
    +FSA: [components.fsa=true, components.lvi=false, components.mls=false]
    +FSA+LVI: [components.fsa=true, components.lvi=true, components.mls=false]
    UniFS: [components.fsa=true, components.lvi=true, components.mls=true]
  task:
    lift: task=lift
    stack: task=stack
  seed:
    s0: train.seed=0
    s1: train.seed=1
    s2: train.seed=2
exclude:
  - {row: +FSA, task: stack}
