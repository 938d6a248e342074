"""Response spectra: the exact SDOF response to a sampled record, and the IEEE 693 RRS.

:func:`response_spectrum` solves ``ü + 2ζω u̇ + ω² u = −a_g(t)`` from rest for
many oscillators with the exact recursion for an acceleration that is linear
between samples (Nigam & Jennings 1969). The recursion is written as a
second-order digital filter per oscillator; :func:`sdof_peaks` runs the
filters in compiled code with the arithmetic of :func:`scipy.signal.lfilter`
(transposed direct form II), keeping only each oscillator's peak: 200
frequencies × 20 000 samples take a few hundredths of a second.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg, signal

from vlab import jit
from vlab.errors import InputError
from vlab.jit import njit

__all__ = ["response_spectrum", "sdof_filters", "sdof_displacements", "sdof_peaks", "ieee693_rrs",
           "ieee693_beta", "IEEE693_LEVELS"]

#: Factor on the High-level IEEE 693 spectrum for each qualification level.
IEEE693_LEVELS = {"moderate": 0.5, "high": 1.0, "performance": 2.0}


def _check_damping(damping) -> float:
    try:
        z = float(damping)
    except (TypeError, ValueError):
        raise InputError(f"damping ratio {damping!r}: expected a number in [0, 1) (0.05 = 5 %)") from None
    if not np.isfinite(z) or not 0.0 <= z < 1.0:
        raise InputError(f"damping ratio {damping!r}: expected a number in [0, 1) (0.05 = 5 %)")
    return z


def _check_freqs(freqs_hz) -> np.ndarray:
    f = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
    if f.ndim != 1 or f.size == 0:
        raise InputError(f"frequencies: expected a non-empty 1-D array in Hz, found shape {f.shape}")
    if not np.all(np.isfinite(f)) or np.any(f <= 0.0):
        bad = f[~(np.isfinite(f) & (f > 0))][0]
        raise InputError(f"frequency {bad!r} Hz: expected finite frequencies > 0 Hz")
    return f


def sdof_filters(freqs_hz, dt: float, damping: float):
    """Digital filters from ground acceleration to SDOF relative displacement.

    Parameters
    ----------
    freqs_hz : array_like
        Natural frequencies of the oscillators, Hz (> 0).
    dt : float
        Sample interval of the ground acceleration, s.
    damping : float
        Damping ratio of every oscillator (0.05 = 5 %).

    Returns
    -------
    b : ndarray, shape (n, 3)
        Numerator coefficients (in powers of z⁻¹) for each oscillator.
    a : ndarray, shape (n, 3)
        Denominator coefficients, ``a[:, 0] = 1``.
    zi_gain : ndarray, shape (n, 2)
        Initial filter state per unit first sample ``a_g[0]``, for
        :func:`scipy.signal.lfilter` (transposed direct form), that makes the
        oscillator start at rest at ``t = 0`` although ``a_g(0) ≠ 0``.

    Notes
    -----
    With the state ``x = (u, u̇)`` and ``a_g`` linear over each step, the exact
    update is ``x[k+1] = Φ x[k] + Γ0 a[k] + Γ1 a[k+1]``; Φ, Γ0 and Γ1 come
    from the matrix exponential of the system augmented with ``a_g`` and its
    (constant) slope, which is the Nigam–Jennings recursion written in matrix
    form (valid for any damping). Its transfer function to ``u`` is the
    second-order filter returned here.
    """
    f = _check_freqs(freqs_hz)
    z = _check_damping(damping)
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"time step {dt!r} s: expected a finite number > 0 s")
    w = 2.0 * np.pi * f
    n = f.size
    M = np.zeros((n, 4, 4))
    M[:, 0, 1] = 1.0
    M[:, 1, 0] = -w ** 2
    M[:, 1, 1] = -2.0 * z * w
    M[:, 1, 2] = -1.0          # ü = ... − a_g
    M[:, 2, 3] = 1.0           # a_g' = slope (constant over the step)
    E = linalg.expm(M * dt)
    Phi = E[:, :2, :2]
    Ga = E[:, :2, 2]           # response to a_g[k]
    Gs = E[:, :2, 3]           # response to the slope (a[k+1] − a[k]) / dt
    B = Ga - Gs / dt           # x[k+1] = Phi x[k] + B a[k] + C a[k+1]
    C = Gs / dt
    tr = Phi[:, 0, 0] + Phi[:, 1, 1]
    det = Phi[:, 0, 0] * Phi[:, 1, 1] - Phi[:, 0, 1] * Phi[:, 1, 0]
    g = np.einsum("nij,nj->ni", Phi, C) + B      # w[k+1] = Phi w[k] + g a[k], x = w + C a
    b = np.empty((n, 3))
    b[:, 0] = C[:, 0]
    b[:, 1] = g[:, 0] - C[:, 0] * tr
    b[:, 2] = -Phi[:, 1, 1] * g[:, 0] + Phi[:, 0, 1] * g[:, 1] + C[:, 0] * det
    a = np.empty((n, 3))
    a[:, 0] = 1.0
    a[:, 1] = -tr
    a[:, 2] = det
    # start at rest: u[0] = 0 and u[1] = B0 a0 + C0 a1 (transposed direct form II state)
    zi = np.empty((n, 2))
    zi[:, 0] = -b[:, 0]
    zi[:, 1] = B[:, 0] - b[:, 1]
    return b, a, zi


def sdof_displacements(acc, dt: float, freqs_hz, damping: float) -> np.ndarray:
    """Relative displacement histories of SDOF oscillators under a ground acceleration.

    Parameters
    ----------
    acc : array_like
        Ground acceleration, m/s², sampled every ``dt`` from ``t = 0``.
    dt : float
        Sample interval, s.
    freqs_hz : array_like
        Natural frequencies, Hz.
    damping : float
        Damping ratio (0.05 = 5 %).

    Returns
    -------
    ndarray, shape (len(freqs_hz), len(acc))
        ``u`` of each oscillator, m, starting from rest at ``t = 0``.
    """
    x = np.asarray(acc, dtype=float)
    if x.ndim != 1 or x.size == 0:
        raise InputError(f"ground acceleration: expected a non-empty 1-D array, found shape {x.shape}")
    b, a, zi = sdof_filters(freqs_hz, dt, damping)
    out = np.empty((b.shape[0], x.size))
    for i in range(b.shape[0]):
        out[i], _ = signal.lfilter(b[i], a[i], x, zi=zi[i] * x[0])
    return out


def response_spectrum(acc, dt: float, freqs_hz, damping: float = 0.05) -> np.ndarray:
    """Pseudo-acceleration response spectrum ``Sa = ω² max|u|``.

    Parameters
    ----------
    acc : array_like
        Ground acceleration, m/s², sampled every ``dt`` from ``t = 0``
        (linear between samples).
    dt : float
        Sample interval, s.
    freqs_hz : array_like
        Oscillator frequencies, Hz (> 0).
    damping : float
        Damping ratio of the oscillators (0.05 = 5 %), in [0, 1).

    Returns
    -------
    ndarray
        Sa at each frequency, m/s² (same shape as ``freqs_hz`` flattened).

    Notes
    -----
    The peak is taken over the samples of the record only (append zeros with
    :meth:`Motion.padded` to include the free vibration after it). The exact
    recursion does not lose accuracy when ``f·dt`` is large, but the peak
    between samples is missed: for ``f`` above ≈ 1/(10·dt) the sampled peak
    can be a few per cent low.
    """
    f = _check_freqs(freqs_hz)
    x = np.asarray(acc, dtype=float)
    if x.ndim != 1 or x.size == 0:
        raise InputError(f"ground acceleration: expected a non-empty 1-D array, found shape {x.shape}")
    b, a, zi = sdof_filters(f, dt, damping)
    peak = np.empty(f.size)
    sdof_peaks(b, a, zi, np.ascontiguousarray(x), peak)    # one oscillator at a time: no n_f × n array
    return (2.0 * np.pi * f) ** 2 * peak


def sdof_peaks(b, a, zi_gain, x, peak) -> None:
    """Peak ``|u|`` of each oscillator's filter over a record.

    ``max(abs(scipy.signal.lfilter(b[i], a[i], x, zi=zi_gain[i] * x[0])[0]))``
    for every ``i``: compiled (:func:`_sdof_peaks_kernel`, the same arithmetic,
    bit for bit) when the kernels are, else with SciPy.

    Parameters
    ----------
    b, a : ndarray, shape (n, 3)
        Numerator and denominator of every oscillator (:func:`sdof_filters`).
    zi_gain : ndarray, shape (n, 2)
        Initial state per unit first sample.
    x : ndarray
        The record (ground acceleration), m/s², contiguous.
    peak : ndarray, shape (n,)
        Filled with the peak of each output (NaN if the output has one).
    """
    if jit.ENABLED:
        _sdof_peaks_kernel(b, a, zi_gain, x, peak)
        return
    for i in range(b.shape[0]):
        peak[i] = np.max(np.abs(signal.lfilter(b[i], a[i], x, zi=zi_gain[i] * x[0])[0]))


@njit
def _sdof_peaks_kernel(b, a, zi_gain, x, peak) -> None:
    """:func:`sdof_peaks` in compiled code: SciPy's ``lfilter`` arithmetic, peaks only.

    Transposed direct form II, coefficients divided by ``a[i, 0]``, as
    ``scipy.signal.lfilter``; the oscillators run side by side (independent
    recursions), which keeps the processor busy.

    Parameters
    ----------
    b, a : ndarray, shape (n, 3)
        Numerator and denominator of every oscillator (:func:`sdof_filters`).
    zi_gain : ndarray, shape (n, 2)
        Initial state per unit first sample.
    x : ndarray
        The record (ground acceleration), m/s².
    peak : ndarray, shape (n,)
        Filled with the peak of each output (NaN if the output has one).
    """
    n = b.shape[0]
    c = np.empty((5, n))            # b0, b1, b2, a1, a2 of each oscillator
    z = np.empty((2, n))            # its state
    for i in range(n):
        a0 = a[i, 0]
        c[0, i], c[1, i], c[2, i] = b[i, 0] / a0, b[i, 1] / a0, b[i, 2] / a0
        c[3, i], c[4, i] = a[i, 1] / a0, a[i, 2] / a0
        z[0, i], z[1, i] = zi_gain[i, 0] * x[0], zi_gain[i, 1] * x[0]
        peak[i] = 0.0
    b0, b1, b2, a1, a2, z0, z1 = c[0], c[1], c[2], c[3], c[4], z[0], z[1]
    for k in range(x.size):         # the oscillators side by side: independent recursions
        xn = x[k]
        for i in range(n):
            y = z0[i] + b0[i] * xn
            z0[i] = z1[i] + xn * b1[i] - y * a1[i]
            z1[i] = xn * b2[i] - y * a2[i]
            m = abs(y)
            if m > peak[i] or m != m:
                peak[i] = m


def ieee693_beta(damping: float) -> float:
    """Damping factor β of the IEEE 693-2005 required response spectrum.

    Parameters
    ----------
    damping : float
        Damping ratio (0.02 = 2 %), > 0.

    Returns
    -------
    float
        ``β = (3.21 − 0.68 ln d) / 2.1156`` with ``d`` the damping in per cent
        (β = 1 at 5 %, 1.29 at 2 %).
    """
    z = _check_damping(damping)
    if z <= 0.0:
        raise InputError(f"damping ratio {damping!r}: the IEEE 693 spectrum needs damping > 0")
    return (3.21 - 0.68 * np.log(100.0 * z)) / 2.1156


def ieee693_rrs(freqs_hz, level: str = "high", damping: float = 0.02) -> np.ndarray:
    """IEEE 693-2005 required response spectrum, in g.

    Parameters
    ----------
    freqs_hz : array_like
        Frequencies, Hz (> 0).
    level : {"high", "moderate", "performance"}
        Qualification level: "high" (ZPA 0.5 g), "moderate" (half of high,
        ZPA 0.25 g) or the "performance" level (twice high, ZPA 1.0 g).
    damping : float
        Damping ratio of the spectrum (0.02 = 2 %).

    Returns
    -------
    ndarray
        Spectral acceleration, g, at each frequency.

    Notes
    -----
    High level, β from :func:`ieee693_beta`, f in Hz::

        Sa = 1.144 β f                          f < 1.1
           = 1.25 β                             1.1 ≤ f < 8
           = (13.2 β − 5.28)/f − 0.4 β + 0.66   8 ≤ f < 33
           = 0.5                                f ≥ 33

    The spec (LABS.md) states the first branch for f ≥ 0.3 Hz; below 0.3 Hz
    the same straight line is continued here (a choice; spectral matching in
    :func:`vlab.motion.synthetic.ieee693` only targets f ≥ 0.3 Hz).
    """
    f = _check_freqs(freqs_hz)
    key = str(level).lower()
    if key not in IEEE693_LEVELS:
        raise InputError(f"IEEE 693 level {level!r}: expected one of {', '.join(IEEE693_LEVELS)}")
    beta = ieee693_beta(damping)
    sa = np.where(
        f < 1.1, 1.144 * beta * f,
        np.where(f < 8.0, 1.25 * beta,
                 np.where(f < 33.0, (13.2 * beta - 5.28) / f - 0.4 * beta + 0.66, 0.5)))
    return IEEE693_LEVELS[key] * sa

