# max/min interval ratio 8x; nested (each interval divides the next)
schedule:
  name: ratio_8x
  intervals: [1, 1, 2, 4, 8]
