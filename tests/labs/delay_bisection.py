"""The bisection the labs' stability tests share: the delay at which the full simulation with a
pure-delay loading system first goes unstable after a broadband ground pulse.

Used by tests/labs/test_ub_3story_planning.py and test_lehigh_planning.py (berkeley's "stable
up to 100 ms" check reads the same growth rate).
"""

from __future__ import annotations

from typing import Callable

import numpy as np


def pulse(path, duration: float = 5.0) -> str:
    """A 10 ms Gaussian ground pulse (broadband to ≈ 30 Hz) at 0.2 s, then rest; a motion file."""
    t = np.arange(0.0, duration + 1e-9, 0.005)
    acc = np.exp(-((t - 0.2) / 0.01) ** 2)
    path.write_text("".join(f"{a:.4f},{b:.6f}\n" for a, b in zip(t, acc)))
    return str(path)


def grows_near(x: np.ndarray, dt: float, f_cr_hz: float, window=(1.0, 3.5),
               late=(2.5, 3.5), floor: float = 1e-3) -> bool:
    """Whether ``x`` grows near the crossing frequency after the pulse.

    ``x`` band-passed (4th-order Butterworth, 0.7–1.3 × ``f_cr_hz``, zero phase); its envelope's
    growth rate over ``window`` (s, :func:`vlab.stability.growth_rate`) positive, and the band's
    amplitude over ``late`` above ``floor`` × the record's peak (not the floor a well-damped mode
    decays to: the ripple a motion's processing leaves in the record).
    """
    from scipy import signal

    from vlab.stability import growth_rate
    x = np.asarray(x, float)
    sos = signal.butter(4, [0.7 * f_cr_hz, 1.3 * f_cr_hz], btype="band", fs=1 / dt, output="sos")
    xb = signal.sosfiltfilt(sos, x)
    t = dt * np.arange(len(xb))
    sel = (t >= window[0]) & (t <= window[1])
    tail = np.max(np.abs(xb[(t >= late[0]) & (t <= late[1])]))
    return growth_rate(t[sel], xb[sel], 0.2) > 0 and tail > floor * np.max(np.abs(x))


def bisect(grows: Callable[[float], bool], lo: float, hi: float, steps: int = 6):
    """The unstable delay bracketed by ``[lo, hi]`` (ms): ``grows(lo)`` must be False and
    ``grows(hi)`` True (asserted); ``steps`` halvings. Returns ``(found, lo, hi)``, ``found``
    the middle of the last bracket."""
    assert not grows(lo), f"unstable already at the bracket's lower end {lo:.4g} ms"
    assert grows(hi), f"still stable at the bracket's upper end {hi:.4g} ms"
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if grows(mid) else (mid, hi)
    return 0.5 * (lo + hi), lo, hi
