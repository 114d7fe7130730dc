"""Closed-loop evaluation: `python -m unifs.evaluate RUN_DIR [overrides...]` (a single task or a suite, one
path: unifs.evaluate.runner); `python -m unifs.evaluate.instructions RUN_DIR`: instruction following."""
