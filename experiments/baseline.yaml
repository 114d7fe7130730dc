# Baseline (VLA-Adapter-style, temporal batches): no FSA, no LVI, no MLS; every layer runs every step.
defaults:
  - model: tiny
  - task: lift
  - schedule: ratio_16x
components:
  fsa: false
  lvi: false
  mls: false
train:
  snapshot_every: 1000  # for the learning curve (docs/benchmarks.md)
