# UniFS (FSA+LVI+MLS) on the language suite lift_colors (docs/tasks.md, "lift_colors"): one policy for
# "lift the red / green / blue cube" on shared scenes, trained on the suite's three demo files (100 demos
# each, collected into data/lift_colors-<digest>/ by `python -m unifs.run` when missing).
# Budget: 14000 steps, 57.3 min on the 2 CPU cores (docs/benchmarks.md, "lift_colors: one policy for three
# instructions": 25.7 % mean success, below the 33 % chance level: it ignores the colour word);
# otherwise the CPU default's recipe (experiments/unifs.yaml).
#   python -m unifs.run experiments/unifs_lift_colors.yaml collect.workers=2 eval.workers=2
#   python -m unifs.evaluate.instructions runs/<training hash> eval.workers=2
base: unifs.yaml
defaults:
  - task: lift_colors
train:
  steps: 14000
  snapshot_every: 2000  # for the learning curve: python -m unifs.evaluate.snapshots RUN_DIR
