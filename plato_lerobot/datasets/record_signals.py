"""Ctrl-C and SIGTERM as a flag the episode loop reads, so that a stopped recording finishes its files and keeps every finished episode."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)  # Ctrl-C, and what kill, timeout, systemd and schedulers send


class StopFlag:
    """Callable: whether a stop signal arrived; ``signal`` says which (None: none)."""

    def __init__(self) -> None:
        self.signal: int | None = None

    def __call__(self) -> bool:
        return self.signal is not None

    def set(self, signum: int, _frame=None) -> None:
        self.signal = self.signal or signum


@contextlib.contextmanager
def stop_signals_as_flag():
    """Inside the block, Ctrl-C (SIGINT) and SIGTERM set a flag that the recording loop polls.

    Why not KeyboardInterrupt: raised inside a physics callback (pymunk calls its post-solve
    handler from C) it is printed and swallowed, and the recording went on; and a second signal
    while the dataset is being finalised must not cut its parquet footers. SIGTERM's default
    action kills the process outright, which left footer-less files that LeRobot cannot open;
    handled here it stops the recording exactly as Ctrl-C does. Python delivers signals to the
    main thread only; elsewhere the flag never rises.
    """
    flag = StopFlag()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    previous = {signum: signal.signal(signum, flag.set) for signum in STOP_SIGNALS}
    try:
        yield flag
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def forward_stop(processes, signum: int) -> None:
    """Pass a stop signal on to the workers still running (after a terminal's Ctrl-C, which
    signals the whole process group, most already have it; a second one changes nothing)."""
    time.sleep(1.0)
    for process in processes:
        if process.is_alive():
            os.kill(process.pid, signum)
