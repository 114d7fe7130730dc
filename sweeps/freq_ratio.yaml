# Paper's frequency-ratio study: UniFS trained once with [1,2,4,8,16], evaluated at nested
# schedules from 1x = [1,1,1,1,1] to 128x = [1,8,32,64,128]. Only eval.* changes, so one training.
name: freq_ratio
base: experiments/unifs.yaml
overrides: [eval.episodes=50]
grid:
  schedule:
    1x: eval.schedule=ratio_1x
    2x: eval.schedule=ratio_2x
    4x: eval.schedule=ratio_4x
    8x: eval.schedule=ratio_8x
    16x: eval.schedule=ratio_16x
    24x: eval.schedule=ratio_24x
    32x: eval.schedule=ratio_32x
    64x: eval.schedule=ratio_64x
    128x: eval.schedule=ratio_128x
