# Drift-triggered refresh and the fixed schedules on `make run`'s recipe (experiments/unifs_mls_w01_phase.yaml,
# trained with sampled FFR phases at [1, 2, 4, 8, 16]); issue 19's comparison, at a size that runs in about
# 20 min on 1 worker: the trained schedule, the named 32x, 64x and 128x, the 1x control, the cheapest
# schedules, three drift thresholds with the maxima of 128x and a random control. Every row evaluates the
# one training on the same 50 development episodes (1000 - 1049), so rows are paired
# (docs/benchmarks.md, "Drift-triggered refresh against the fixed schedules").
#   python -m unifs.sweep sweeps/adaptive_phase.yaml   (then analysis.frontier and analysis.paired run on it)
name: adaptive_phase
base: experiments/unifs_mls_w01_phase.yaml
overrides: [eval.episodes=50, eval.workers=1]
grid:
  setting:
    fixed/n1-2-4-8-16: eval.intervals=[1,2,4,8,16]
    fixed/n1-4-8-16-32: eval.intervals=[1,4,8,16,32]
    drift/t0.3-max128x: [eval.refresh=drift, 'eval.drift_thresholds=[0,0.3,0.3,0.3,0.3]', 'eval.max_intervals=[1,8,32,64,128]']
    drift/t0.5-max128x: [eval.refresh=drift, 'eval.drift_thresholds=[0,0.5,0.5,0.5,0.5]', 'eval.max_intervals=[1,8,32,64,128]']
    fixed/n1-4-16-32-64: eval.intervals=[1,4,16,32,64]
    fixed/n1-2-4-16-32: eval.intervals=[1,2,4,16,32]
    random/p0.25-max128x: [eval.refresh=random, 'eval.refresh_probs=[1,0.25,0.25,0.25,0.25]', 'eval.max_intervals=[1,8,32,64,128]']
    drift/t1-max128x: [eval.refresh=drift, 'eval.drift_thresholds=[0,1,1,1,1]', 'eval.max_intervals=[1,8,32,64,128]']
    fixed/n1-8-32-64-128: eval.intervals=[1,8,32,64,128]
    fixed/n1-16-32-64-128: eval.intervals=[1,16,32,64,128]
    fixed/n1-128-128-128-128: eval.intervals=[1,128,128,128,128]
    fixed/n1-1-1-1-1: eval.intervals=[1,1,1,1,1]
