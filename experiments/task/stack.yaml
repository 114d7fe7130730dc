# robosuite Stack: "stack the red cube on the green cube"; the scripted expert needs about 107 steps.
task:
  name: stack
  horizon: 250
# Predict every 4 env steps, as on Lift, and draw each temporal batch from a 64-step window: its
# K' = 16 positions are then about 4 steps apart, so each cached group is as stale in training as
# at inference (the paper: W_max = 128 over K' = 16 = its exec horizon of 8). With the whole
# 107-step demo as the window, the slowest groups would only ever be trained on a demo's first frames.
data:
  window: 64
eval:
  exec_horizon: 4
# The expert lifts as soon as its fingers stop (no frame of a finished grasp held still), as on Lift.
collect:
  grasp_steps: 0
