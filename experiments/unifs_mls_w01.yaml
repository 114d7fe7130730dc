# `make run` until 2026-12-21 (now unifs_mls_w01_phase.yaml: this with sampled FFR phases):
# experiments/unifs.yaml (the paper's MLS) with MLS weighted down, each earlier expert group's loss
# at 0.1 of the last group's (components.mls_weight; the paper's mean is 1). On Lift at training
# seeds 0 - 2 (1-thread trainings) it solved 95, 81 and 91 of episodes 100000 - 100099, where the
# paper's mean solved 88, 46 and 84, and 97, 84 and 90 of the fresh episodes 160000 - 160099
# (docs/benchmarks.md, "MLS is what makes UniFS trail its baseline"); `make run` (seed 0, 2 threads)
# 92 of 170000 - 170099 after 35.4 min of training. 8000 steps, the computation per step of unifs.yaml.
#   make run EXP=unifs_mls_w01
base: unifs.yaml
components:
  mls_weight: 0.1
