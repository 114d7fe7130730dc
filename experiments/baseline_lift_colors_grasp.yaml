# The baseline (no FSA, no LVI, no MLS: experiments/baseline.yaml) with the levers of
# experiments/unifs_lift_colors_grasp.yaml: instruction FiLM, every demo's first 4 steps drawn 8 times as often,
# and the grasp-point target counted at each demo's first 4 steps; 14000 steps. The paired comparison for that
# recipe. Every layer at every position: 2.43 steps/s alone on the 2 cores, 95.8 min; 93.0 % of 300 fresh episodes
# and 92.7 % instruction following, measured 2026-12-22 (docs/benchmarks.md, "the grasp recipe's baseline").
#   python -m unifs.run experiments/baseline_lift_colors_grasp.yaml collect.workers=2 eval.workers=2
base: unifs_lift_colors_grasp.yaml
components:
  fsa: false
  lvi: false
  mls: false
