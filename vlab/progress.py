"""Progress of a long run, on a terminal or in a log.

On a terminal one line is kept up to date (``\\r``). When the stream is not
a terminal — a CI log, a file, a pipe — a plain line is printed every 10 %
of the run or every 30 s, whichever comes first, and once at the end, so a
log shows the run is alive without flooding it.
"""

from __future__ import annotations

import sys
import time
from typing import Callable, Optional

__all__ = ["LogCadence", "fraction_progress", "is_terminal", "LOG_STEP", "LOG_EVERY_S"]

#: a plain progress line at least every this fraction of the run ...
LOG_STEP = 0.10
#: ... or every this many seconds
LOG_EVERY_S = 30.0


def is_terminal(stream) -> bool:
    """Whether ``stream`` is an interactive terminal (False when it cannot say)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):        # no isatty, or a closed stream
        return False


class LogCadence:
    """When the next plain progress line is due: every :data:`LOG_STEP` or :data:`LOG_EVERY_S`.

    Parameters
    ----------
    step : float
        Fraction of the run between two lines.
    every_s : float
        Seconds between two lines when the run advances slowly.
    clock : callable
        Monotonic time in s (a test may pass its own).
    """

    def __init__(self, step: float = LOG_STEP, every_s: float = LOG_EVERY_S,
                 clock: Callable[[], float] = time.monotonic):
        self.step = float(step)
        self.every_s = float(every_s)
        self._clock = clock
        self._next_frac = self.step
        self._last_t = clock()
        self._ended = False

    def due(self, frac: float) -> bool:
        """True when a line should be printed for a run ``frac`` done (0–1); at 1 once."""
        if self._ended:
            return False
        now = self._clock()
        if frac >= 1.0:
            self._ended = True
            return True
        if frac + 1e-12 >= self._next_frac or now - self._last_t >= self.every_s:
            while self._next_frac <= frac + 1e-12:
                self._next_frac += self.step
            self._last_t = now
            return True
        return False


def fraction_progress(stream=None, label: str = "running") -> Callable[[float], None]:
    """A progress callback ``show(fraction)`` for one run (e.g. a rehearsal).

    Parameters
    ----------
    stream : file, optional
        Default ``sys.stderr`` (looked up when the callback is made).
    label : str
        The word in front of the figures.

    Returns
    -------
    callable
        On a terminal: a bar kept up to date on one line. Elsewhere: a plain
        line ``"  running  40 %  12.3 s"`` every 10 % or 30 s and at the end.
    """
    out: Optional[object] = sys.stderr if stream is None else stream
    start = time.perf_counter()
    tty = is_terminal(out)
    cadence = LogCadence()

    def show(frac: float) -> None:
        elapsed = time.perf_counter() - start
        if tty:
            bar = "#" * int(30 * frac)
            out.write(f"\r  {label} [{bar:<30}] {100 * frac:5.1f} %  {elapsed:5.1f} s")
            if frac >= 1.0:
                out.write("\n")
        elif cadence.due(frac):
            out.write(f"  {label} {100 * frac:5.1f} %  {elapsed:6.1f} s\n")
        else:
            return
        out.flush()
    return show
