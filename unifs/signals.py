"""Stopping a command from outside: SIGTERM is handled like Ctrl-C (a training saves a checkpoint
first, a sweep stops its jobs).

`kill PID`, a Slurm pre-emption or a time limit send SIGTERM; a job started in the background of a
non-interactive shell has SIGINT ignored, so Ctrl-C handling alone would not cover them.
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator


@contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """While inside, SIGTERM raises KeyboardInterrupt in the main thread (a no-op in other threads)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
