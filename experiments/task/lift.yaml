task:
  name: lift
  horizon: 150
