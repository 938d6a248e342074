"""Tuning a table's three-variable controller at commissioning, from its identified FRF.

What a shake-table lab does before a test with the specimen on: excite the
valve with band-limited noise under a low commissioning gain, measure the
open-loop frequency responses from valve volts to the LVDT (``H_x``, m/V) and
to the table accelerometer (``H_a``, m/s² per V) — :func:`table_frf`, the
periodic estimate of :func:`vlab.identification.periodic_frf` — and choose the
gains of :class:`~vlab.loading.tvc.ThreeVariableController` on that measured
response (:func:`tune`):

1. **the table model** — the velocity response ``H_v = H_a/(jω)`` fitted by
   ``K_q e^{−sτ}/(1 + sτ_v) · ω_h²/(s² + 2ζ_h ω_h s + ω_h²)`` (valve velocity
   gain ``K_q``, m/s per V; the D/A hold and computation as a delay ``τ``; the
   spool's lag ``τ_v``; the oil column ``ω_h``, ``ζ_h``), for the report and
   the stability check;
2. **feedback** — on a small grid: displacement gain ``K_d`` for a loop
   crossover ``K_q K_d`` of 1–8 Hz, velocity gain ``K_v`` a fraction of
   ``1/K_q``, acceleration gain ``K_a`` adding ``Δζ = K_q K_a ω_h/2`` of
   damping to the oil column (0 … 0.6);
3. **feed-forward** — for each feedback, ``K_vf`` and ``K_af`` by linear least
   squares so that the predicted closed loop from the reference to the table
   acceleration is flat (1) over the tuning band, on the *measured* response
   (the feed-forward enters the closed loop linearly);
4. **stability** — a candidate is kept only when the loop ``L`` (the
   feedback's path through the measured table and one step of computation)
   has a peak sensitivity ``max|1/(1 + L)|`` ≤ :data:`MAX_SENSITIVITY` over
   the excited band, and the closed loop of the *fitted* model, discretised
   with its delay, has every pole inside the unit circle. A table the model
   does not describe (fit error over :data:`MAX_FIT_ERROR_PCT`), one that
   moves against its valve signal, or one no candidate holds is refused.

The kept candidate with the least predicted RMS error of the acceleration
over the band wins; its figures (identified model, margins, predicted error
and delay) go to the report. The loop algebra, with ``z⁻¹`` one loop step and
the references of :class:`~vlab.loading.tvc.ReferenceGenerator`
(``D₁``, ``D₂``: its backward differences)::

    M   = K_d H_x + K_v H_v̂ + K_a H_a           (the feedback's measured path)
    U   = (z⁻¹(K_d + K_v D₁ + K_a D₂) + K_vf D₁ + K_af D₂) R / (1 + z⁻¹ M)
    T_a = H_a U / ((jω)² R)                       (table acceleration / reference's)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np
from scipy import optimize

from vlab import identification
from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab.loading.tvc import CONTROL_MODES, TVCSettings
from vlab.params import Param, ParamSet

__all__ = ["TableFRF", "TVCTuning", "table_frf", "fit_table_model", "closed_loop",
           "displacement_loop", "tune",
           "MAX_SENSITIVITY", "control_params", "manual_settings", "TUNING_KEYS"]

#: the peak sensitivity a tuned loop may have (6 dB: gain margin ≥ 6 dB, phase margin ≥ 29°)
MAX_SENSITIVITY = 2.0
#: the table model's largest fit error (RMS, relative) for which its stability check is trusted;
#: the specimens' own modes leave 25–40 % on the shipped labs
MAX_FIT_ERROR_PCT = 60.0
#: displacement-loop crossovers K_q·K_d tried, Hz
CROSSOVERS_HZ = (1.0, 2.0, 4.0, 8.0)
#: velocity feedback tried, as a fraction of 1/K_q
VELOCITY_FRACTIONS = (0.0, 0.25, 0.5, 1.0)
#: damping added to the oil column by the acceleration feedback, tried
ADDED_DAMPING = (0.0, 0.1, 0.2, 0.3, 0.45, 0.6)


@dataclass(frozen=True)
class TableFRF:
    """The table's measured open-loop responses from valve volts (with the specimen on).

    Attributes
    ----------
    freq_hz : ndarray
        Excited frequencies, Hz.
    h_x : ndarray, complex
        To the LVDT, m/V.
    h_a : ndarray, complex
        To the table accelerometer, m/s² per V.
    dt : float
        Loop step, s.
    """

    freq_hz: np.ndarray
    h_x: np.ndarray
    h_a: np.ndarray
    dt: float


#: below this the table's motion is taken from the LVDT, above it from the accelerometer, Hz
#: (each where its signal stands above its noise: displacement falls as 1/f² against acceleration)
SENSOR_CROSSOVER_HZ = 10.0


def table_frf(u: np.ndarray, x: np.ndarray, a: np.ndarray, period: int, dt: float,
              f_max: float) -> TableFRF:
    """The periodic FRF of a commissioning record (valve V, LVDT m, accelerometer m/s²).

    The LVDT and the accelerometer see the same rigid platform: the table's
    motion is read from the LVDT below :data:`SENSOR_CROSSOVER_HZ` and from
    the accelerometer above, and ``H_x``, ``H_a`` are that one motion
    (``H_a = (jω)² H_x``).

    Parameters
    ----------
    u, x, a : ndarray
        The valve signal, LVDT and accelerometer at every loop step (whole
        periods; the first is dropped as transient).
    period : int
        Samples per excitation period.
    dt : float
        Loop step, s.
    f_max : float
        Top of the excitation's band, Hz (above it nothing was measured).
    """
    f, h = identification.periodic_frf([np.asarray(u, float)[:, None]],
                                       [np.column_stack([x, a])], period, dt)
    keep = f <= f_max
    f, hx, ha = f[keep], h[keep, 0, 0], h[keep, 1, 0]
    s2 = (2j * math.pi * f) ** 2
    low = f < SENSOR_CROSSOVER_HZ
    hx = np.where(low, hx, ha / s2)
    return TableFRF(f, hx, hx * s2, float(dt))


def _model_v(p, s):
    k, tau, tv, fh, zeta = p
    w = 2 * math.pi * fh
    return k * np.exp(-s * tau) / (1 + s * tv) * w * w / (s * s + 2 * zeta * w * s + w * w)


def fit_table_model(frf: TableFRF, fmin: float = 1.0) -> tuple:
    """``(K_q m/s/V, τ s, τ_v s, f_h Hz, ζ_h, fit error %)``: the velocity response fitted.

    ``H_v = K_q e^{−sτ}/(1 + sτ_v) · ω_h²/(s² + 2ζ_h ω_h s + ω_h²)`` is the
    continuous table: the valve's velocity gain, a delay, the spool's lag, the
    oil column. The recorded response (``y`` read at the end of the step that
    ``u`` was held over) is that table sampled with a zero-order hold, about
    ``e^{+sΔt/2}`` times it: the fit books that half step, and ``τ`` is the
    continuous table's (≥ 0 when the table has no lead).
    """
    sel = frf.freq_hz >= fmin
    f = frf.freq_hz[sel]
    s = 2j * math.pi * f
    hv = frf.h_a[sel] / s
    scale = np.abs(hv)
    # the oil column: the peak of the response; the valve's velocity gain: the response well below it
    peak = float(f[int(np.argmax(scale))])
    low = f <= max(0.2 * peak, f[min(8, f.size - 1)])
    # its sign from the lowest frequencies (where a delay has not yet turned the phase)
    k = float(np.median(scale[low])) * (1.0 if np.median(hv[:8].real) >= 0 else -1.0)
    half = 0.5 * frf.dt

    def model(q):
        tau, tv, fh, zeta = q
        return _model_v((k, tau - half, tv, fh, zeta), s)

    def resid(q):
        e = (model(q) - hv) / scale
        return np.concatenate([e.real, e.imag])

    best = None
    for z0 in (0.02, 0.1, 0.3):
        for tv0 in (0.0005, 0.002, 0.005):
            r = optimize.least_squares(resid, [half, tv0, peak, z0],
                                       bounds=([-half, 0.0, 0.5 * peak, -0.5],
                                               [0.05, 0.05, 2.0 * peak, 3.0]))
            if best is None or r.cost < best.cost:
                best = r
    tau, tv, fh, zeta = (float(v) for v in best.x)
    err = float(100 * np.sqrt(np.mean(np.abs(model(best.x) - hv) ** 2 / scale ** 2)))
    return k, max(tau, 0.0), tv, fh, zeta, err


def _paths(frf: TableFRF, settings: TVCSettings):
    """``z⁻¹``, ``D₁``, ``D₂``, ``M`` at the FRF's frequencies (module docstring)."""
    dt = frf.dt
    zi = np.exp(-2j * math.pi * frf.freq_hz * dt)
    d1 = (3 - 4 * zi + zi ** 2) / (2 * dt)
    d2 = (2 - 5 * zi + 4 * zi ** 2 - zi ** 3) / dt ** 2
    al = math.exp(-2 * math.pi * settings.velocity_crossover_hz * dt)
    hv = (al * dt * frf.h_a + (1 - al) * (1 - zi) / dt * frf.h_x) / (1 - al * zi)
    m = settings.kd * frf.h_x + settings.kv * hv + settings.ka * frf.h_a
    return zi, d1, d2, m


def closed_loop(frf: TableFRF, settings: TVCSettings) -> tuple[np.ndarray, np.ndarray]:
    """``(T_a, L)``: predicted acceleration tracking and the loop, on the measured response.

    Parameters
    ----------
    frf : TableFRF
    settings : TVCSettings
        (Its differential-pressure term is not modelled: the tuning leaves it 0.)
    """
    s = settings
    zi, d1, d2, m = _paths(frf, s)
    cr = s.kd + s.kv * d1 + s.ka * d2
    w2 = -(2 * math.pi * frf.freq_hz) ** 2
    u = (zi * cr + s.kvf * d1 + s.kaf * d2) / (1 + zi * m)
    return frf.h_a * u / w2, zi * m


def displacement_loop(frf: TableFRF, settings: TVCSettings) -> identification.FrequencyResponse:
    """The table's displacement loop ``x/x_ref`` under TVC, predicted on the measured response.

    ``T_x = H_x U/R`` (module docstring): what a compensator on the table's
    command path sees, in place of a PID loop's closed form.

    Parameters
    ----------
    frf : TableFRF
    settings : TVCSettings
    """
    s = settings
    zi, d1, d2, m = _paths(frf, s)
    u = (zi * (s.kd + s.kv * d1 + s.ka * d2) + s.kvf * d1 + s.kaf * d2) / (1 + zi * m)
    t_x = frf.h_x * u
    return identification.FrequencyResponse(frf.freq_hz, t_x, np.ones(len(t_x)))


def _feedforward(frf: TableFRF, fb: TVCSettings, w: np.ndarray) -> tuple[float, float]:
    """``K_vf, K_af`` minimising Σ w|T_a − 1|² (weighted linear least squares)."""
    zi, d1, d2, m = _paths(frf, fb)
    w2 = -(2 * math.pi * frf.freq_hz) ** 2
    g = frf.h_a / ((1 + zi * m) * w2)
    a0 = g * zi * (fb.kd + fb.kv * d1 + fb.ka * d2) - 1
    sw = np.sqrt(w)[:, None]
    b = np.column_stack([g * d1, g * d2]) * sw
    lhs = np.vstack([b.real, b.imag])
    a0 = a0 * sw[:, 0]
    rhs = -np.concatenate([a0.real, a0.imag])
    sol, *_ = np.linalg.lstsq(lhs, rhs, rcond=None)
    return float(sol[0]), float(sol[1])


def _model_stable(model, settings: TVCSettings, dt: float) -> bool:
    """The closed loop of the fitted table (its delay as whole and Padé-fractional steps) is stable."""
    k, tau, tv, fh, zeta = model
    w = 2 * math.pi * fh
    n_whole = int(tau // dt)
    frac = tau - n_whole * dt
    pade = ct.tf(*ct.pade(frac, 2)) if frac > 1e-9 else ct.tf([1.0], [1.0])
    pade = pade * ct.tf([1.0], [tv, 1.0])
    pa = ct.tf([k * w * w, 0.0], [1.0, 2 * zeta * w, w * w]) * pade
    px = ct.tf([k * w * w], [1.0, 2 * zeta * w, w * w, 0.0]) * pade
    pa_d, px_d = ct.c2d(pa, dt, "zoh"), ct.c2d(px, dt, "zoh")
    z = ct.tf([1.0, 0.0], [1.0], dt)
    al = math.exp(-2 * math.pi * settings.velocity_crossover_hz * dt)
    pv_d = (al * dt * z * pa_d + (1 - al) / dt * (z - 1) * px_d) / (z - al)
    m = settings.kd * px_d + settings.kv * pv_d + settings.ka * pa_d
    # the loop reads the measurement of the step before: with the ZOH model's own step of
    # delay (u_k acts on y_{k+1}) that is the whole loop's delay, plus the fitted delay
    loop = m if n_whole == 0 else ct.minreal(m / z ** n_whole, verbose=False)
    poles = ct.poles(ct.feedback(loop, 1))
    return bool(np.all(np.abs(poles) < 1.0 - 1e-9))


@dataclass(frozen=True)
class TVCTuning:
    """What commissioning chose for the table's TVC, and why.

    Attributes
    ----------
    settings : TVCSettings
        The tuned gains.
    velocity_gain_m_s_v, delay_ms, valve_lag_ms, oil_column_hz, oil_column_damping, model_fit_error_pct : float
        The identified table model (module docstring, step 1).
    band_hz : (float, float)
        The band the feed-forward was fitted over.
    predicted_rms_error_pct : float
        Predicted RMS error of the table acceleration over the band, flat
        weighting (on the measured response).
    predicted_peak_gain_above_band : float
        ``max|T_a|`` above the band (how much the table amplifies what the
        reference holds there).
    peak_sensitivity : float
        ``max|1/(1 + L)|`` over the excited band.
    gain_margin_db, phase_margin_deg : float
        Of ``L`` on the measured response (inf: no crossing).
    candidates : int
        Feedback candidates that passed the stability check.
    """

    settings: TVCSettings
    velocity_gain_m_s_v: float
    delay_ms: float
    valve_lag_ms: float
    oil_column_hz: float
    oil_column_damping: float
    model_fit_error_pct: float
    band_hz: tuple
    predicted_rms_error_pct: float
    predicted_peak_gain_above_band: float
    peak_sensitivity: float
    gain_margin_db: float
    phase_margin_deg: float
    candidates: int

    @staticmethod
    def gains(s: TVCSettings) -> dict:
        """The report's entry of TVC gains (4 significant digits)."""
        return {"kd_v_m": _r(s.kd), "kv_v_s_m": _r(s.kv), "ka_v_s2_m": _r(s.ka),
                "kvf_v_s_m": _r(s.kvf), "kaf_v_s2_m": _r(s.kaf), "dp_gain_v_n": _r(s.dp_gain),
                "velocity_crossover_hz": s.velocity_crossover_hz}

    def report(self) -> dict:
        """The report's account of the tuning, rounded."""
        r = _r
        return {"gains": self.gains(self.settings),
                "identified": {"velocity_gain_m_s_v": r(self.velocity_gain_m_s_v),
                               "delay_ms": r(self.delay_ms),
                               "valve_lag_ms": r(self.valve_lag_ms),
                               "oil_column_hz": r(self.oil_column_hz),
                               "oil_column_damping": r(self.oil_column_damping),
                               "model_fit_error_pct": r(self.model_fit_error_pct, 3)},
                "band_hz": [r(self.band_hz[0]), r(self.band_hz[1])],
                "predicted_rms_error_pct": r(self.predicted_rms_error_pct, 3),
                "predicted_peak_gain_above_band": r(self.predicted_peak_gain_above_band, 3),

                "peak_sensitivity": r(self.peak_sensitivity, 3),
                "gain_margin_db": r(self.gain_margin_db, 3),
                "phase_margin_deg": r(self.phase_margin_deg, 3),
                "stable_candidates": self.candidates}


def _r(x: float, n: int = 4):
    return None if not math.isfinite(x) else float(f"{x:.{n}g}")


def _rms_error(t: np.ndarray, band: np.ndarray) -> float:
    return float(100 * np.sqrt(np.mean(np.abs(t[band] - 1) ** 2)))


def _margins(loop: np.ndarray, f: np.ndarray) -> tuple[float, float]:
    """Gain margin (dB) and phase margin (deg) of a loop sampled at ``f`` (linear interpolation)."""
    mag, ph = np.abs(loop), np.unwrap(np.angle(loop))
    gm = pm = math.inf
    for i in range(f.size - 1):
        # phase crossings of −180° (mod 360°)
        a, b = (ph[i] + math.pi) / (2 * math.pi), (ph[i + 1] + math.pi) / (2 * math.pi)
        if math.floor(a) != math.floor(b):
            gm = min(gm, -20 * math.log10(max(0.5 * (mag[i] + mag[i + 1]), 1e-300)))
        if (mag[i] - 1) * (mag[i + 1] - 1) < 0:
            p = 0.5 * (ph[i] + ph[i + 1])
            pm = min(pm, math.degrees(abs((p % (2 * math.pi)) - math.pi)))
    return gm, pm


def tune(frf: TableFRF, band_hz: tuple[float, float], velocity_crossover_hz: float = 5.0
         ) -> TVCTuning:
    """TVC gains for a table from its measured response (module docstring).

    Parameters
    ----------
    frf : TableFRF
        The table with the specimen on.
    band_hz : (float, float)
        The band the table should reproduce flat, Hz.
    velocity_crossover_hz : float
        Crossover of TVC's complementary velocity estimate, Hz.

    Raises
    ------
    ValueError
        No candidate passed the stability check (the identified table is not
        one TVC can hold: the report names it).
    """
    f = frf.freq_hz
    band = (f >= band_hz[0]) & (f <= band_hz[1])
    weights = band.astype(float)
    above = f > band_hz[1]
    if band.sum() < 4:
        raise ValueError(f"the tuning band {band_hz[0]}–{band_hz[1]} Hz holds {int(band.sum())} "
                         f"identified frequencies; need 4")
    k, tau, tv, fh, zeta, fit_err = fit_table_model(frf)
    if k <= 0:
        raise ValueError(f"the table moves against its valve signal (velocity gain {k:.3g} m/s "
                         f"per V below the oil column): check the valve's polarity")
    if not fit_err <= MAX_FIT_ERROR_PCT:
        raise ValueError(f"the identified table is not one a valve on an oil column describes: "
                         f"the model fits its response within {fit_err:.0f} % (limit "
                         f"{MAX_FIT_ERROR_PCT:.0f} %), so its stability cannot be checked")
    model = (k, tau, tv, fh, zeta)
    best, kept = None, 0
    for fc in CROSSOVERS_HZ:
        for fv in VELOCITY_FRACTIONS:
            for dz in ADDED_DAMPING:
                fb = TVCSettings(kd=2 * math.pi * fc / k, kv=fv / k,
                                 ka=2 * dz / (k * 2 * math.pi * fh),
                                 velocity_crossover_hz=velocity_crossover_hz)
                t, loop = closed_loop(frf, fb)
                ms = float(np.max(np.abs(1 / (1 + loop))))
                if ms > MAX_SENSITIVITY or not _model_stable(model, fb, frf.dt):
                    continue
                kept += 1
                kvf, kaf = _feedforward(frf, fb, weights)
                cand = TVCSettings(kd=fb.kd, kv=fb.kv, ka=fb.ka, kvf=kvf, kaf=kaf,
                                   velocity_crossover_hz=velocity_crossover_hz)
                t = closed_loop(frf, cand)[0]
                err = _rms_error(t, band)
                if best is None or err < best[0]:
                    best = (err, cand, ms, loop,
                            float(np.max(np.abs(t[above]))) if above.any() else math.nan)
    if best is None:
        raise ValueError(f"no TVC gains hold the identified table (K_q {k:.3g} m/s/V, oil "
                         f"column {fh:.3g} Hz, ζ {zeta:.2g}, delay {1e3 * tau:.2g} ms) with a "
                         f"peak sensitivity ≤ {MAX_SENSITIVITY}")
    err, cand, ms, loop, high = best
    gm, pm = _margins(loop, f)
    return TVCTuning(cand, k, 1e3 * tau, 1e3 * tv, fh, zeta, fit_err,
                     (float(band_hz[0]), float(band_hz[1])), err, high, ms, gm, pm, kept)


#: the parameters that only choose or tune the controller (a commissioning's identification,
#: run under a fixed commissioning gain, does not depend on them)
TUNING_KEYS = ("table.control", "table.tvc_")


def control_params(control: str = "tvc", kd: float = 600.0, ka: float = 0.025,
                   velocity_feedforward: float = 0.9, lead_s: float = 0.0015,
                   band_hz: float = 30.0, kv: float = 0.0,
                   tuning: str = "auto") -> tuple[Param, ...]:
    """The ``table.control`` and ``table.tvc_*`` parameters of a table lab.

    Parameters
    ----------
    control : str
        The lab's default ``table.control``.
    kd, ka, velocity_feedforward, lead_s, kv : float
        The manual gains' defaults (V/m, V·s²/m, fraction, s, V·s/m): about
        what the auto tuning chooses for the lab's own table.
    band_hz : float
        The top of the tuning band's default, Hz.
    tuning : str
        The lab's default ``table.tvc_tuning`` (``auto`` or ``manual``).
    """
    return (
        Param("table.control", control, "-", "table servo-controller: PID on displacement "
              "(table.kp …) or three-variable control (table.tvc_*)", choices=CONTROL_MODES),
        Param("table.tvc_tuning", tuning, "-", "TVC gains: tuned at commissioning from the "
              "identified table FRF with the specimen on (auto; the report's table_control "
              "states them), or the table.tvc_* values (manual)", choices=("auto", "manual")),
        Param("table.tvc_band_hz", band_hz, "Hz", "auto tuning: top of the band (from 0.5 Hz) "
              "over which the feed-forward makes the predicted table acceleration flat",
              minimum=1.0, maximum=200.0),
        Param("table.tvc_kd", kd, "V/m", "manual TVC displacement gain", minimum=0.0),
        Param("table.tvc_kv", kv, "V·s/m", "manual TVC velocity gain", minimum=0.0),
        Param("table.tvc_ka", ka, "V·s²/m", "manual TVC acceleration gain (damps the oil "
              "column)", minimum=0.0),
        Param("table.tvc_velocity_feedforward", velocity_feedforward, "-", "manual TVC velocity feed-forward, "
              "fraction of the valve's inverse velocity gain u_max/v_cap", minimum=0.0,
              maximum=1.5),
        Param("table.tvc_lead_s", lead_s, "s", "manual TVC acceleration feed-forward as a lead "
              "time (K_af = lead·K_vf)", minimum=0.0, maximum=0.1),
        Param("table.tvc_velocity_crossover_hz", 5.0, "Hz", "TVC velocity estimate: LVDT below, "
              "accelerometer above", minimum=0.1),
    )


def manual_settings(p: ParamSet, spec: HydraulicActuatorSpec) -> TVCSettings:
    """TVC settings from the ``table.tvc_*`` values (``table.tvc_tuning = manual``).

    Parameters
    ----------
    p : ParamSet
    spec : HydraulicActuatorSpec
        The table actuator.
    """
    return TVCSettings.from_actuator(
        spec, kd=p["table.tvc_kd"], kv=p["table.tvc_kv"], ka=p["table.tvc_ka"],
        velocity_feedforward=p["table.tvc_velocity_feedforward"], lead_s=p["table.tvc_lead_s"],
        velocity_crossover_hz=p["table.tvc_velocity_crossover_hz"])


def tuning_band(p: ParamSet) -> tuple[float, float]:
    """The auto tuning's band, Hz: 0.5 Hz to ``table.tvc_band_hz``."""
    return 0.5, float(p["table.tvc_band_hz"])
