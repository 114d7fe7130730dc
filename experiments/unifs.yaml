# Full UniFS: fast-to-slow architecture + latent vector inversion + multi-level supervision,
# trained with intervals [1, 2, 4, 8, 16], tiny model on Lift (the CPU default).
defaults:
  - model: tiny
  - task: lift
  - schedule: ratio_16x
components:
  fsa: true
  lvi: true
  mls: true
# Keep the weights every 1000 steps: `python -m unifs.evaluate.snapshots RUN_DIR` then
# `python -m analysis.learning_curve RUN_DIR` give success against training time.
train:
  snapshot_every: 1000
# Train on the demos' whole action range: the 1st-99th percentile normaliser cuts Lift's larger
# sideways corrections (y beyond about +-0.22), and the large-offset episodes were the ones that failed.
data:
  clip_actions: false
