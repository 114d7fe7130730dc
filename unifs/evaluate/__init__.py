"""Closed-loop evaluation: `python -m unifs.evaluate RUN_DIR [overrides...]`."""
