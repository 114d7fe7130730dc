# max/min interval ratio 2x; nested (each interval divides the next)
schedule:
  name: ratio_2x
  intervals: [1, 1, 1, 1, 2]
