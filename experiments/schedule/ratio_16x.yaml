# max/min interval ratio 16x; nested (each interval divides the next)
schedule:
  name: ratio_16x
  intervals: [1, 2, 4, 8, 16]
