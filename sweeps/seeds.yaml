# The ablation rows over three training seeds, for mean +- standard error.
name: seeds
base: experiments/unifs.yaml
overrides: [eval.episodes=50]
grid:
  row:
    baseline: [components.fsa=false, components.lvi=false, components.mls=false]
    +FSA: [components.fsa=true, components.lvi=false, components.mls=false]
    +FSA+LVI: [components.fsa=true, components.lvi=true, components.mls=false]
    UniFS: [components.fsa=true, components.lvi=true, components.mls=true]
  task:
    lift: task=lift
    stack: task=stack
    swap: task=swap
  seed:
    s0: train.seed=0
    s1: train.seed=1
    s2: train.seed=2
