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
# Train on the demos' whole action range: the 1st-99th percentile normaliser cuts Lift's larger
# sideways corrections (y beyond about +-0.22), and the large-offset episodes were the ones that failed.
data:
  clip_actions: false
