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


def grows(lab: str, motion: str, overrides: dict, column: str, f_hz: float,
          pga_g: float = 0.05, duration: float = 5.0, window=(1.0, 3.5),
          compensator: str = "none") -> bool:
    """Whether ``column`` of the rehearsal grows after the pulse, band-passed at ``f_hz`` ± 30 %.

    A test stopped (an interlock or the instability monitor) counts as growing. Growing also
    needs the late band-passed amplitude above 1e-3 of the column's peak (not the floor a
    well-damped response decays to).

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
    dt = r.report["timing"]["dt_control_s"]
    y = r.record[column]
    sos = signal.butter(4, [0.7 * f_hz, 1.3 * f_hz], btype="band", fs=1 / dt, output="sos")
    x = signal.sosfiltfilt(sos, y)
    t = dt * np.arange(len(x))
    sel = (t >= window[0]) & (t <= window[1])
    late = np.max(np.abs(x[(t >= window[1] - 1.0) & (t <= window[1])]))
    return growth_rate(t[sel], x[sel], 0.2) > 0 and late > 1e-3 * np.max(np.abs(y))


def bisect_delay(unstable_at: Callable[[float], bool], predicted_ms: float, steps: int = 6,
                 lo: float = 0.5, hi: float = 1.5) -> tuple[float, float, float]:
    """The delay (ms) where ``unstable_at`` first holds, bisected in ``[lo, hi]`` × the prediction.

    Asserts the bracket: stable at its low end, unstable at its high end.

    Returns
    -------
    found, lo, hi : float
        The bracket's midpoint and ends after ``steps`` halvings, ms.
    """
    a, b = lo * predicted_ms, hi * predicted_ms
    assert not unstable_at(a), f"unstable already at {a:.3f} ms"
    assert unstable_at(b), f"still stable at {b:.3f} ms"
    for _ in range(steps):
        mid = 0.5 * (a + b)
        a, b = (a, mid) if unstable_at(mid) else (mid, b)
    return 0.5 * (a + b), a, b
