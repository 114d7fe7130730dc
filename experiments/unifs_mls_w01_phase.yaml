# experiments/unifs_mls_w01.yaml (what `make run` trains) with sampled FFR block phases
# (train.ffr_phase: sampled, beyond the paper): each step's temporal batch starts a random number of
# steps into the slow groups' blocks, so a group of interval n gets gradient at more, and other,
# positions than 0, n, 2n (unifs/model/ffr.py). Measured in docs/benchmarks.md, "Sampled FFR phases".
#   python -m unifs.run experiments/unifs_mls_w01_phase.yaml
defaults:
  - model: tiny
  - task: lift
  - schedule: ratio_16x
components:
  fsa: true
  lvi: true
  mls: true
  mls_weight: 0.1
train:
  ffr_phase: sampled
  snapshot_every: 1000
