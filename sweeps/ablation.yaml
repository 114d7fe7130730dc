# docs/method.md §7 / paper Table 3 at the CPU scale: four component rows on three tasks and the language
# suite lift_colors (one policy for its three tasks, trained with the suite's recipe and each row's
# components; 150 episodes, 50 per task, and a column per task in the ablation table). Every row
# evaluates on the same episode seeds (eval.seed + i), so rows are paired comparisons. The rows without MLS
# set its weight back to 1.0 (the neutral value, so their hashes on the other tasks are unchanged):
# the suite's recipe weights MLS 0.1, which needs MLS on.
name: ablation
base: experiments/unifs.yaml
overrides: [eval.episodes=50]
grid:
  row:
    baseline: [components.fsa=false, components.lvi=false, components.mls=false, components.mls_weight=1.0]
    +FSA: [components.fsa=true, components.lvi=false, components.mls=false, components.mls_weight=1.0]
    +FSA+LVI: [components.fsa=true, components.lvi=true, components.mls=false, components.mls_weight=1.0]
    UniFS: [components.fsa=true, components.lvi=true, components.mls=true]
  task:
    lift: task=lift
    stack: task=stack
    swap: task=swap
    lift_colors: [base=experiments/unifs_lift_colors_grasp_w01_phase.yaml, eval.episodes=150]
