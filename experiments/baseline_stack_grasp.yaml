# The baseline of experiments/unifs_stack_grasp_w01_phase.yaml: every layer at every step, no FSA, LVI or MLS (its
# two levers, MLS's weight and FFR's phases, do nothing without them), the same data, grasp target and steps.
# Training seed 0: 2 of 100 fresh episodes (330000 - 330099), UniFS 3; 118.4 min on 1 thread beside other jobs
# (2026-12-24; docs/benchmarks.md, "Stack: the suite's training recipe does not learn it").
#   python -m unifs.run experiments/baseline_stack_grasp.yaml collect.workers=2 eval.workers=2
base: unifs_stack_grasp_w01_phase.yaml
components:
  fsa: false
  lvi: false
  mls: false
  mls_weight: 1.0
train:
  ffr_phase: zero
