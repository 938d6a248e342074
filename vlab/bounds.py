"""Resource bounds: a rehearsal that would need more memory or time than sensible
is refused up front, with one line giving the size asked for and the bound.

* a rehearsal simulates at most :data:`MAX_DURATION_S` seconds (one hour of
  lab time) and :data:`MAX_STEPS` control steps;
* a motion (generated or read) holds at most :data:`MAX_MOTION_SAMPLES`
  samples, and a record file is at most :data:`MAX_RECORD_BYTES` large;
* the histories (one float64 per record column, per joint of the physical
  half and per sensor's pre-drawn noise, per control step) stay within
  :data:`HISTORY_BUDGET_BYTES`. Per simulated second that is
  ``8 B × rate × (columns + joints + sensors)``: measured for the presets
  (record columns and joints; the pre-drawn sensor noise adds 8 B × rate per
  sensor) berkeley-insulator 0.43 MB/s, ub-3story 0.51, lehigh-3story 0.70,
  lehigh-9story 1.34 (1024 Hz), vrths-benchmark 1.61 (4096 Hz); the budget
  holds the hour for all but vrths-benchmark at 4096 Hz (≈ 44 min).

The environment variable ``VLAB_HISTORY_BUDGET_GB`` raises or lowers the budget.
"""

from __future__ import annotations

import math
import os
from typing import Any, Optional

from vlab.errors import InputError

#: longest simulated duration of one rehearsal, s
MAX_DURATION_S = 3600.0
#: most control steps of one rehearsal (an hour at 4096 Hz is 14.7 M)
MAX_STEPS = 16_000_000
#: most samples of a ground-motion record (a day at 200 Hz is 17.3 M)
MAX_MOTION_SAMPLES = 20_000_000
#: largest record file read, bytes
MAX_RECORD_BYTES = 512 * 2 ** 20
#: memory the histories of one rehearsal may take, bytes (default 4 GiB)
HISTORY_BUDGET_BYTES = 4 * 2 ** 30


def history_budget_bytes() -> int:
    """The history budget, bytes (``VLAB_HISTORY_BUDGET_GB`` overrides the default)."""
    text = os.environ.get("VLAB_HISTORY_BUDGET_GB")
    if text:
        try:
            gb = float(text)
            if math.isfinite(gb) and gb > 0:
                return int(gb * 2 ** 30)
        except ValueError:
            pass
    return HISTORY_BUDGET_BYTES


def check_seed(seed: Any) -> Optional[int]:
    """``seed`` as an int in [0, 2**63), or InputError (None passes).

    Parameters
    ----------
    seed : int, str or None
        The ``--seed`` value.
    """
    if seed is None:
        return None
    try:
        if isinstance(seed, bool):
            raise ValueError
        s = int(seed)
        if isinstance(seed, float) and not seed.is_integer():
            raise ValueError
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"--seed {seed!r}: expected a whole number from 0 to 2**63-1") from None
    if not 0 <= s < 2 ** 63:
        raise InputError(f"--seed {seed!r}: expected a whole number from 0 to 2**63-1 "
                         f"(a seed is not signed)")
    return s


def check_duration(duration_s: float, what: str = "duration") -> None:
    """Refuse a simulated duration over :data:`MAX_DURATION_S`.

    Parameters
    ----------
    duration_s : float
        Requested length, s.
    what : str
        How the value was given, for the message.
    """
    if not duration_s <= MAX_DURATION_S:
        raise InputError(f"{what} {duration_s:g} s: longer than the longest rehearsal vlab runs, "
                         f"{MAX_DURATION_S:g} s (one hour of lab time)")


def check_steps(duration_s: float, dt: float) -> int:
    """The control steps of a run of ``duration_s`` at step ``dt``; refuse too many.

    Parameters
    ----------
    duration_s : float
        Simulated length, s.
    dt : float
        Control step, s.
    """
    check_duration(duration_s, "motion")
    steps = duration_s / dt
    if not steps <= MAX_STEPS:
        raise InputError(f"{duration_s:g} s at {1 / dt:g} Hz is {steps:.3g} control steps: more than "
                         f"the bound of {MAX_STEPS:.3g} steps per rehearsal")
    return int(steps)


def check_samples(n: float, what: str) -> None:
    """Refuse a motion of more than :data:`MAX_MOTION_SAMPLES` samples.

    Parameters
    ----------
    n : float
        Samples asked for.
    what : str
        The motion, for the message (``synthetic:clough-penzien``).
    """
    if not n <= MAX_MOTION_SAMPLES:
        raise InputError(f"{what}: {n:.3g} samples ({8 * n / 2 ** 30:.3g} GiB): more than the bound "
                         f"of {MAX_MOTION_SAMPLES:.3g} samples per motion")


def check_file_size(path: Any, what: str) -> None:
    """Refuse a record file larger than :data:`MAX_RECORD_BYTES`.

    Parameters
    ----------
    path : str or path-like
        The file.
    what : str
        Its kind, for the message.
    """
    size = os.path.getsize(path)
    if size > MAX_RECORD_BYTES:
        raise InputError(f"{what} {os.fspath(path)!r}: {size / 2 ** 20:.0f} MiB, larger than the "
                         f"bound of {MAX_RECORD_BYTES / 2 ** 20:.0f} MiB for a record file")


def check_history(n_steps: int, values_per_step: int, dt: float) -> int:
    """Refuse histories larger than the budget; return their size, bytes.

    Parameters
    ----------
    n_steps : int
        Control steps.
    values_per_step : int
        float64 values kept per step (record columns, joints, sensors).
    dt : float
        Control step, s.
    """
    size = 8 * n_steps * values_per_step
    budget = history_budget_bytes()
    if size > budget:
        per_s = 8 * values_per_step / dt
        raise InputError(f"histories of {n_steps * dt:g} s need {size / 2 ** 30:.3g} GiB "
                         f"({per_s / 2 ** 20:.3g} MiB per simulated second): more than the budget of "
                         f"{budget / 2 ** 30:.3g} GiB (VLAB_HISTORY_BUDGET_GB)")
    return size
