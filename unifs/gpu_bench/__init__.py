"""The GPU bench: the paper-size model at batch 1 on one GPU, eager and captured, in minutes.

    bash scripts/gpu_bench.sh OUT_DIR                 # on a GPU machine: the machine's own python, no install
    bash scripts/gpu_bench.sh OUT_DIR --cpu-smoke     # what CI runs: the micro model on the CPU

Read in this order: machine (what it ran on), timing (the timed step and the cycle protocol),
training (the bf16-autocast training step), exactness, report (targets, paper figures, Markdown),
main (the run). The protocol is in docs/benchmarks.md, "GPU bench: protocol". Imports nothing of
unifs.envs (no robosuite, no MuJoCo): tests/test_gpu_bench.py runs it with both blocked.
"""
