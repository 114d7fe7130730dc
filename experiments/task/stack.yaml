# robosuite Stack: "stack the red cube on the green cube"; the scripted expert needs about 107 steps.
task:
  name: stack
  horizon: 250
