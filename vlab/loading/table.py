"""Shake-table reference generation: a target acceleration turned into a displacement.

A table under displacement control needs a displacement reference whose second
derivative is the target acceleration. Integrating a record twice drifts (any
offset or low-frequency error grows like t²), so the double integration is done
in the frequency domain with a zero-phase high-pass: ``X(f) = −A(f)/(2πf)²·H(f)``
with ``|H|`` a Butterworth high-pass magnitude. The whole record is known before
the test (the ground motion is pre-defined), so this is done once, offline.

The zero-phase filter leaves the reference slightly off zero at t = 0; a table
at rest cannot jump there, so the initial offset and velocity are removed by a
baseline that fades out with a cosine over the first ``1/highpass_hz``
seconds (its acceleration is of the order of the offset times (π·f_hp)²:
millimetres per second squared).
"""

from __future__ import annotations

import numpy as np


def displacement_reference(acc: np.ndarray, dt: float, highpass_hz: float = 0.1,
                           order: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Drift-free displacement, velocity and acceleration references of a table.

    Parameters
    ----------
    acc : ndarray
        Target acceleration, m/s², sampled every ``dt``.
    dt : float
        Sample interval, s.
    highpass_hz : float
        Corner of the zero-phase Butterworth high-pass, Hz.
    order : int
        Order of the high-pass.

    Returns
    -------
    (disp, vel, acc) : tuple of ndarray
        m, m/s, m/s²; ``acc`` is the second derivative of ``disp``: the
        high-passed target the table can reproduce within its stroke.
    """
    a = np.asarray(acc, float)
    n = len(a)
    nfft = 1 << int(np.ceil(np.log2(max(2 * n, 16))))
    spec = np.fft.rfft(a, nfft)
    f = np.fft.rfftfreq(nfft, dt)
    h = np.zeros_like(f)
    nz = f > 0
    h[nz] = 1.0 / np.sqrt(1.0 + (highpass_hz / f[nz]) ** (2 * order))
    w = 2 * np.pi * f
    a_f = spec * h
    v_f = np.zeros_like(spec)
    x_f = np.zeros_like(spec)
    v_f[nz] = a_f[nz] / (1j * w[nz])
    x_f[nz] = -a_f[nz] / (w[nz] ** 2)
    disp = np.fft.irfft(x_f, nfft)[:n]
    vel = np.fft.irfft(v_f, nfft)[:n]
    t = np.arange(n) * dt
    ramp = min(1.0 / highpass_hz, t[-1] if n > 1 else 0.0)
    if ramp > 0:
        fade = np.where(t < ramp, 0.5 * (1 + np.cos(np.pi * np.minimum(t, ramp) / ramp)), 0.0)
        disp = disp - (disp[0] + vel[0] * t) * fade
        vel = np.gradient(disp, dt)
    acc_ref = np.gradient(vel, dt)
    return disp, vel, acc_ref
