# The 10000-step suite recipe (experiments/unifs_lift_colors_10k.yaml) with the grasp target four times as heavy
# for its first 5000 steps, then at its weight 1.0. Weight 4.0 throughout read the instruction 2000 - 4000 steps
# earlier than 1.0 and cost the lift (docs/benchmarks.md, "a four-times-heavier grasp target"); the boost asks for
# the early reading only. Frozen before it was trained, at training seeds 4 (the 10000-step recipe's miss) and 5,
# then 6: all three read the instruction; 33.3, 91.7 and 92.0 % of 360000 - 360299, seed 4 failing at the lift
# (2026-12-25; docs/benchmarks.md, "lift_colors: an early grasp boost").
#   python -m unifs.run experiments/unifs_lift_colors_10k_boost.yaml collect.workers=2 eval.workers=2
base: unifs_lift_colors_10k.yaml
train:
  grasp_aux_boost: 4.0
  grasp_aux_boost_steps: 5000
