# max/min interval ratio 128x; nested (each interval divides the next)
schedule:
  name: ratio_128x
  intervals: [1, 8, 32, 64, 128]
