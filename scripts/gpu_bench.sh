#!/usr/bin/env bash
# The GPU bench (docs/benchmarks.md, "GPU bench: protocol"): with this machine's own python and
# nothing installed, the paper-size model on one GPU, eager and captured; writes
# OUT_DIR/gpu_bench.json and OUT_DIR/gpu_bench.md, and prints the table last.
#   bash scripts/gpu_bench.sh OUT_DIR [flags of python -m unifs.gpu_bench] [overrides]
#   bash scripts/gpu_bench.sh OUT_DIR --cpu-smoke      # the micro model on a CPU (CI runs this)
# PYTHON picks the interpreter (default python3).
set -euo pipefail
if [[ $# -lt 1 || $1 == -* ]]; then
    echo "usage: bash scripts/gpu_bench.sh OUT_DIR [--cpu-smoke] [flags] [overrides]" >&2
    exit 2
fi
repo=$(cd "$(dirname "$0")/.." && pwd)
export PYTHONPATH="$repo${PYTHONPATH:+:$PYTHONPATH}" PYTHONUNBUFFERED=1
exec "${PYTHON:-python3}" -m unifs.gpu_bench "$@"
