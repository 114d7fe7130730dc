# max/min interval ratio 64x; nested (each interval divides the next)
schedule:
  name: ratio_64x
  intervals: [1, 4, 16, 32, 64]
