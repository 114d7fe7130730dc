# Drift-triggered refresh on the language suite (17 rows of 90 episodes, the first 14 also rows of
# sweeps/adaptive.yaml): one training (experiments/unifs_lift_colors_film.yaml, the suite recipe that follows its
# instruction), then eval.* only, all rows
# on the same episodes (episode i: task i % 3, seed eval.seed + i; paired comparisons). The rows run in
# this order, the training schedule's neighbours and the drift rows first, so a sweep stopped early has them.
#   fixed/...   nine nested schedules spanning 1x to 128x (each interval dividing the next);
#   drift/...   one threshold for every slow group, with the maxima of ratio_128x;
#   random/...  the controls, with the same maxima (a drift row's matched control: analysis.frontier).
# The last rows came after the first 14: refreshing the slowest groups more often than the trained 16x
# costs this suite its instruction (docs/benchmarks.md, "Drift-triggered refresh"), so there drift only
# decides groups 1-2 (the costly fast ones), groups 3-4 refresh at their maxima (threshold .inf).
# Then: python -m analysis.frontier sweeps_out/adaptive_lift_colors (the sweep runs it too).
name: adaptive_lift_colors
base: experiments/unifs_lift_colors_film.yaml
overrides: [eval.episodes=90]
grid:
  setting:
    fixed/n1-1-1-1-1: eval.intervals=[1,1,1,1,1]
    fixed/n1-2-4-8-16: eval.intervals=[1,2,4,8,16]
    fixed/n1-8-32-64-128: eval.intervals=[1,8,32,64,128]
    drift/t0.03-max128x: [eval.refresh=drift, 'eval.drift_thresholds=[0,0.03,0.03,0.03,0.03]', 'eval.max_intervals=[1,8,32,64,128]']
    drift/t0.01-max128x: [eval.refresh=drift, 'eval.drift_thresholds=[0,0.01,0.01,0.01,0.01]', 'eval.max_intervals=[1,8,32,64,128]']
    drift/t0.1-max128x: [eval.refresh=drift, 'eval.drift_thresholds=[0,0.1,0.1,0.1,0.1]', 'eval.max_intervals=[1,8,32,64,128]']
    random/p0.25-max128x: [eval.refresh=random, 'eval.refresh_probs=[1,0.25,0.25,0.25,0.25]', 'eval.max_intervals=[1,8,32,64,128]']
    random/p0.5-max128x: [eval.refresh=random, 'eval.refresh_probs=[1,0.5,0.5,0.5,0.5]', 'eval.max_intervals=[1,8,32,64,128]']
    fixed/n1-2-4-8-32: eval.intervals=[1,2,4,8,32]
    fixed/n1-4-16-32-64: eval.intervals=[1,4,16,32,64]
    fixed/n1-2-8-32-128: eval.intervals=[1,2,8,32,128]
    fixed/n1-16-32-64-128: eval.intervals=[1,16,32,64,128]
    fixed/n1-1-2-2-4: eval.intervals=[1,1,2,2,4]
    fixed/n1-128-128-128-128: eval.intervals=[1,128,128,128,128]
    fixed/n1-4-8-16-32: eval.intervals=[1,4,8,16,32]
    drift/g12-t0.03-max1-4-8-16-32: [eval.refresh=drift, 'eval.drift_thresholds=[0,0.03,0.03,.inf,.inf]', 'eval.max_intervals=[1,4,8,16,32]']
    drift/g12-t0.1-max1-4-8-16-32: [eval.refresh=drift, 'eval.drift_thresholds=[0,0.1,0.1,.inf,.inf]', 'eval.max_intervals=[1,4,8,16,32]']
