# UniFS on lift_colors, the suite's recipe: the grasp recipe (experiments/unifs_lift_colors_grasp.yaml: instruction
# FiLM, the demos' first 4 steps drawn 8 times as often, the grasp-point target, 14000 steps) with the two training
# levers of `make run`'s Lift recipe: MLS weighted 0.1 against the last group, and sampled FFR block phases.
# Trained on 1 thread, seeds 0, 1 and 2 got 95.7, 97.3 and 98.3 % of 300 fresh episodes (grasp recipe: 61.3, 88.7,
# 84.3 %; its baseline 93.0 %), and seeds 0 and 1 98.0 % each on a fresh range and 97.0 / 95.3 % instruction
# following; seed 1 on 2 threads (56.0 min alone) never read the instruction: 24.7 and 22.0 %, the chance level
# (2026-12-23 and 2026-12-24; docs/benchmarks.md, "lift_colors: the levers recipe at three seeds on 1 thread").
# Seeds 2 and 0 on 2 threads read it: 98.3 % (100 % following; 66.0 min alone) and 91.7 % on the fresh range
# (2026-12-24; docs/benchmarks.md, "lift_colors: the suite's recipe on 2 threads").
# 5 of 6 trainings read it by step 6000: check the step-6000 snapshot (instruction spread 0.14 - 0.21 when it
# does, 0.004 when it does not):
#   python -m unifs.evaluate.instruction_sensitivity runs/<training hash> eval.weights=snapshots/step_006000.pt
# Its baseline: experiments/baseline_lift_colors_grasp.yaml (the levers need MLS and FFR, which the baseline has not).
#   python -m unifs.run experiments/unifs_lift_colors_grasp_w01_phase.yaml collect.workers=2 eval.workers=2
base: unifs_lift_colors_grasp.yaml
components:
  mls_weight: 0.1
train:
  ffr_phase: sampled
