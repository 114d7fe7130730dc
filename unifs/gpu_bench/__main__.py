from unifs.cli import run_main
from unifs.gpu_bench.main import main

run_main(main)
