# max/min interval ratio 24x; nested (each interval divides the next)
schedule:
  name: ratio_24x
  intervals: [1, 3, 6, 12, 24]
