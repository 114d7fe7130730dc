# Baseline (VLA-Adapter-style, temporal batches): no FSA, no LVI, no MLS; every layer runs every step.
base: unifs.yaml
components:
  fsa: false
  lvi: false
  mls: false
train:
  snapshot_every: 1000  # for the learning curve (docs/benchmarks.md)
