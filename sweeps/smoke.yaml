# Proves the wiring in minutes on a laptop: not science. Debug mode = 4 training steps on two demos.
name: smoke
base: experiments/unifs.yaml
overrides: [train.debug=true, eval.episodes=2, eval.max_steps=24]
grid:
  row:
    baseline: [components.fsa=false, components.lvi=false, components.mls=false]
    UniFS: [components.fsa=true, components.lvi=true, components.mls=true]
  schedule:
    16x: eval.schedule=ratio_16x
    128x: eval.schedule=ratio_128x
