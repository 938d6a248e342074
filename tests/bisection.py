"""The critical delay found on the full simulation: a bisection on rehearsals with a pure-delay
loading system, for checking ``vlab stability``'s prediction (shared by the labs' tests).

Each step rehearses the lab on a broadband ground pulse (a 10 ms Gaussian, to ≈ 30 Hz, then
rest) with the loading system a pure delay τ late, and asks whether a response grows after the
pulse near the predicted crossing frequency (:func:`grows`); :func:`bisect_delay` halves the
bracket ``[lo, hi]`` × the prediction a given number of times.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy import signal

from vlab.rehearsal import rehearse
from vlab.stability import growth_rate


def pulse(path, duration_s: float = 5.0):
    """A 10 ms Gaussian ground pulse at 0.2 s, then rest to ``duration_s``: a motion file."""
    t = np.arange(0.0, duration_s + 1e-9, 0.005)
    acc = np.exp(-((t - 0.2) / 0.01) ** 2)
    path.write_text("".join(f"{a:.4f},{b:.6f}\n" for a, b in zip(t, acc)))
    return str(path)


def grows_near(x: np.ndarray, dt: float, f_hz: float, window=(1.0, 3.5), late=None,
               floor: float = 1e-3) -> bool:
    """Whether the record ``x`` grows after the pulse near ``f_hz``.

    ``x`` band-passed (4th-order Butterworth, 0.7–1.3 × ``f_hz``, zero phase); its envelope's
    growth rate over ``window`` (s, :func:`vlab.stability.growth_rate`) positive, and the band's
    amplitude over ``late`` (s; default the window's last second) above ``floor`` × the
    record's peak (not the floor a well-damped mode decays to: the ripple a motion's
    processing leaves in the record).
    """
    x = np.asarray(x, float)
    late = (window[1] - 1.0, window[1]) if late is None else late
    sos = signal.butter(4, [0.7 * f_hz, 1.3 * f_hz], btype="band", fs=1 / dt, output="sos")
    xb = signal.sosfiltfilt(sos, x)
    t = dt * np.arange(len(xb))
    sel = (t >= window[0]) & (t <= window[1])
    tail = np.max(np.abs(xb[(t >= late[0]) & (t <= late[1])]))
    return growth_rate(t[sel], xb[sel], 0.2) > 0 and tail > floor * np.max(np.abs(x))


def grows(lab: str, motion: str, overrides: dict, column: str, f_hz: float,
          pga_g: float = 0.05, duration: float = 5.0, window=(1.0, 3.5),
          compensator: str = "none") -> bool:
    """Whether ``column`` of the rehearsal grows after the pulse (:func:`grows_near`).

    A test stopped (an interlock or the instability monitor) counts as growing.

    Parameters
    ----------
    lab : str
        Preset id or lab file.
    motion : str
        The pulse (:func:`pulse`).
    overrides : dict
        ``--set`` values, the pure-delay switches among them.
    column : str
        A record column (e.g. ``interface.drift``, ``hybrid.floor2.disp``).
    f_hz : float
        The predicted crossing frequency, Hz.
    pga_g, duration : float
        The pulse's peak (g) and the run's length (s).
    window : tuple of float
        Where the growth is measured, s (after the pulse).
    compensator : str
        ``none`` by default: the pure delay is the loop's whole delay (an adaptive
        compensator would adapt to it).
    """
    r = rehearse(lab, motion=motion, pga_g=pga_g, duration=duration, seed=1, overrides=overrides,
                 compensator=compensator)
    if r.status != "completed":
        return True
    return grows_near(r.record[column], r.report["timing"]["dt_control_s"], f_hz, window)


def bisect(unstable_at: Callable[[float], bool], lo: float, hi: float, steps: int = 6
           ) -> tuple[float, float, float]:
    """The delay (ms) where ``unstable_at`` first holds, bisected in ``[lo, hi]`` ms.

    Asserts the bracket: stable at its low end, unstable at its high end.

    Returns
    -------
    found, lo, hi : float
        The bracket's midpoint and ends after ``steps`` halvings, ms.
    """
    assert not unstable_at(lo), f"unstable already at {lo:.4g} ms"
    assert unstable_at(hi), f"still stable at {hi:.4g} ms"
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable_at(mid) else (mid, hi)
    return 0.5 * (lo + hi), lo, hi


def bisect_delay(unstable_at: Callable[[float], bool], predicted_ms: float, steps: int = 6,
                 lo: float = 0.5, hi: float = 1.5) -> tuple[float, float, float]:
    """:func:`bisect` over ``[lo, hi]`` × the predicted delay (ms)."""
    return bisect(unstable_at, lo * predicted_ms, hi * predicted_ms, steps)
