"""Error and delay measures used in reports (PRODUCT.md, METHODS.md "Evaluation")."""

from __future__ import annotations

import numpy as np


def delay_by_xcorr(target: np.ndarray, measured: np.ndarray, dt: float,
                   max_delay_s: float = 0.1) -> float:
    """Lag of ``measured`` behind ``target`` that maximises their cross-correlation.

    Parameters
    ----------
    target, measured : ndarray
        Equal-length histories sampled every ``dt``.
    dt : float
        Sample interval, s.
    max_delay_s : float
        Largest lag searched either way, s.

    Returns
    -------
    float
        The delay in s (positive when ``measured`` lags), refined below one
        sample by a parabola through the peak and its neighbours. Peaks
        equal to 1e-9 relative (a tie that rounding would decide, e.g. the
        two lags ±L of a response that grows the same way in both) go to the
        smallest lag, and between ±L to the positive one, so that the same
        histories give the same figure however they were computed.

    Notes
    -----
    The correlation at each lag is normalised by the energies of the two
    overlapping segments (a correlation coefficient per lag): the plain sum
    shrinks with the lag and pulls the peak of a low-frequency-dominated
    record, such as an earthquake, towards zero.
    """
    t = np.asarray(target, float) - np.mean(target)
    m = np.asarray(measured, float) - np.mean(measured)
    n = len(t)
    if n < 3 or not np.any(t) or not np.any(m):
        return 0.0
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    xc = np.fft.irfft(np.conj(np.fft.rfft(t, nfft)) * np.fft.rfft(m, nfft), nfft)
    max_lag = max(1, min(n - 1, int(round(max_delay_s / dt))))
    lags = np.arange(-max_lag, max_lag + 1)
    ct2 = np.concatenate([[0.0], np.cumsum(t * t)])
    cm2 = np.concatenate([[0.0], np.cumsum(m * m)])
    pos = np.maximum(lags, 0)
    neg = np.maximum(-lags, 0)
    e_t = ct2[n - pos] - ct2[neg]            # target samples overlapping at each lag
    e_m = cm2[n - neg] - cm2[pos]            # measured samples overlapping
    c = xc[lags % nfft] / np.sqrt(np.maximum(e_t * e_m, 1e-300))
    cmax = float(np.max(c))
    ties = np.flatnonzero(c >= cmax - 1e-9 * abs(cmax))
    i = int(ties[np.lexsort((-lags[ties], np.abs(lags[ties])))[0]])
    frac = 0.0
    if 0 < i < len(c) - 1:
        denom = c[i - 1] - 2 * c[i] + c[i + 1]
        if denom != 0:
            frac = 0.5 * (c[i - 1] - c[i + 1]) / denom
    return float((lags[i] + frac) * dt)


def rms(x: np.ndarray) -> float:
    """Root mean square of ``x``."""
    x = np.asarray(x, float)
    return float(np.sqrt(np.mean(x * x))) if x.size else 0.0


def rms_error_pct(result: np.ndarray, reference: np.ndarray) -> float:
    """``100·rms(result − reference)/rms(reference)`` (PRODUCT.md)."""
    ref = rms(reference)
    return 100.0 * rms(np.asarray(result) - np.asarray(reference)) / ref if ref > 0 else 0.0


def peak_error_pct(result: np.ndarray, reference: np.ndarray) -> float:
    """``100·|max|result| − max|reference||/max|reference|`` (PRODUCT.md)."""
    ref = float(np.max(np.abs(reference))) if np.size(reference) else 0.0
    if ref == 0:
        return 0.0
    return 100.0 * abs(float(np.max(np.abs(result))) - ref) / ref


def sigma_error_pct(result: np.ndarray, reference: np.ndarray) -> float:
    """``100·σ(result − reference)/σ(reference)`` (vRTHS benchmark J2, J4)."""
    s = float(np.std(reference))
    return 100.0 * float(np.std(np.asarray(result) - np.asarray(reference))) / s if s > 0 else 0.0


def max_error_pct(result: np.ndarray, reference: np.ndarray) -> float:
    """``100·max|result − reference|/max|reference|`` (vRTHS benchmark J3, J5)."""
    ref = float(np.max(np.abs(reference))) if np.size(reference) else 0.0
    return 100.0 * float(np.max(np.abs(np.asarray(result) - np.asarray(reference)))) / ref if ref > 0 else 0.0
