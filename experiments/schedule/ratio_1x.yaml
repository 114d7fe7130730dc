# max/min interval ratio 1x; nested (each interval divides the next)
schedule:
  name: ratio_1x
  intervals: [1, 1, 1, 1, 1]
