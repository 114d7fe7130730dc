# The baseline (no FSA, no LVI, no MLS: experiments/baseline.yaml) with the recipe of
# experiments/unifs_lift_colors.yaml: one policy for the language suite lift_colors, 14000 steps.
# The baseline steps slower than UniFS on the CPU (every layer at every position): 2.4 - 2.9 steps/s
# on Lift on the 2 cores, so 80 - 97 min (docs/benchmarks.md, "Learning curves of the default and its baseline").
#   python -m unifs.run experiments/baseline_lift_colors.yaml collect.workers=2 eval.workers=2
defaults:
  - model: tiny
  - task: lift_colors
  - schedule: ratio_16x
components:
  fsa: false
  lvi: false
  mls: false
train:
  steps: 14000
  snapshot_every: 2000  # for the learning curve: python -m unifs.evaluate.snapshots RUN_DIR
