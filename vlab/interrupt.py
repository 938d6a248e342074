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


class Interrupted(KeyboardInterrupt):
    """Raised by :func:`raise_on_signals` for SIGINT or SIGTERM (a KeyboardInterrupt).

    Parameters
    ----------
    signum : int
        The signal received.

    Attributes
    ----------
    signum : int
    exit_status : int
        ``128 + signum`` (130 for SIGINT, 143 for SIGTERM).
    """

    def __init__(self, signum: int):
        super().__init__(f"interrupted by {_name(signum)}")
        self.signum = int(signum)

    @property
    def exit_status(self) -> int:
        """``128 + signal number``."""
        return 128 + self.signum


def _name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


class _Deferral(threading.local):
    depth = 0
    pending: Optional[int] = None


_DEFER = _Deferral()


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """A block that :func:`raise_on_signals` does not interrupt (e.g. writing one row).

    A signal that arrives inside it raises :class:`Interrupted` when the
    outermost such block ends.
    """
    _DEFER.depth += 1
    try:
        yield
    finally:
        _DEFER.depth -= 1
        if _DEFER.depth == 0 and _DEFER.pending is not None:
            signum, _DEFER.pending = _DEFER.pending, None
            raise Interrupted(signum)


def _raise(signum, frame) -> None:
    if _DEFER.depth > 0:
        if _DEFER.pending is None:
            _DEFER.pending = signum
        return
    raise Interrupted(signum)


@contextlib.contextmanager
def raise_on_signals(signals=(signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """Turn SIGINT and SIGTERM into :class:`Interrupted` for the duration of the block.

    For commands made of many short steps (``vlab sweep``, the Monte Carlo of
    ``vlab stability``): the exception unwinds them like Ctrl-C, keeping
    whatever was finished, and the command exits with
    :attr:`Interrupted.exit_status`. Inside :func:`deferred_signals` the
    exception waits for the end of the block. A signal ignored when the block
    starts (SIGINT of a job started in the background) stays ignored.

    Parameters
    ----------
    signals : tuple of int
        The signals to turn into the exception.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    for s in signals:
        if signal.getsignal(s) is signal.SIG_IGN:
            continue
        previous[s] = signal.signal(s, _raise)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _DEFER.pending = None
