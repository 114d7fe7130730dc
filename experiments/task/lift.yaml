# robosuite Lift: "lift the red cube"; the scripted expert needs about 49 steps (docs/tasks.md).
task:
  name: lift
  horizon: 150
# Predict every 4 env steps (the paper: 8). Training positions are W / K' apart: the paper's
# W_max = 128 over K' = 16 gives 8 = its exec horizon; Lift demos are ~49 steps, so ~3 here, and
# executing 8 steps per chunk would leave each cached group twice as stale as in training.
eval:
  exec_horizon: 4
# The expert lifts as soon as its fingers stop (no frame of a finished grasp held still, which an L1
# policy learns as "wait forever"), and its demos go on 10 steps after success (more lifting frames).
collect:
  grasp_steps: 0
  steps_after_success: 10
# 100 demos (seeds 0-99). Collecting 200 and training on the first 100 (a wider normaliser) gave
# 91/100 and 70/100 fresh episodes in two runs, against 67/100 with 100: no gain shown for 2x the
# collection (docs/benchmarks.md).
