"""Progress in a log (issue 30): a plain line every 10 % or 30 s when stderr is not a terminal.

The clock is the test's own (:class:`vlab.progress.LogCadence` takes one), so the 30 s rule is
checked without waiting 30 s.
"""

from __future__ import annotations

import io
import math

from vlab.cases import run_cases, terminal_progress
from vlab.progress import LOG_EVERY_S, LogCadence, fraction_progress


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_line_every_tenth_of_the_run_and_one_at_the_end():
    cadence = LogCadence(clock=_Clock())             # the clock stands still: fractions only
    due = [k for k in range(1001) if cadence.due(k / 1000)]
    assert due == [100, 200, 300, 400, 500, 600, 700, 800, 900, 1000]
    assert not cadence.due(1.0)                      # the end is told once


def test_a_line_every_30_s_when_the_run_advances_slowly():
    clock = _Clock()
    cadence = LogCadence(clock=clock)
    lines = []
    for k in range(600):                             # 0.01 % per second: 600 s, 6 % done
        clock.t = float(k)
        if cadence.due(k * 1e-4):
            lines.append(k)
    assert lines == list(range(30, 600, 30))
    assert LOG_EVERY_S == 30.0


def test_a_jump_past_several_tenths_is_one_line():
    cadence = LogCadence(clock=_Clock())
    assert cadence.due(0.35) and not cadence.due(0.39) and cadence.due(0.40)


def test_rehearsal_progress_in_a_log_is_plain_lines():
    log = io.StringIO()
    show = fraction_progress(log)
    for k in range(0, 201):
        show(k / 200)
    lines = log.getvalue().splitlines()
    assert len(lines) == 10 and "\r" not in log.getvalue()
    assert lines[0].split()[:2] == ["running", "10.0"] and lines[-1].split()[1] == "100.0"


def test_rehearsal_progress_on_a_terminal_is_one_line_kept_up_to_date():
    tty = _Tty()
    show = fraction_progress(tty)
    for k in range(0, 201):
        show(k / 200)
    text = tty.getvalue()
    assert text.count("\r") == 201 and text.count("\n") == 1


def test_cases_progress_in_a_log_is_plain_lines():
    """run_cases with 20 cases, stderr a file: a line per 2 cases, the last '20/20 done'."""
    log = io.StringIO()
    out = run_cases(math.sqrt, [float(i) for i in range(20)], workers=1,
                    progress=terminal_progress(log))
    assert len(out) == 20
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    assert [ln.split()[0] for ln in lines] == [f"{2 * k}/20" for k in range(1, 11)]
    assert lines[-1].strip().endswith("done")
