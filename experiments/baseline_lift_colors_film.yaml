# The baseline (no FSA, no LVI, no MLS: experiments/baseline.yaml) with the lift_colors levers of
# experiments/unifs_lift_colors_film.yaml: instruction FiLM and every demo's first 4 steps drawn 8 times as
# often, 14000 steps. The paired comparison for experiments/unifs_lift_colors_w01_phase.yaml (MLS weighting
# and sampled FFR phases are UniFS's own levers; the baseline has no slow group to weight or phase).
# Every layer at every position: ≈ 2.4 - 2.9 steps/s on the 2 cores, so 80 - 97 min.
#   python -m unifs.run experiments/baseline_lift_colors_film.yaml collect.workers=2 eval.workers=2
base: unifs_lift_colors_film.yaml
components:
  fsa: false
  lvi: false
  mls: false
