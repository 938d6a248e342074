"""Ctrl-C and SIGTERM as a lab's stop button: finish the step, keep what was done.

Inside :func:`stop_on_signals`, SIGINT and SIGTERM do not raise: they set
:data:`STOP`, which the RTHS loop (:meth:`vlab.hybrid.loop.HybridTest.run`)
reads once per control step and answers by ending the run at that step
boundary with status ``"interrupted"``. The caller then writes the report and
the histories up to that step and exits ``128 + signal number`` (130 for
SIGINT, 143 for SIGTERM). A second signal while the outputs are being written
is deferred too; the outputs are atomic (:mod:`vlab.atomic`), so even a
``kill -9`` leaves no truncated file.

Outside the context manager (the Python API by default) Ctrl-C raises
:class:`KeyboardInterrupt` as usual.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator, Optional


class StopRequest:
    """The stop flag the loop reads every step.

    Attributes
    ----------
    requested : bool
        True once a stop signal arrived.
    signum : int or None
        The signal that asked for the stop.
    """

    __slots__ = ("requested", "signum")

    def __init__(self) -> None:
        self.requested = False
        self.signum: Optional[int] = None

    def set(self, signum: int) -> None:
        """Ask the running loop to stop (called from a signal handler).

        Parameters
        ----------
        signum : int
            The signal received.
        """
        if self.signum is None:
            self.signum = signum
        self.requested = True

    def clear(self) -> None:
        """Forget a past request."""
        self.requested = False
        self.signum = None

    @property
    def exit_status(self) -> int:
        """``128 + signal number`` (130 for SIGINT, 143 for SIGTERM), or 0 without a stop."""
        return 128 + int(self.signum) if self.signum is not None else 0

    @property
    def signal_name(self) -> str:
        """``SIGINT``, ``SIGTERM`` … (empty without a stop)."""
        if self.signum is None:
            return ""
        try:
            return signal.Signals(self.signum).name
        except ValueError:
            return f"signal {self.signum}"


#: The process-wide stop flag.
STOP = StopRequest()


@contextlib.contextmanager
def stop_on_signals(signals=(signal.SIGINT, signal.SIGTERM)) -> Iterator[StopRequest]:
    """Turn ``signals`` into a stop request for the duration of the block.

    Parameters
    ----------
    signals : tuple of int
        The signals to catch (default SIGINT and SIGTERM).

    Yields
    ------
    StopRequest
        :data:`STOP`, cleared on entry.
    """
    STOP.clear()
    if threading.current_thread() is not threading.main_thread():
        yield STOP  # signal handlers can only be set from the main thread
        return
    previous = {}
    for s in signals:
        previous[s] = signal.signal(s, lambda signum, frame: STOP.set(signum))
    try:
        yield STOP
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
