"""unifs: the UniFS fast-to-slow VLA architecture and its ablations, end to end."""

__version__ = "0.1.0"
