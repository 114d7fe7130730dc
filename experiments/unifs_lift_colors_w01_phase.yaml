# UniFS on lift_colors: experiments/unifs_lift_colors_film.yaml (instruction FiLM, early steps drawn 8 times
# as often, 14000 steps) with the two training levers of `make run`'s Lift recipe
# (experiments/unifs_mls_w01_phase.yaml): MLS weighted 0.1 against the last group, and sampled FFR block
# phases. Neither adds compute per step. Measured once: 57.0 min of training, 25.3 % mean success on 300 fresh
# episodes (chance 33.3 %), against the FiLM recipe's 72.7 % (one training each; the levers' share in the gap is not
# established: docs/benchmarks.md, "lift_colors: make run's Lift levers on the suite").
#   python -m unifs.run experiments/unifs_lift_colors_w01_phase.yaml collect.workers=2 eval.workers=2
base: unifs_lift_colors_film.yaml
components:
  mls_weight: 0.1
train:
  ffr_phase: sampled
