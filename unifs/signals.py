"""Stopping a command from outside: SIGTERM is handled like Ctrl-C (a training saves a checkpoint
first, a sweep stops its jobs).

`kill PID`, a Slurm pre-emption or a time limit send SIGTERM; a job started in the background of a
non-interactive shell has SIGINT ignored, so Ctrl-C handling alone would not cover them.
A training's steps run inside `StopRequest`: there the signals only ask, and the loop stops
between two steps, so that its checkpoint never holds half a step.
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


class StopRequest:
    """While inside (main thread), Ctrl-C and SIGTERM only set `asked`; the loop checks it between
    steps and stops there. A step stopped part way would leave its batch drawn from the sampler but
    not learnt from, and the resumed run would differ from an uninterrupted one. SIGINT stays
    ignored where it was (a background job of a non-interactive shell)."""

    def __init__(self) -> None:
        self.asked = False
        self.previous: dict[int, object] = {}

    def __enter__(self) -> "StopRequest":
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                if signal.getsignal(sig) is not signal.SIG_IGN:
                    self.previous[sig] = signal.signal(sig, self.ask)
        return self

    def ask(self, signum, frame) -> None:
        self.asked = True

    def __exit__(self, *exc) -> None:
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)
