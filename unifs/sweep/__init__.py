"""Sweep runner: expand a sweep file, train and evaluate every row, aggregate (issue 6)."""
