# The suite's recipe (experiments/unifs_lift_colors_grasp_w01_phase.yaml) on a 10000-step schedule instead of
# 14000, to fit the 60-minute budget on the 2 cores: its two 1-thread trainings passed 93 % of 60 fresh episodes at
# step 10000 of 14000, with the learning rate still on its way down (docs/benchmarks.md, "lift_colors: the levers
# recipe at three seeds on 1 thread"). The cosine decay ends at step 10000 here. Frozen before it was trained.
# Seeds 3 and 4, 1 thread each side by side: 59.2 and 59.1 min; seed 3 read the instruction (96.7 % of 300 fresh
# episodes, 95.3 % following), seed 4 never did (29.7 %, 33.0 % following: chance) (2026-12-25; docs/benchmarks.md,
# "lift_colors: a 10000-step schedule"). The step-6000 instruction check does not tell them apart on this schedule
# (four-frame spreads 0.069 and 0.049); the grasp loss in train_log.csv did (its 500-step mean below 0.04 by step 4000
# for seed 3, never below 0.064 for seed 4).
#   python -m unifs.run experiments/unifs_lift_colors_10k.yaml collect.workers=2 eval.workers=2
base: unifs_lift_colors_grasp_w01_phase.yaml
train:
  steps: 10000
