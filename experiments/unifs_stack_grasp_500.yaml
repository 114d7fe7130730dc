# UniFS on Stack: experiments/unifs_stack_grasp_w01_phase.yaml (the suite's training recipe without FiLM) with
# five times the demos: 500 scripted demos instead of 100, the same 14000 steps. Robosuite places both cubes
# within +-8 cm, where Lift's one cube is within +-3 cm; the 100-demo recipe never learned the approach to the
# red cube (3 of 100 fresh episodes), and this asks whether the demos' coverage of the scenes is what it lacks.
#   python -m unifs.run experiments/unifs_stack_grasp_500.yaml collect.workers=2 eval.workers=2
# With data.num_demos=250 it trains on the first 250 of the same demos.
# It does not learn Stack either (2026-12-24; docs/benchmarks.md, "Stack: five times the demos"): training seed 0,
# 68.0 min on 1 thread beside another training, stacked 0 of 100 fresh episodes (340000 - 340099) and reached the red
# cube in 16; the 250-demo run 0 and 16; the 100-demo recipe 5 and 10. Not a recipe that meets the 60 % target.
base: unifs_stack_grasp_w01_phase.yaml
collect:
  episodes: 500
