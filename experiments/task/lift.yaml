# robosuite Lift: "lift the red cube"; the scripted expert needs about 49 steps (docs/tasks.md).
task:
  name: lift
  horizon: 150
