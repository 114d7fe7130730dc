# A language suite (docs/tasks.md, "lift_colors"): a red, a green and a blue cube in random order on
# the table, the same scenes for its three tasks "lift the red cube", "lift the green cube" and
# "lift the blue cube"; only the instruction says which. One policy for the three; chance level 1/3.
# The scripted expert needs about 47 steps.
task:
  name: lift_colors
  horizon: 150
# Lift's settings (experiments/task/lift.yaml): predict every 4 steps; no frame of a finished grasp
# held still; 10 more expert steps after success.
eval:
  exec_horizon: 4
  episodes: 150  # 50 per task (episode i plays task i % 3)
collect:
  grasp_steps: 0
  steps_after_success: 10
