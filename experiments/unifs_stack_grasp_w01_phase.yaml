# UniFS on Stack with the suite's training recipe (experiments/unifs_lift_colors_grasp_w01_phase.yaml without FiLM,
# which Stack's one instruction does not need): the demos' first 4 steps drawn 8 times as often, a grasp-point target
# counted at those steps (where the demo's gripper first closes: the red cube), MLS weighted 0.1 against the last
# group, sampled FFR block phases, 14000 steps (53.3 min on 1 thread beside another training).
# It does not learn Stack: training seed 0 stacked 3 of 100 fresh episodes (330000 - 330099) and reached the red cube
# in 9; its baseline 2 (2026-12-24; docs/benchmarks.md, "Stack: the suite's training recipe does not learn it").
# Not a recipe that meets the 60 % target.
#   python -m unifs.run experiments/unifs_stack_grasp_w01_phase.yaml collect.workers=2 eval.workers=2
# Its baseline: experiments/baseline_stack_grasp.yaml.
base: unifs_mls_w01_phase.yaml
defaults:
  - task: stack
data:
  early_steps: 4
  early_weight: 8.0
train:
  steps: 14000
  snapshot_every: 2000  # for the learning curve: python -m unifs.evaluate.snapshots RUN_DIR
  grasp_aux_weight: 1.0
  grasp_aux_frames: 4
