# Memory task: swap two cubes between two bins (see docs/tasks.md for why it needs memory).
task:
  name: swap
  horizon: 400
