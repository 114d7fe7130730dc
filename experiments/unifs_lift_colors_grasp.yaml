# UniFS on lift_colors: the FiLM recipe (experiments/unifs_lift_colors_film.yaml: instruction FiLM, the demos' first
# 4 steps drawn 8 times as often, 14000 steps) plus a grasp-point target: a head on the last expert latent predicts
# where the demo's gripper first closes (the named cube), counted at each demo's first 4 steps, before the arm's
# motion shows where it goes (docs/training.md; docs/benchmarks.md, "lift_colors: a grasp-point target").
# At training seeds 0, 1 and 2 it got 61.3, 88.7 and 84.3 % of 300 fresh episodes each, 78.1 ± 8.5 % over the three
# (the FiLM recipe alone: 47.8 ± 12.6 %), measured 2026-12-22.
# train.grasp_aux_weight=4.0 read the instruction earlier but got 28.0 and 57.3 % at seeds 0 and 2 (2026-12-23).
# With make run's Lift levers (experiments/unifs_lift_colors_grasp_w01_phase.yaml, now the suite's recipe): 95.7, 97.3
# and 98.3 % trained on 1 thread; 24.7 % at seed 1 on 2 threads (2026-12-23, 2026-12-24).
#   python -m unifs.run experiments/unifs_lift_colors_grasp.yaml collect.workers=2 eval.workers=2
#   python -m unifs.evaluate.instruction_sensitivity runs/<training hash>   # the grasp head's gaps per frame
base: unifs_lift_colors_film.yaml
train:
  grasp_aux_weight: 1.0
  grasp_aux_frames: 4
