"""How faithfully a shake table reproduced its motion: tracking over the motion's band, spectrum ratio.

What a shake-table lab checks after a run (and what ``vlab iterate`` drives
down):

* the **table's target** is the acceleration of its displacement reference
  (:func:`vlab.loading.table.displacement_reference`: the motion high-passed
  at ``table.highpass_hz``, what the table can reproduce within its stroke);
* the **motion's band** holds the target's energy from 1 % to 95 %
  (cumulative periodogram), Hz — not 99 %: above the top 5 % a table's
  accelerometer is dominated by what does not repeat from run to run (jhu-4story:
  its servo and oil column answer the transducers' noise with about 10 % of the
  target's RMS between 45 and 200 Hz, different at every seed), which no drive
  can correct and no lab evaluates as tracking;
* **tracking** over that band: the table accelerometer and the target, both
  low-passed at the band's top (zero-phase 4th-order Butterworth: the
  accelerometer's white noise above the motion is not a tracking error), RMS
  and peak error in per cent of the target, and the delay by
  cross-correlation; the unfiltered RMS error is kept beside it;
* the **response-spectrum ratio**: 5 %-damped pseudo-acceleration spectrum of
  the table accelerometer over the target's, at 40 log-spaced frequencies
  over the band, min and max.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from vlab import metrics
from vlab.motion.spectrum import response_spectrum

__all__ = ["motion_band", "band_tracking", "spectrum_ratio", "table_fidelity",
           "following_motion", "following_support"]

#: the fractions of the target's energy that bound the motion's band
BAND_ENERGY = (0.01, 0.95)
#: frequencies of the spectrum ratio over the band
SPECTRUM_POINTS = 40
#: damping of the response spectra
SPECTRUM_DAMPING = 0.05


def motion_band(target: np.ndarray, dt: float) -> tuple[float, float]:
    """The band (Hz) holding 1 % … 95 % of the energy of ``target`` (capped at 0.4/dt)."""
    f, p = signal.periodogram(np.asarray(target, float), 1.0 / dt)
    c = np.cumsum(p)
    if c[-1] <= 0:
        return float(f[1]), float(0.4 / dt)
    c /= c[-1]
    lo = float(f[max(1, int(np.searchsorted(c, BAND_ENERGY[0])))])
    hi = float(min(f[min(len(f) - 1, int(np.searchsorted(c, BAND_ENERGY[1])))], 0.4 / dt))
    return lo, max(hi, 2 * lo)


def _lowpass(x: np.ndarray, f_hi: float, dt: float) -> np.ndarray:
    sos = signal.butter(4, f_hi, fs=1.0 / dt, output="sos")
    return signal.sosfiltfilt(sos, x)


def band_tracking(measured: np.ndarray, target: np.ndarray, dt: float, f_hi: float) -> dict:
    """RMS and peak error (%), delay (ms) of ``measured`` on ``target`` below ``f_hi``; raw RMS (%)."""
    m, t = np.asarray(measured, float), np.asarray(target, float)
    lm, lt = _lowpass(m, f_hi, dt), _lowpass(t, f_hi, dt)
    return {"rms_error_pct": round(metrics.rms_error_pct(lm, lt), 3),
            "peak_error_pct": round(metrics.peak_error_pct(lm, lt), 3),
            "delay_ms": round(1e3 * metrics.delay_by_xcorr(lt, lm, dt), 3),
            "unfiltered_rms_error_pct": round(metrics.rms_error_pct(m, t), 3)}


def spectrum_ratio(measured: np.ndarray, target: np.ndarray, dt: float,
                   band: tuple[float, float]) -> dict:
    """Min and max of the 5 %-damped spectrum of ``measured`` over ``target``'s across ``band``."""
    f = np.geomspace(band[0], band[1], SPECTRUM_POINTS)
    sm = response_spectrum(measured, dt, f, SPECTRUM_DAMPING)
    st = response_spectrum(target, dt, f, SPECTRUM_DAMPING)
    r = sm / np.maximum(st, 1e-300)
    return {"min": round(float(np.min(r)), 4), "max": round(float(np.max(r)), 4),
            "band_hz": [round(band[0], 4), round(band[1], 3)], "damping": SPECTRUM_DAMPING}


#: fewest samples a record needs for the band filters (zero-phase, padded 15 samples each side);
#: a run stopped in its first steps has no table fidelity to state
MIN_SAMPLES = 64


def table_fidelity(measured: np.ndarray, target: np.ndarray, motion: np.ndarray | None,
                   dt: float) -> dict | None:
    """The report's ``table_fidelity`` entry (None for a record under :data:`MIN_SAMPLES`).

    Parameters
    ----------
    measured : ndarray
        Table accelerometer, m/s², at the loop samples.
    target : ndarray
        The table's target acceleration, m/s²: its displacement reference's, or
        the computed support's where the table follows one.
    motion : ndarray or None
        The target motion itself (not high-passed), m/s²; None where the table
        follows a computed support (the ground motion is then not what the
        table should reproduce: the spectrum ratio is taken on ``target``).
    dt : float
        Loop step, s.
    """
    if len(measured) < MIN_SAMPLES:
        return None
    band = motion_band(target, dt)
    out = {"band_hz": [round(band[0], 4), round(band[1], 3)],
           "target": "the motion's reference" if motion is not None else "the computed support",
           "vs_table_target": band_tracking(measured, target, dt, band[1])}
    if motion is not None:
        out["vs_target_motion"] = band_tracking(measured, motion, dt, band[1])
    out["spectrum_ratio"] = spectrum_ratio(measured, target if motion is None else motion, dt, band)
    return out


def _samples(column) -> np.ndarray:
    """A record column at the loop samples, t = 0 (at rest) first."""
    return np.r_[0.0, np.asarray(column, float)]


def following_motion(measured, ground_acc: np.ndarray, dt: float, highpass_hz: float) -> tuple:
    """``table_acceleration`` of a table that reproduces the motion (its high-passed reference).

    ``measured``: the accelerometer's record column, m/s².
    """
    from vlab.loading.table import displacement_reference
    return _samples(measured), displacement_reference(ground_acc, dt, highpass_hz)[2], True


def following_support(measured, target, dt: float, target_is_displacement: bool = False) -> tuple:
    """``table_acceleration`` of a table that follows a computed support.

    ``measured``: the accelerometer's record column, m/s²; ``target``: the
    table's target column, m/s² (or m with ``target_is_displacement``: its
    central second difference, no lag).
    """
    x = _samples(target)
    if target_is_displacement:
        a = np.zeros_like(x)
        a[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / dt ** 2
        a[-1] = a[-2] if len(a) > 2 else 0.0
        x = a
    return _samples(measured), x, False
