# Memory task: swap two cubes between two zones (see docs/tasks.md for why it needs memory);
# the scripted expert needs about 283 steps.
task:
  name: swap
  horizon: 400
# As Stack (experiments/task/stack.yaml): predict every 4 env steps from 64-step training windows,
# and grasp until the fingers stop.
data:
  window: 64
eval:
  exec_horizon: 4
collect:
  grasp_steps: 0
