# The baseline (no FSA, no LVI, no MLS: experiments/baseline.yaml) with the recipe of
# experiments/unifs_lift_colors.yaml: one policy for the language suite lift_colors, 14000 steps.
# The baseline steps slower than UniFS on the CPU (every layer at every position): 2.4 - 2.9 steps/s
# on Lift on the 2 cores, so 80 - 97 min (docs/benchmarks.md, "Learning curves of the default and its baseline").
#   python -m unifs.run experiments/baseline_lift_colors.yaml collect.workers=2 eval.workers=2
base: unifs_lift_colors.yaml
components:
  fsa: false
  lvi: false
  mls: false
