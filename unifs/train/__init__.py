"""Training: `python -m unifs.train EXPERIMENT [overrides...]` (the loop is unifs.train.loop.train)."""
