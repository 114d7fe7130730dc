# UniFS on lift_colors with two levers against the ignored instruction (docs/benchmarks.md, "lift_colors: why
# the instruction is ignored"): instruction FiLM on both vision towers' patch embeddings, and every demo's
# first 4 steps (where the three tasks part ways from one scene) drawn 8 times as often.
# Otherwise experiments/unifs_lift_colors.yaml: 14000 steps, 58.8 min on the 2 CPU cores; 72.7 % mean success on
# fresh episodes at training seed 0, 38.7 % at seed 1 and 32.0 % at seed 2 (47.8 ± 12.6 % over the three), against
# 25.7 % without the two levers (docs/benchmarks.md).
#   python -m unifs.run experiments/unifs_lift_colors_film.yaml collect.workers=2 eval.workers=2
#   python -m unifs.evaluate.instruction_sensitivity runs/<training hash> --frames 0,1,2,4,8
base: unifs_lift_colors.yaml
model:
  instruction_film: true
data:
  early_steps: 4
  early_weight: 8.0
