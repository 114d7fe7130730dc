"""Sweep runner: expand a sweep file, train and evaluate every row, aggregate.

    python -m unifs.sweep sweeps/NAME.yaml [--jobs N] [--dry-run] [--launcher local|slurm]
"""
