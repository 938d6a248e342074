"""Seeded synthetic ground motions.

* :func:`kanai_tajimi` — Kanai–Tajimi filtered white noise (soil column over
  bedrock), modulated by a Jennings-type envelope.
* :func:`clough_penzien` — the same followed by the Clough–Penzien high-pass
  filter, which removes the very low frequencies so that the ground
  displacement does not drift.
* :func:`band_limited_white_noise` — Gaussian noise with a flat spectrum
  between two frequencies (system identification, shake-table checks).
* :func:`ieee693` — a motion whose response spectrum matches the IEEE 693-2005
  required response spectrum (qualification of substation equipment).
* :func:`parse_synthetic` — the ``synthetic:NAME?key=value&...`` form of the
  command line's ``--motion``.

Every generator draws from ``numpy.random.default_rng(seed)``: the same seed
gives the same record, bit for bit, on the same numpy.

The filtered noises are sampled *exactly*: the filter is a linear system
``ẋ = F x + g w(t)`` driven by white noise ``w`` of two-sided spectral density
``S0`` ((m/s²)²·s/rad, so that ``E[w(t) w(t+τ)] = 2π S0 δ(τ)``), and its state
is advanced over each step by the exact transition ``Φ = e^{F dt}`` plus a
Gaussian increment with the exact covariance ``∫ e^{Fs} g 2πS0 gᵀ e^{Fᵀs} ds``
(Van Loan's matrix exponential). The samples therefore have the statistics of
the continuous process at the sample times, whatever ``dt``.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg, signal

from vlab.errors import InputError
from vlab.motion.record import G, Motion
from vlab.motion.spectrum import (IEEE693_LEVELS, _check_damping, ieee693_rrs,
                                  sdof_filters, sdof_peaks)

__all__ = [
    "jennings_envelope",
    "default_envelope",
    "kanai_tajimi",
    "clough_penzien",
    "kanai_tajimi_psd",
    "clough_penzien_psd",
    "band_limited_white_noise",
    "ieee693",
    "parse_synthetic",
    "SYNTHETIC_NAMES",
]

_BURN_IN = 10.0     # filter time constants simulated before t = 0 (stationary start)


# --------------------------------------------------------------------------------------
# checks
def _num(value, what: str, unit: str, *, low=None, low_open=False, high=None, high_open=False) -> float:
    """``value`` as a finite float within bounds, else :class:`InputError`."""
    rng_txt = []
    if low is not None:
        rng_txt.append(f"{'>' if low_open else '≥'} {low:g}")
    if high is not None:
        rng_txt.append(f"{'<' if high_open else '≤'} {high:g}")
    expect = " ".join(["a number", " and ".join(rng_txt), unit]).replace("  ", " ").strip()
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} {value!r}: expected {expect}") from None
    ok = np.isfinite(x)
    if ok and low is not None:
        ok = x > low if low_open else x >= low
    if ok and high is not None:
        ok = x < high if high_open else x <= high
    if not ok:
        shown = f"{what} {value!r} {unit}".rstrip()
        raise InputError(f"{shown}: expected {expect}")
    return x


def _grid(duration, dt) -> tuple[float, float, int]:
    """Checked (duration, dt, number of samples)."""
    T = _num(duration, "duration", "s", low=0.0, low_open=True)
    h = _num(dt, "time step dt", "s", low=0.0, low_open=True)
    if h >= T:
        raise InputError(f"time step dt {dt!r} s: expected less than the duration {T:g} s")
    from vlab.bounds import check_samples
    check_samples(T / h + 1, f"a synthetic motion of {T:g} s at dt={h:g} s")
    n = int(np.floor(T / h + 1e-9)) + 1
    return T, h, n


def _seed(seed) -> int:
    """``seed`` as an int ≥ 0 (None means 0), else :class:`InputError`."""
    if seed is None:
        return 0
    s = None
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        s = int(seed)
    elif isinstance(seed, float) and seed.is_integer():
        s = int(seed)
    elif isinstance(seed, str):
        try:
            s = int(seed.strip())
        except ValueError:
            s = None
    if s is None or s < 0:
        raise InputError(f"seed {seed!r}: expected a whole number ≥ 0")
    return s


# --------------------------------------------------------------------------------------
# envelope
def default_envelope(duration: float) -> tuple[float, float, float]:
    """The Jennings envelope used when none is given, scaled to the duration.

    Parameters
    ----------
    duration : float
        Length of the record, s.

    Returns
    -------
    tuple of float
        ``(t1, t2, c)``: rise until ``t1 = 0.1·duration``, strong part until
        ``t2 = 0.5·duration``, then exponential decay with ``c`` (1/s) chosen
        so that the envelope is 0.05 at the end of the record.
    """
    T = _num(duration, "duration", "s", low=0.0, low_open=True)
    t1, t2 = 0.1 * T, 0.5 * T
    return t1, t2, float(np.log(20.0) / (T - t2))


def jennings_envelope(t, t1: float, t2: float, c: float) -> np.ndarray:
    """Jennings–Housner–Tsai (1968) amplitude envelope.

    Parameters
    ----------
    t : array_like
        Times, s.
    t1 : float
        End of the rise, s (≥ 0): ``e = (t/t1)²`` for ``t < t1``.
    t2 : float
        End of the strong part, s (≥ t1): ``e = 1`` for ``t1 ≤ t ≤ t2``.
    c : float
        Decay rate, 1/s (≥ 0): ``e = exp(−c (t − t2))`` for ``t > t2``.

    Returns
    -------
    ndarray
        The envelope, between 0 and 1.
    """
    t1 = _num(t1, "envelope rise time t1", "s", low=0.0)
    t2 = _num(t2, "envelope end of strong part t2", "s", low=t1)
    c = _num(c, "envelope decay rate c", "1/s", low=0.0)
    t = np.asarray(t, dtype=float)
    rise = np.ones_like(t) if t1 == 0.0 else np.clip(t / t1, 0.0, None) ** 2
    return np.where(t < t1, rise, np.where(t <= t2, 1.0, np.exp(-c * (t - t2))))


def _envelope(envelope, duration: float, t: np.ndarray) -> np.ndarray:
    if envelope is None:
        return np.ones_like(t)
    if isinstance(envelope, str):
        if envelope.lower() != "jennings":
            raise InputError(f"envelope {envelope!r}: expected 'jennings', None (no envelope) "
                             f"or a tuple (t1 s, t2 s, c 1/s)")
        return jennings_envelope(t, *default_envelope(duration))
    try:
        t1, t2, c = envelope
    except (TypeError, ValueError):
        raise InputError(f"envelope {envelope!r}: expected 'jennings', None (no envelope) "
                         f"or a tuple (t1 s, t2 s, c 1/s)") from None
    return jennings_envelope(t, t1, t2, c)


# --------------------------------------------------------------------------------------
# exact sampling of filtered white noise
def _filtered_noise(F, g, C, s0: float, n: int, dt: float, rng, settle_s: float) -> np.ndarray:
    """``n`` exact samples of the output ``C x`` of ``ẋ = F x + g w``, ``w`` white (S0)."""
    F = np.asarray(F, float)
    g = np.asarray(g, float).reshape(-1, 1)
    C = np.asarray(C, float)
    nx = F.shape[0]
    q = 2.0 * np.pi * s0
    # Van Loan: expm([[-F, q g gᵀ], [0, Fᵀ]] dt) = [[., Φ⁻¹ Qd], [0, Φᵀ]]
    M = np.zeros((2 * nx, 2 * nx))
    M[:nx, :nx] = -F
    M[:nx, nx:] = q * (g @ g.T)
    M[nx:, nx:] = F.T
    E = linalg.expm(M * dt)
    Phi = E[nx:, nx:].T
    Qd = Phi @ E[:nx, nx:]
    Qd = 0.5 * (Qd + Qd.T)
    lam, V = np.linalg.eigh(Qd)
    L = V * np.sqrt(np.clip(lam, 0.0, None))
    n_pre = int(np.ceil(settle_s / dt))
    eta = rng.standard_normal((n_pre + n, nx)) @ L.T
    # x[k+1] = Φ x[k] + η[k], y[k] = C x[k]: one digital filter per noise channel
    y = np.zeros(n_pre + n)
    for j in range(nx):
        B = np.zeros((nx, 1))
        B[j, 0] = 1.0
        num, den = signal.ss2tf(Phi, B, C.reshape(1, -1), np.zeros((1, 1)))
        y += signal.lfilter(num[0], den, eta[:, j])
    return y[n_pre:]


def _kt_system(omega_g: float, zeta_g: float):
    F = np.array([[0.0, 1.0], [-omega_g ** 2, -2.0 * zeta_g * omega_g]])
    g = np.array([0.0, -1.0])
    C = np.array([-omega_g ** 2, -2.0 * zeta_g * omega_g])     # absolute acc = ẍ_g + w
    return F, g, C


def _cp_system(omega_g, zeta_g, omega_f, zeta_f):
    Fk, gk, Ck = _kt_system(omega_g, zeta_g)
    F = np.zeros((4, 4))
    F[:2, :2] = Fk
    F[2, 3] = 1.0
    F[3, :2] = Ck                      # ẍ_f + 2ζ_f ω_f ẋ_f + ω_f² x_f = a_KT
    F[3, 2] = -omega_f ** 2
    F[3, 3] = -2.0 * zeta_f * omega_f
    g = np.concatenate((gk, [0.0, 0.0]))
    C = np.concatenate((Ck, [-omega_f ** 2, -2.0 * zeta_f * omega_f]))   # a = ẍ_f
    return F, g, C


def kanai_tajimi_psd(omega, s0: float = 0.01, omega_g: float = 15.6, zeta_g: float = 0.6) -> np.ndarray:
    """Two-sided Kanai–Tajimi power spectral density of the ground acceleration.

    Parameters
    ----------
    omega : array_like
        Circular frequency, rad/s.
    s0 : float
        Two-sided spectral density of the bedrock white noise, (m/s²)²·s/rad.
    omega_g : float
        Soil frequency, rad/s.
    zeta_g : float
        Soil damping ratio.

    Returns
    -------
    ndarray
        ``S0 (ω_g⁴ + 4ζ_g²ω_g²ω²) / ((ω_g² − ω²)² + 4ζ_g²ω_g²ω²)``, (m/s²)²·s/rad.
    """
    w2 = np.asarray(omega, float) ** 2
    a = 4.0 * zeta_g ** 2 * omega_g ** 2 * w2
    return s0 * (omega_g ** 4 + a) / ((omega_g ** 2 - w2) ** 2 + a)


def clough_penzien_psd(omega, s0: float = 0.01, omega_g: float = 15.6, zeta_g: float = 0.6,
                       omega_f: float = 1.56, zeta_f: float = 0.6) -> np.ndarray:
    """Two-sided Clough–Penzien power spectral density of the ground acceleration.

    Parameters
    ----------
    omega : array_like
        Circular frequency, rad/s.
    s0, omega_g, zeta_g : float
        As in :func:`kanai_tajimi_psd`.
    omega_f : float
        Corner frequency of the high-pass filter, rad/s.
    zeta_f : float
        Damping ratio of the high-pass filter.

    Returns
    -------
    ndarray
        The Kanai–Tajimi density times ``ω⁴ / ((ω_f² − ω²)² + 4ζ_f²ω_f²ω²)``.
    """
    w2 = np.asarray(omega, float) ** 2
    hp = w2 ** 2 / ((omega_f ** 2 - w2) ** 2 + 4.0 * zeta_f ** 2 * omega_f ** 2 * w2)
    return kanai_tajimi_psd(omega, s0, omega_g, zeta_g) * hp


def _finish(acc: np.ndarray, dt: float, name: str, pga_g) -> Motion:
    m = Motion(name, dt, acc)
    if pga_g is not None:
        m = m.scaled_to_pga(pga_g)
    return m


def kanai_tajimi(duration: float = 20.0, dt: float = 0.005, pga_g: float | None = None,
                 omega_g: float = 15.6, zeta_g: float = 0.6, envelope="jennings",
                 s0: float = 0.01, seed: int | None = 0, name: str | None = None) -> Motion:
    """Kanai–Tajimi filtered white noise with a Jennings envelope.

    Parameters
    ----------
    duration : float
        Length of the record, s.
    dt : float
        Sample interval, s.
    pga_g : float or None
        Scale the record to this PGA, g; None keeps the intensity set by ``s0``.
    omega_g : float
        Soil frequency, rad/s (15.6 rad/s ≈ 2.5 Hz: firm soil, Kanai's value).
    zeta_g : float
        Soil damping ratio (0.6, Kanai's value).
    envelope : "jennings", tuple or None
        Amplitude modulation: "jennings" is :func:`default_envelope` of the
        duration (rise to 10 %, strong part to 50 %, decay to 0.05 at the
        end); a tuple ``(t1, t2, c)`` gives it explicitly (see
        :func:`jennings_envelope`); None gives the stationary process.
    s0 : float
        Two-sided spectral density of the bedrock white noise, (m/s²)²·s/rad
        (0.01 gives a stationary rms of ≈ 1 m/s², a PGA of ≈ 0.3 g with the
        default envelope).
    seed : int or None
        Seed of ``numpy.random.default_rng`` (None means 0).
    name : str or None
        Name of the Motion (default ``"kanai-tajimi(seed=N)"``).

    Returns
    -------
    Motion
        The synthetic record (m/s²).

    Notes
    -----
    The soil column is ``ẍ + 2ζ_g ω_g ẋ + ω_g² x = −w(t)`` and the ground
    acceleration is the absolute one, ``ẍ + w = −(2ζ_g ω_g ẋ + ω_g² x)``; its
    spectral density is :func:`kanai_tajimi_psd`. The filter starts in its
    stationary state (it runs 10 time constants before t = 0); the envelope
    multiplies the stationary output.
    """
    T, h, n = _grid(duration, dt)
    wg = _num(omega_g, "soil frequency omega_g", "rad/s", low=0.0, low_open=True)
    zg = _num(zeta_g, "soil damping zeta_g", "", low=0.0, low_open=True)
    q = _num(s0, "white-noise density s0", "(m/s²)²·s/rad", low=0.0, low_open=True)
    s = _seed(seed)
    if pga_g is not None:
        _num(pga_g, "PGA", "g", low=0.0, low_open=True)
    t = np.arange(n) * h
    env = _envelope(envelope, T, t)
    rng = np.random.default_rng(s)
    F, g, C = _kt_system(wg, zg)
    y = _filtered_noise(F, g, C, q, n, h, rng, _BURN_IN / (zg * wg))
    return _finish(y * env, h, name or f"kanai-tajimi(seed={s})", pga_g)


def clough_penzien(duration: float = 20.0, dt: float = 0.005, pga_g: float | None = None,
                   omega_g: float = 15.6, zeta_g: float = 0.6, omega_f: float = 1.56,
                   zeta_f: float = 0.6, envelope="jennings", s0: float = 0.01,
                   seed: int | None = 0, name: str | None = None) -> Motion:
    """Clough–Penzien filtered white noise with a Jennings envelope.

    Parameters
    ----------
    duration, dt, pga_g, omega_g, zeta_g, envelope, s0, seed
        As in :func:`kanai_tajimi`.
    omega_f : float
        Corner frequency of the second-order high-pass filter, rad/s
        (default 1.56 rad/s = ω_g/10, ≈ 0.25 Hz).
    zeta_f : float
        Damping ratio of the high-pass filter (0.6).
    name : str or None
        Name of the Motion (default ``"clough-penzien(seed=N)"``).

    Returns
    -------
    Motion
        The synthetic record (m/s²).

    Notes
    -----
    The Kanai–Tajimi acceleration drives ``ẍ_f + 2ζ_f ω_f ẋ_f + ω_f² x_f =
    a_KT`` and the ground acceleration is ``ẍ_f``: the density is multiplied by
    ``ω⁴/((ω_f² − ω²)² + 4ζ_f²ω_f²ω²)`` (:func:`clough_penzien_psd`), which goes
    to zero at ω = 0 so that the ground velocity and displacement have
    finite variance.
    """
    T, h, n = _grid(duration, dt)
    wg = _num(omega_g, "soil frequency omega_g", "rad/s", low=0.0, low_open=True)
    zg = _num(zeta_g, "soil damping zeta_g", "", low=0.0, low_open=True)
    wf = _num(omega_f, "high-pass frequency omega_f", "rad/s", low=0.0, low_open=True)
    zf = _num(zeta_f, "high-pass damping zeta_f", "", low=0.0, low_open=True)
    q = _num(s0, "white-noise density s0", "(m/s²)²·s/rad", low=0.0, low_open=True)
    s = _seed(seed)
    if pga_g is not None:
        _num(pga_g, "PGA", "g", low=0.0, low_open=True)
    t = np.arange(n) * h
    env = _envelope(envelope, T, t)
    rng = np.random.default_rng(s)
    F, g, C = _cp_system(wg, zg, wf, zf)
    settle = _BURN_IN / min(zg * wg, zf * wf)
    y = _filtered_noise(F, g, C, q, n, h, rng, settle)
    return _finish(y * env, h, name or f"clough-penzien(seed={s})", pga_g)


def band_limited_white_noise(duration: float = 20.0, dt: float = 0.005, f_low: float = 0.5,
                             f_high: float = 25.0, rms_g: float | None = None,
                             pga_g: float | None = None, taper: float = 1.0,
                             seed: int | None = 0, name: str | None = None) -> Motion:
    """Gaussian noise with a flat spectrum between ``f_low`` and ``f_high``.

    Parameters
    ----------
    duration : float
        Length of the record, s.
    dt : float
        Sample interval, s.
    f_low : float
        Lowest frequency kept, Hz (≥ 0; the mean is always removed).
    f_high : float
        Highest frequency kept, Hz (> f_low, ≤ the Nyquist frequency 1/(2 dt)).
    rms_g : float or None
        Root mean square of the record, g. Give ``rms_g`` or ``pga_g``, not
        both; with neither the rms is 0.05 g.
    pga_g : float or None
        Peak of the record, g.
    taper : float
        Length of the cosine ramps at the start and end, s (0 for none); the
        record starts and ends at zero acceleration.
    seed : int or None
        Seed of ``numpy.random.default_rng`` (None means 0).
    name : str or None
        Name of the Motion (default ``"white-noise(seed=N)"``).

    Returns
    -------
    Motion
        The record (m/s²).

    Notes
    -----
    Gaussian white noise is transformed by the FFT, every bin outside
    ``[f_low, f_high]`` is set to zero and the result transformed back: the
    record has no content outside the band (before the taper, which widens
    the band by about ``1/taper`` Hz).
    """
    T, h, n = _grid(duration, dt)
    fn = 0.5 / h
    lo = _num(f_low, "f_low", "Hz", low=0.0)
    hi = _num(f_high, "f_high", "Hz", low=lo, low_open=True, high=fn)
    tp = _num(taper, "taper", "s", low=0.0, high=0.5 * T)
    s = _seed(seed)
    if rms_g is not None and pga_g is not None:
        raise InputError(f"rms_g {rms_g!r} and pga_g {pga_g!r}: give one of them, not both")
    rng = np.random.default_rng(s)
    X = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, h)
    X[(f < lo) | (f > hi) | (f == 0.0)] = 0.0
    y = np.fft.irfft(X, n)
    if tp > 0.0:
        t = np.arange(n) * h
        ramp = np.ones(n)
        up = t < tp
        ramp[up] = 0.5 * (1.0 - np.cos(np.pi * t[up] / tp))
        down = t > T - tp
        ramp[down] = 0.5 * (1.0 - np.cos(np.pi * (T - t[down]) / tp))
        y = y * ramp
    if not np.any(y):
        raise InputError(f"band {lo:g}–{hi:g} Hz holds no frequency of a {T:g} s record at "
                         f"dt {h:g} s; widen the band")
    nm = name or f"white-noise(seed={s})"
    if pga_g is not None:
        return Motion(nm, h, y).scaled_to_pga(_num(pga_g, "PGA", "g", low=0.0, low_open=True))
    target = 0.05 if rms_g is None else _num(rms_g, "rms_g", "g", low=0.0, low_open=True)
    return Motion(nm, h, y * (target * G / np.sqrt(np.mean(y ** 2))))


# --------------------------------------------------------------------------------------
# IEEE 693 spectrum-compatible motion
def ieee693(level: str = "high", damping: float = 0.02, seed: int | None = 0,
            duration: float = 30.0, dt: float = 0.005, strong: float = 22.0,
            iterations: int = 40, margin: float = 1.03, f_min: float = 0.3,
            name: str | None = None) -> Motion:
    """A motion compatible with the IEEE 693-2005 required response spectrum.

    Parameters
    ----------
    level : {"high", "moderate", "performance"}
        Qualification level: High (ZPA 0.5 g), Moderate (half) or the
        performance level (twice High).
    damping : float
        Damping ratio at which the spectrum is matched (0.02 = 2 %, the
        standard's usual one).
    seed : int or None
        Seed of ``numpy.random.default_rng`` (None means 0).
    duration : float
        Length of the record, s (≥ strong + 4 s).
    dt : float
        Sample interval, s (≤ 0.01 s, so that 50 Hz is resolved).
    strong : float
        Length of the constant part of the envelope, s (≥ 20 s, the
        standard's minimum strong part).
    iterations : int
        Number of spectral-matching iterations (≥ 2).
    margin : float
        Factor on the RRS aimed at (1 to 1.5), so that the response spectrum
        stays above the RRS between and around the matched frequencies.
    f_min : float
        Lowest matched frequency, Hz (0.1 to 1). The High RRS at 0.3 Hz and
        2 % is a spectral displacement of ≈ 1.2 m, and a record matched from
        0.3 Hz moves the ground by 0.4–1 m; matching from 1 Hz kept it
        under 0.07 m for the seeds tried (a shake table's stroke).
    name : str or None
        Name of the Motion (default ``"ieee693-high(seed=N)"``).

    Returns
    -------
    Motion
        The record (m/s²), baseline-corrected (it ends at rest with zero
        displacement). Its PGA is held at the ZPA of the level: within 1 %
        of it in the cases tried with the defaults, up to ≈ 5 % below it when
        matching from ``f_min`` = 1 Hz.

    Notes
    -----
    Gaussian white noise with a Jennings envelope (rise 2 s, ``strong`` s at
    full amplitude, exponential decay to 0.05 at the end) is the seed record.
    Each iteration computes its ``damping``-damped response spectrum at 48
    frequencies per octave from ``f_min`` to 50 Hz, multiplies the Fourier
    amplitudes by the ratio target/actual (target = ``margin`` × RRS;
    interpolated in log frequency; below ``f_min`` the ratio falls off as f²
    and the mean is removed; above 50 Hz it is held), transforms back
    (zero-padded, so nothing wraps around), limits the few samples above the
    ZPA to the ZPA (the high-frequency end of the spectrum is the PGA, which
    amplitude scaling alone does not bring down) and removes the displacement
    drift (:meth:`Motion.baseline_corrected`, which moves the PGA by well
    under 1 %). The first half of the
    iterations corrects both ways; the second half only raises the
    frequencies that are still below the target (two-sided matching stalls
    at about ±10 % for 2 % damping), and the iterate whose lowest ratio
    to the target is highest is returned.
    """
    key = str(level).lower()
    if key not in IEEE693_LEVELS:
        raise InputError(f"IEEE 693 level {level!r}: expected one of {', '.join(IEEE693_LEVELS)}")
    z = _check_damping(damping)
    if z <= 0.0:
        raise InputError(f"damping ratio {damping!r}: the IEEE 693 spectrum needs damping > 0")
    st = _num(strong, "strong part", "s", low=20.0)
    T, h, n = _grid(duration, dt)
    if T < st + 4.0:
        raise InputError(f"duration {duration!r} s: expected at least strong part + 4 s = {st + 4.0:g} s")
    if h > 0.01:
        raise InputError(f"time step dt {dt!r} s: expected ≤ 0.01 s (the spectrum is matched up to 50 Hz)")
    try:
        iters = int(iterations)
    except (TypeError, ValueError):
        raise InputError(f"iterations {iterations!r}: expected a whole number ≥ 2") from None
    if iters < 2 or iters != float(iterations):
        raise InputError(f"iterations {iterations!r}: expected a whole number ≥ 2")
    mg = _num(margin, "margin", "(factor on the RRS)", low=1.0, high=1.5)
    f_lo = _num(f_min, "lowest matched frequency f_min", "Hz", low=0.1, high=1.0)
    s = _seed(seed)
    rng = np.random.default_rng(s)

    t = np.arange(n) * h
    t1 = 2.0
    t2 = t1 + st
    env = jennings_envelope(t, t1, t2, np.log(20.0) / (T - t2))
    acc = rng.standard_normal(n) * env

    f_hi = min(50.0, 0.4 / h)
    n_f = int(np.ceil(48 * np.log2(f_hi / f_lo))) + 1
    fm = np.geomspace(f_lo, f_hi, n_f)
    target = mg * ieee693_rrs(fm, key, z) * G
    zpa = float(ieee693_rrs([100.0], key, z)[0]) * G
    b, a, zi = sdof_filters(fm, h, z)
    w2 = (2.0 * np.pi * fm) ** 2

    peak = np.empty(fm.size)

    def spectrum(x):
        sdof_peaks(b, a, zi, np.ascontiguousarray(x), peak)
        return w2 * peak

    nfft = 1 << int(np.ceil(np.log2(n + int(10.0 / h))))    # ≥ 10 s of zeros: no wrap-around
    ff = np.fft.rfftfreq(nfft, h)
    logf = np.log(np.maximum(ff, 1e-12))
    low = ff < f_lo
    n_two = iters // 2
    best, best_score = None, -np.inf
    for it in range(iters + 1):
        ratio = target / spectrum(acc)
        if it >= n_two:
            score = float(np.min(1.0 / ratio))
            if score > best_score:
                best, best_score = acc, score
            ratio = np.maximum(ratio, 1.0)
        if it == iters:
            break
        R = np.interp(logf, np.log(fm), ratio)
        R[low] = ratio[0] * (ff[low] / f_lo) ** 2
        acc = np.fft.irfft(np.fft.rfft(acc, nfft) * R, nfft)[:n]
        acc = np.clip(acc, -zpa, zpa)
        acc = Motion("", h, acc).baseline_corrected().acc
    return Motion(name or f"ieee693-{key}(seed={s})", h, best)


# --------------------------------------------------------------------------------------
# synthetic:NAME?key=value&...
_FLOAT_KEYS = {
    "kanai-tajimi": ("duration", "dt", "pga_g", "omega_g", "zeta_g", "s0", "t1", "t2", "c"),
    "clough-penzien": ("duration", "dt", "pga_g", "omega_g", "zeta_g", "omega_f", "zeta_f",
                       "s0", "t1", "t2", "c"),
    "white-noise": ("duration", "dt", "f_low", "f_high", "rms_g", "pga_g", "taper"),
    "ieee693": ("duration", "dt", "damping", "strong", "margin", "f_min"),
}
_CHOICE_KEYS = {
    "kanai-tajimi": {"envelope": ("jennings", "none")},
    "clough-penzien": {"envelope": ("jennings", "none")},
    "white-noise": {},
    "ieee693": {"level": tuple(IEEE693_LEVELS)},
}
_INT_KEYS = {
    "kanai-tajimi": ("seed",),
    "clough-penzien": ("seed",),
    "white-noise": ("seed",),
    "ieee693": ("seed", "iterations"),
}
_FUNCS = {
    "kanai-tajimi": kanai_tajimi,
    "clough-penzien": clough_penzien,
    "white-noise": band_limited_white_noise,
    "ieee693": ieee693,
}
#: Names accepted after ``synthetic:``.
SYNTHETIC_NAMES = tuple(_FUNCS)


def parse_synthetic(spec: str, seed: int | None = None) -> Motion:
    """Generate the motion described by ``synthetic:NAME[?key=value&...]``.

    Parameters
    ----------
    spec : str
        ``synthetic:`` followed by a name from :data:`SYNTHETIC_NAMES` and,
        optionally, ``?`` and ``key=value`` pairs joined by ``&``. Keys:

        * kanai-tajimi: duration, dt, pga_g, omega_g, zeta_g, s0, t1, t2, c,
          envelope (jennings | none), seed;
        * clough-penzien: the same and omega_f, zeta_f;
        * white-noise: duration, dt, f_low, f_high, rms_g, pga_g, taper, seed;
        * ieee693: level (high | moderate | performance), damping, duration,
          dt, strong, iterations, margin, f_min, seed.

        Units as in the generators (s, Hz, rad/s, g). ``t1``, ``t2``, ``c``
        override the parts of the default Jennings envelope.
    seed : int or None
        Seed used when the spec has no ``seed`` key (None means 0).

    Returns
    -------
    Motion
        The generated record, named by the spec with its seed.

    Raises
    ------
    InputError
        For an unknown name or key, a key given twice, a value that is not a
        number (or not one of the allowed words) and every value the
        generator rejects.

    Examples
    --------
    >>> m = parse_synthetic("synthetic:kanai-tajimi?duration=10&pga_g=0.3", seed=4)
    >>> round(m.pga_g, 6)
    0.3
    """
    text = str(spec).strip()
    if not text.lower().startswith("synthetic:"):
        raise InputError(f"motion {spec!r}: expected 'synthetic:NAME[?key=value&...]' with NAME "
                         f"one of {', '.join(SYNTHETIC_NAMES)}")
    body = text[len("synthetic:"):]
    raw_name, _, query = body.partition("?")
    gen = raw_name.strip().lower().replace("_", "-")
    if gen not in _FUNCS:
        raise InputError(f"synthetic motion {raw_name.strip()!r}: unknown; expected one of "
                         f"{', '.join(SYNTHETIC_NAMES)}")
    floats, ints, choices = _FLOAT_KEYS[gen], _INT_KEYS[gen], _CHOICE_KEYS[gen]
    accepted = sorted(floats + ints + tuple(choices))
    params: dict = {}
    for part in query.split("&") if query else []:
        part = part.strip()
        if not part:
            continue
        key, eq, value = part.partition("=")
        key, value = key.strip().lower(), value.strip()
        if not eq or not key:
            raise InputError(f"synthetic:{gen}: {part!r} is not key=value; accepted keys: "
                             f"{', '.join(accepted)}")
        if key in params:
            raise InputError(f"synthetic:{gen}: key {key!r} given twice")
        if key in floats:
            try:
                x = float(value)
            except ValueError:
                raise InputError(f"synthetic:{gen}: {key}={value!r} is not a number") from None
            if not np.isfinite(x):
                raise InputError(f"synthetic:{gen}: {key}={value!r}: expected a finite number")
            params[key] = x
        elif key in ints:
            try:
                x = int(value)
            except ValueError:
                raise InputError(f"synthetic:{gen}: {key}={value!r}: expected a whole number") from None
            params[key] = x
        elif key in choices:
            allowed = choices[key]
            if value.lower() not in allowed:
                raise InputError(f"synthetic:{gen}: {key}={value!r}: expected one of "
                                 f"{', '.join(allowed)}")
            params[key] = value.lower()
        else:
            raise InputError(f"synthetic:{gen}: unknown key {key!r}; accepted keys: "
                             f"{', '.join(accepted)}")
    if "seed" not in params:
        params["seed"] = _seed(seed)
    canonical = f"synthetic:{gen}?" + "&".join(
        f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in params.items())
    if gen in ("kanai-tajimi", "clough-penzien"):
        env_keys = [k for k in ("t1", "t2", "c") if k in params]
        mode = params.pop("envelope", "jennings")
        if mode == "none":
            if env_keys:
                raise InputError(f"synthetic:{gen}: envelope=none with {', '.join(env_keys)}: "
                                 f"give the envelope parts only with envelope=jennings")
            params["envelope"] = None
        elif env_keys:
            defaults = default_envelope(params.get("duration", 20.0))
            params["envelope"] = tuple(params.pop(k, d) for k, d in zip(("t1", "t2", "c"), defaults))
    try:
        return _FUNCS[gen](**params, name=canonical)
    except InputError as exc:
        raise InputError(f"synthetic:{gen}: {exc}") from None
