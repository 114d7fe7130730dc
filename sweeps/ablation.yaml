# docs/method.md §7 / paper Table 3 at the CPU scale: four component rows on three tasks and the language
# suite lift_colors (one policy for its three tasks; 150 episodes, 50 per task, and a column per task
# in the ablation table). Every row evaluates on the same episode seeds (eval.seed + i), so rows are
# paired comparisons.
name: ablation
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
    lift_colors: [task=lift_colors, eval.episodes=150]
