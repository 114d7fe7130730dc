# max/min interval ratio 32x; nested (each interval divides the next)
schedule:
  name: ratio_32x
  intervals: [1, 4, 8, 16, 32]
