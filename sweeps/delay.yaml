# Latency-aware evaluation (docs/method.md, "Latency-aware evaluation"): the baseline and UniFS, each
# trained once at the CPU default, evaluated while the simulator steps on at task.control_freq (20 Hz,
# a 50 ms period) during each prediction, on the same 50 episode seeds (paired comparisons).
# The latency model emulates the paper's GPU step times for UniFS: group 0 alone is the fastest step
# (13.3 ms), all five groups the full step (32 ms), and the 18.7 ms between are spread evenly over
# groups 1-4, so the mean over the [1, 2, 4, 8, 16] cycle is 17.7 ms (the paper: 17.8). The baseline
# runs every group at every step: its step is the full one. `scale` multiplies every cost (a slower
# card, a bigger model); `sync` is the usual evaluation, in which the world waits.
# Then: the sweep's results.csv (columns success_rate, delay_mean_steps) and its ablation table.
name: delay
base: experiments/unifs.yaml
overrides: [eval.episodes=50]
grid:
  row:
    baseline: [components.fsa=false, components.lvi=false, components.mls=false]
    UniFS: [components.fsa=true, components.lvi=true, components.mls=true]
  scale:
    sync: eval.delay=none
    x1: [eval.delay=model, "eval.group_ms=[13.3,4.675,4.675,4.675,4.675]"]
    x2: [eval.delay=model, "eval.group_ms=[26.6,9.35,9.35,9.35,9.35]"]
    x4: [eval.delay=model, "eval.group_ms=[53.2,18.7,18.7,18.7,18.7]"]
    x8: [eval.delay=model, "eval.group_ms=[106.4,37.4,37.4,37.4,37.4]"]
