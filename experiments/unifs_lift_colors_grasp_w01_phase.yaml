# UniFS on lift_colors, a variant of the suite's recipe: the grasp recipe (experiments/unifs_lift_colors_grasp.yaml:
# instruction FiLM, the demos' first 4 steps drawn 8 times as often, the grasp-point target, 14000 steps) with the
# two training levers of `make run`'s Lift recipe: MLS weighted 0.1 against the last group, and sampled FFR block
# phases. At training seeds 0 and 2 (1-thread trainings) it got 95.7 and 98.3 % of 300 fresh episodes, where the
# grasp recipe got 61.3 and 84.3 % and its baseline 93.0 %; at seed 1 (2 threads, 56.0 min alone) it got 24.7 %, the
# chance level: 72.9 +- 24.1 % over the three, against the grasp recipe's 78.1 +- 8.5 % (measured 2026-12-23;
# docs/benchmarks.md, "lift_colors: make run's Lift levers on the grasp recipe"). Its baseline:
# experiments/baseline_lift_colors_grasp.yaml (the levers need MLS and FFR, which the baseline has not).
#   python -m unifs.run experiments/unifs_lift_colors_grasp_w01_phase.yaml collect.workers=2 eval.workers=2
base: unifs_lift_colors_grasp.yaml
components:
  mls_weight: 0.1
train:
  ffr_phase: sampled
