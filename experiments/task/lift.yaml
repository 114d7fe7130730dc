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
  episodes: 200
# 200 demos collected (seeds 0-199), the first 100 trained on: the action normaliser is the demo
# file's, fitted on all 200, a wider sideways range than 100 demos give (y from -0.243, not -0.223).
# docs/benchmarks.md: 91/100 and 70/100 fresh episodes in two runs (1 and 2 threads); 67-68/100 with 100.
data:
  num_demos: 100
