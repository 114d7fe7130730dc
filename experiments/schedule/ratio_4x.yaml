# max/min interval ratio 4x; nested (each interval divides the next)
schedule:
  name: ratio_4x
  intervals: [1, 1, 1, 2, 4]
