# The baseline of the suite's 60-minute recipe (experiments/unifs_lift_colors_10k.yaml): the same keys with FSA, LVI
# and MLS off, so every layer runs at every position (the recipe's mls_weight and ffr_phase act only with MLS and FSA,
# so they are left out).
# The cosine decay ends at step 10000. Frozen before it was trained.
#   python -m unifs.run experiments/baseline_lift_colors_10k.yaml collect.workers=2 eval.workers=2
base: baseline_lift_colors_grasp.yaml
train:
  steps: 10000
