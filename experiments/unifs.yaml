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
