task:
  name: stack
  horizon: 250
