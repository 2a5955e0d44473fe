"""A training stopped by a signal at the end of its iteration, resumable where it stopped.

SLURM sends ``SIGUSR2`` some time before a task's time limit (``hiqarl sweep --backend slurm``
asks for it) and ``SIGTERM`` on a preemption, a ``scancel`` or at the limit itself. While
:func:`stop_request` is active either signal only sets a flag; the training loop reads it after
each iteration, writes its checkpoint and ends with :class:`TrainingStopped`, exit status 128 +
the signal's number (what a shell reports for a process the signal ended). Rerunning the same
command resumes from that checkpoint, so a stopped and resumed run ends as an uninterrupted one.
"""
from __future__ import annotations

import contextlib
import signal
import sys
import threading
from pathlib import Path
from typing import Iterator, NoReturn

STOP_SIGNALS = (signal.SIGUSR2, signal.SIGTERM)
"""The signals that stop a training at the end of its iteration: SLURM's warning before the
time limit, and a preemption, ``scancel`` or ``kill``."""


class TrainingStopped(SystemExit):
    """A training that wrote its checkpoint and stopped on a signal; ``code`` is 128 + the
    signal's number."""


class StopRequest:
    """Whether a stop signal came while :func:`stop_request` was active: ``signum`` is the first
    one (None: none came)."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __bool__(self) -> bool:
        return self.signum is not None

    def _handle(self, signum: int, frame) -> None:
        if self.signum is None:
            self.signum = signum

    def stop(self, run: str | Path, iteration: int) -> NoReturn:
        """End the training, whose checkpoint of ``iteration`` is written: one line on stderr,
        then :class:`TrainingStopped`."""
        name = signal.Signals(self.signum).name
        where = (f"after iteration {iteration}; its checkpoint is written and the same command "
                 "resumes it" if iteration else "before its first iteration")
        print(f"{run}: stopped by {name} {where}", file=sys.stderr, flush=True)
        raise TrainingStopped(128 + self.signum)


@contextlib.contextmanager
def stop_request(signals: tuple[int, ...] = STOP_SIGNALS) -> Iterator[StopRequest]:
    """A :class:`StopRequest` that ``signals`` set while the block runs; their former handlers
    come back after it. Outside the main thread, where Python cannot catch signals, no signal
    sets it (the signals keep their handlers)."""
    request = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield request
        return
    previous = {sig: signal.signal(sig, request._handle) for sig in signals}
    try:
        yield request
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
