# Memory task: swap two cubes between two zones (see docs/tasks.md for why it needs memory);
# the scripted expert needs about 283 steps.
task:
  name: swap
  horizon: 400
