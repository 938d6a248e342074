"""System identification: measured frequency responses and fitted models.

The tools a lab uses to characterise an actuator (or a whole loop) before a
hybrid test, and to check afterwards what the loop actually did:

* :func:`h1_frf` — the H1 frequency-response estimate (Welch-averaged
  cross-spectrum over input auto-spectrum, Hann window) and the ordinary
  coherence;
* :func:`fit_transfer_function` — a continuous-time rational fit of such an
  estimate (Levy's linearised least squares, then Sanathanan–Koerner
  iterations, on a scaled frequency axis), returned as a stable
  :class:`control.TransferFunction`;
* :func:`mimo_frf` — the closed-loop MIMO estimate from independent
  random excitations (joint input-output method);
* :func:`periodic_frf` — the leakage-free MIMO estimate from periodic
  excitation over one or more experiments;
* :func:`fit_discrete_transfer_function` — the same kind of fit in ``z⁻¹``
  for responses between sampled signals;
* :func:`fit_delay_model` — a low-order rational model times a pure delay;
* :func:`equivalent_delay` and :func:`phase_delay` — the delay read from the
  phase of a measured or modelled response;
* :func:`identify` — run an excitation through a callable and do all of the
  above;
* :func:`bode_plot` — a PNG of the estimate, its coherence and the models;
  :func:`bode_grid` — every input–output pair of a matrix estimate, each with its coherence.

Conventions: frequencies are in Hz in every argument and attribute named
``*_hz`` or ``f*``; angular frequencies (rad/s) only inside; phases are in
degrees in :class:`FrequencyResponse` and radians nowhere in the public API.
The system is ``y = H u``: the phase of a lag is negative.
"""

from __future__ import annotations

import csv
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
from scipy import optimize, signal

import control

from vlab.errors import InputError

__all__ = [
    "FrequencyResponse",
    "DelayModel",
    "IdentificationResult",
    "h1_frf",
    "frequency_response",
    "fit_transfer_function",
    "mimo_frf",
    "periodic_frf",
    "fit_discrete_transfer_function",
    "fit_delay_model",
    "fit_error_pct",
    "equivalent_delay",
    "phase_delay",
    "band_limited_noise",
    "identify",
    "bode_plot",
    "bode_grid",
]


# ---------------------------------------------------------------------------
# Data containers
# ---------------------------------------------------------------------------
@dataclass
class FrequencyResponse:
    """A frequency response sampled at discrete frequencies.

    Parameters
    ----------
    freq_hz : ndarray, shape (nf,)
        Frequencies, Hz, increasing.
    H : ndarray of complex, shape (nf,) or (nf, ny)
        Response ``Y/U`` (output units per input unit) at ``freq_hz``; one
        column per output when there are several.
    coherence : ndarray, shape like ``H``
        Ordinary coherence, between 0 and 1 (all ones for an exact,
        model-computed response).

    Notes
    -----
    ``magnitude`` is ``|H|`` (no dB); ``phase_deg`` is the phase in degrees,
    unwrapped along frequency (so a pure delay gives a straight line) and
    shifted by a multiple of 360° so that its lowest-frequency value lies in
    (−180°, 180°].
    """

    freq_hz: np.ndarray
    H: np.ndarray
    coherence: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        self.freq_hz = np.asarray(self.freq_hz, dtype=float).ravel()
        self.H = np.asarray(self.H, dtype=complex)
        if self.H.shape[0] != self.freq_hz.size or self.H.ndim not in (1, 2):
            raise InputError(
                f"H has shape {self.H.shape}; expected ({self.freq_hz.size},) or "
                f"({self.freq_hz.size}, ny) to match freq_hz")
        if self.coherence is None:
            self.coherence = np.ones(self.H.shape)
        self.coherence = np.asarray(self.coherence, dtype=float)
        if self.coherence.shape != self.H.shape:
            raise InputError(
                f"coherence has shape {self.coherence.shape}; expected {self.H.shape} like H")

    # -- derived quantities -------------------------------------------------
    @property
    def n_outputs(self) -> int:
        """Number of outputs (columns of ``H``)."""
        return 1 if self.H.ndim == 1 else self.H.shape[1]

    @property
    def magnitude(self) -> np.ndarray:
        """``|H|``, output units per input unit (linear, not dB)."""
        return np.abs(self.H)

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of ``H``, degrees, unwrapped along frequency."""
        ph = np.unwrap(np.angle(self.H), axis=0)
        ph0 = ph[:1]
        ph = ph - 2 * np.pi * np.round((ph0 - np.angle(np.exp(1j * ph0))) / (2 * np.pi))
        return np.degrees(ph)

    def output(self, k: int) -> "FrequencyResponse":
        """The response of one output.

        Parameters
        ----------
        k : int
            Output index (0-based).

        Returns
        -------
        FrequencyResponse
            Single-output response (``self`` when there is only one output).
        """
        if self.H.ndim == 1:
            if k != 0:
                raise InputError(f"output {k} requested from a single-output response; use 0")
            return self
        if not 0 <= k < self.H.shape[1]:
            raise InputError(f"output {k} out of range 0..{self.H.shape[1] - 1}")
        return FrequencyResponse(self.freq_hz, self.H[:, k], self.coherence[:, k])

    def band(self, fmin: float | None = None, fmax: float | None = None) -> "FrequencyResponse":
        """The part of the response inside a band.

        Parameters
        ----------
        fmin, fmax : float, optional
            Band edges, Hz (inclusive); ``None`` leaves that side open.

        Returns
        -------
        FrequencyResponse
        """
        sel = _band_mask(self.freq_hz, fmin, fmax)
        return FrequencyResponse(self.freq_hz[sel], self.H[sel], self.coherence[sel])

    def to_csv(self, path: str | Path) -> Path:
        """Write the response as CSV.

        Columns ``freq_hz,magnitude,phase_deg,coherence`` (Hz, output per
        input unit, degrees, –); with several outputs ``magnitude_k,
        phase_deg_k, coherence_k`` for k = 0, 1, …

        Parameters
        ----------
        path : str or Path
            File to write.

        Returns
        -------
        Path
            The path written.
        """
        path = Path(path)
        mag, ph, coh = self.magnitude, self.phase_deg, self.coherence
        if self.H.ndim == 1:
            header = ["freq_hz", "magnitude", "phase_deg", "coherence"]
            cols = [self.freq_hz, mag, ph, coh]
        else:
            header = ["freq_hz"]
            cols = [self.freq_hz]
            for k in range(self.H.shape[1]):
                header += [f"magnitude_{k}", f"phase_deg_{k}", f"coherence_{k}"]
                cols += [mag[:, k], ph[:, k], coh[:, k]]
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for row in zip(*cols):
                w.writerow([f"{v:.10g}" for v in row])
        return path


@dataclass
class DelayModel:
    """A rational transfer function followed by a pure delay, ``G(s)·e^{−sτ}``.

    Parameters
    ----------
    tf : control.TransferFunction
        The delay-free continuous-time part (SISO).
    delay_s : float
        The pure delay τ, s (≥ 0).
    """

    tf: control.TransferFunction
    delay_s: float

    def __call__(self, s: complex | np.ndarray) -> np.ndarray:
        """Evaluate the model.

        Parameters
        ----------
        s : complex or ndarray of complex
            Laplace variable, rad/s (``j·2π·f`` on the frequency axis).

        Returns
        -------
        ndarray of complex
            ``G(s)·e^{−sτ}``.
        """
        s = np.asarray(s, dtype=complex)
        return _tf_eval(self.tf, s) * np.exp(-s * self.delay_s)

    def frequency_response(self, freq_hz: np.ndarray) -> FrequencyResponse:
        """The exact response at given frequencies.

        Parameters
        ----------
        freq_hz : array_like
            Frequencies, Hz.

        Returns
        -------
        FrequencyResponse
            With coherence 1.
        """
        return frequency_response(self, freq_hz)

    def poles(self) -> np.ndarray:
        """Poles of the rational part.

        Returns
        -------
        ndarray of complex
            Poles, rad/s.
        """
        return np.asarray(self.tf.poles())

    def pade(self, order: int = 3) -> control.TransferFunction:
        """A rational approximation of the whole model.

        Parameters
        ----------
        order : int
            Order of the Padé approximant of ``e^{−sτ}``.

        Returns
        -------
        control.TransferFunction
            ``G(s)`` times the Padé approximant.
        """
        num, den = control.pade(self.delay_s, order)
        return self.tf * control.tf(num, den)


@dataclass
class IdentificationResult:
    """What :func:`identify` returns.

    Attributes
    ----------
    u, y : ndarray
        Excitation and response histories used (after ``discard``).
    dt : float
        Sample interval, s.
    frf : FrequencyResponse
        H1 estimate.
    model : control.TransferFunction or DelayModel
        Fitted model.
    equivalent_delay_s : float
        Phase-slope delay of the estimate over the fitted band, s.
    fit_error_pct : float
        Coherence-weighted relative RMS misfit of ``model`` against ``frf``
        over the fitted band, % (see :func:`fit_error_pct`).
    """

    u: np.ndarray
    y: np.ndarray
    dt: float
    frf: FrequencyResponse
    model: object
    equivalent_delay_s: float
    fit_error_pct: float


# ---------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------
def _band_mask(f: np.ndarray, fmin: float | None, fmax: float | None) -> np.ndarray:
    sel = np.ones(f.shape, dtype=bool)
    if fmin is not None:
        sel &= f >= fmin
    if fmax is not None:
        sel &= f <= fmax
    return sel


def _tf_coeffs(tf: control.TransferFunction, discrete_ok: bool = False
               ) -> tuple[np.ndarray, np.ndarray]:
    if tf.ninputs != 1 or tf.noutputs != 1:
        raise InputError(f"a SISO transfer function is required; got {tf.noutputs}x{tf.ninputs}")
    if not (discrete_ok or control.isctime(tf, strict=False)):
        raise InputError(f"a continuous-time transfer function is required; got dt={tf.dt}")
    return (np.atleast_1d(np.asarray(tf.num[0][0], float)),
            np.atleast_1d(np.asarray(tf.den[0][0], float)))


def _tf_eval(tf: control.TransferFunction, s: np.ndarray) -> np.ndarray:
    """Response at ``s`` (a discrete model: at ``z = e^{s·dt}``)."""
    num, den = _tf_coeffs(tf, discrete_ok=True)
    x = s if control.isctime(tf, strict=False) else np.exp(s * tf.dt)
    return np.polyval(num, x) / np.polyval(den, x)


def _evaluate(model, freq_hz: np.ndarray) -> np.ndarray:
    """Complex response of a TF, a DelayModel, an FRF (interpolated) or a callable of s."""
    s = 2j * np.pi * np.asarray(freq_hz, float)
    if isinstance(model, control.TransferFunction):
        return _tf_eval(model, s)
    if isinstance(model, control.StateSpace):
        return _tf_eval(control.ss2tf(model), s)
    if isinstance(model, (DelayModel,)) or callable(model):
        return np.asarray(model(s), dtype=complex) * np.ones(s.shape)
    raise InputError(f"cannot evaluate a model of type {type(model).__name__}; "
                     "give a control.TransferFunction, a DelayModel or a callable of s")


def _siso(frf: FrequencyResponse) -> FrequencyResponse:
    if not isinstance(frf, FrequencyResponse):
        raise InputError(f"a FrequencyResponse is required; got {type(frf).__name__}")
    if frf.n_outputs != 1:
        raise InputError(f"the response has {frf.n_outputs} outputs; select one with "
                         "frf.output(k)")
    return frf if frf.H.ndim == 1 else frf.output(0)


def _weights(frf: FrequencyResponse, weight) -> np.ndarray:
    coh = np.clip(frf.coherence, 0.0, 1.0)
    if weight is None or (isinstance(weight, str) and weight == "none"):
        w = np.ones(frf.freq_hz.size)
    elif isinstance(weight, str) and weight == "coherence":
        w = coh.copy()
    elif isinstance(weight, str) and weight == "relative":
        mag = np.abs(frf.H)
        w = coh / np.maximum(mag, 1e-300 + 1e-12 * mag.max()) ** 2
    elif isinstance(weight, str):
        raise InputError(f"weight={weight!r}; use 'coherence', 'relative', 'none' or an array")
    else:
        w = np.asarray(weight, dtype=float).ravel()
        if w.size != frf.freq_hz.size:
            raise InputError(f"weight array has {w.size} values; the band has "
                             f"{frf.freq_hz.size} frequencies")
    if np.any(w < 0) or not np.any(w > 0):
        raise InputError("weights must be non-negative and not all zero")
    return w


# ---------------------------------------------------------------------------
# Estimation
# ---------------------------------------------------------------------------
def h1_frf(u: np.ndarray, y: np.ndarray, dt: float, nperseg: int | None = None,
           fmax: float | None = None, noverlap: int | None = None) -> FrequencyResponse:
    """H1 frequency-response estimate and coherence from input/output records.

    ``H1(f) = G_uy(f) / G_uu(f)``: Welch-averaged cross-spectrum of input and
    output over the input auto-spectrum, Hann window, 50 % overlap, mean
    removed per segment. Uncorrelated noise on the output does not bias H1
    (it lowers the coherence); noise on the input biases it low.

    Parameters
    ----------
    u : array_like, shape (n,)
        Input (excitation) history, any unit.
    y : array_like, shape (n,) or (n, ny)
        Output history or histories sampled at the same instants.
    dt : float
        Sample interval, s.
    nperseg : int, optional
        Segment length, samples. Default: the largest power of two not above
        ``n/8`` (at least 8 averages with the overlap), at most ``n``.
    fmax : float, optional
        Highest frequency kept, Hz (default: Nyquist).
    noverlap : int, optional
        Overlap, samples (default ``nperseg // 2``).

    Returns
    -------
    FrequencyResponse
        ``freq_hz`` from 0 to ``fmax`` in steps of ``1/(nperseg·dt)`` Hz;
        ``H`` with shape ``(nf,)`` for one output, ``(nf, ny)`` for several;
        the ordinary coherence ``|G_uy|²/(G_uu G_yy)``.

    Raises
    ------
    InputError
        On mismatched lengths, a non-positive ``dt`` or too short a record.
    """
    u = np.asarray(u, dtype=float).ravel()
    y = np.asarray(y, dtype=float)
    if not dt > 0:
        raise InputError(f"dt={dt} s; must be > 0")
    single = y.ndim == 1
    y2 = y.reshape(-1, 1) if single else y
    if y2.ndim != 2 or y2.shape[0] != u.size:
        raise InputError(f"y has shape {y.shape}; expected ({u.size},) or ({u.size}, ny) "
                         "like u")
    n = u.size
    if n < 16:
        raise InputError(f"record of {n} samples; at least 16 are needed")
    if nperseg is None:
        nperseg = max(16, 1 << int(np.floor(np.log2(max(n / 8, 1)))))
    nperseg = int(min(nperseg, n))
    if nperseg < 4:
        raise InputError(f"nperseg={nperseg}; must be at least 4 samples")
    fs = 1.0 / dt
    kw = dict(fs=fs, window="hann", nperseg=nperseg, noverlap=noverlap, detrend="constant")
    f, Puu = signal.welch(u, **kw)
    if not np.any(Puu > 0):
        raise InputError("the input u is constant: nothing to identify")
    H = np.empty((f.size, y2.shape[1]), dtype=complex)
    coh = np.empty((f.size, y2.shape[1]))
    for k in range(y2.shape[1]):
        _, Puy = signal.csd(u, y2[:, k], **kw)
        _, Pyy = signal.welch(y2[:, k], **kw)
        with np.errstate(divide="ignore", invalid="ignore"):
            H[:, k] = Puy / Puu
            coh[:, k] = np.abs(Puy) ** 2 / (Puu * Pyy)
    coh = np.nan_to_num(np.clip(coh, 0.0, 1.0))
    H = np.nan_to_num(H)
    sel = _band_mask(f, None, fmax)
    if single:
        return FrequencyResponse(f[sel], H[sel, 0], coh[sel, 0])
    return FrequencyResponse(f[sel], H[sel], coh[sel])


def frequency_response(model, freq_hz: np.ndarray) -> FrequencyResponse:
    """The exact response of a model at ``freq_hz`` (Hz), coherence 1.

    Parameters
    ----------
    model : control.TransferFunction, control.StateSpace, DelayModel or callable
        SISO model (continuous, or discrete: evaluated at z = e^{jωΔt}), or any callable
        of complex ``s`` (rad/s).
    freq_hz : array_like
        Frequencies, Hz.

    Returns
    -------
    FrequencyResponse
    """
    f = np.asarray(freq_hz, dtype=float).ravel()
    return FrequencyResponse(f, _evaluate(model, f), np.ones(f.size))


# ---------------------------------------------------------------------------
# Fitting
# ---------------------------------------------------------------------------
def _sk_fit(w: np.ndarray, H: np.ndarray, wt: np.ndarray, n_num: int, n_den: int,
            max_iter: int, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Levy + Sanathanan–Koerner on scaled frequency. Returns (num, den) in s, highest first."""
    w_abs = np.abs(w[w != 0])
    w0 = float(np.sqrt(w_abs.min() * w_abs.max())) if w_abs.size else 1.0
    sp = 1j * w / w0                                   # scaled Laplace variable
    Vn = sp[:, None] ** np.arange(n_num + 1)[None, :]  # b_0..b_m
    Vd = sp[:, None] ** np.arange(n_den)[None, :]      # a_0..a_{n-1}; a_n = 1
    rhs0 = H * sp ** n_den
    A0 = np.hstack([Vn, -H[:, None] * Vd])
    sq = np.sqrt(wt)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        theta = _sk_loop(A0, rhs0, sq, Vd, sp, n_num, n_den, max_iter, tol)
    bs = theta[:n_num + 1]
    as_ = np.concatenate([theta[n_num + 1:], [1.0]])
    # Unscale: coefficient of s^k is c'_k / w0^k.
    bs = bs / w0 ** np.arange(n_num + 1)
    as_ = as_ / w0 ** np.arange(n_den + 1)
    lead = as_[-1]
    return bs[::-1] / lead, as_[::-1] / lead


def _sk_loop(A0, rhs0, sq, Vd, sp, n_num, n_den, max_iter, tol):
    d_prev = np.ones(sp.size, dtype=complex)
    theta_prev = None
    theta = None
    for _ in range(max_iter):
        g = sq / np.abs(d_prev)
        A = A0 * g[:, None]
        b = rhs0 * g
        Ar = np.vstack([A.real, A.imag])
        br = np.concatenate([b.real, b.imag])
        scale = np.linalg.norm(Ar, axis=0)
        scale[scale == 0] = 1.0
        try:
            cand = np.linalg.lstsq(Ar / scale, br, rcond=None)[0] / scale
        except np.linalg.LinAlgError:
            cand = None
        d_new = None if cand is None else Vd @ cand[n_num + 1:] + sp ** n_den
        if cand is None or not np.all(np.isfinite(d_new)) or np.any(d_new == 0):
            if theta is None:
                raise InputError(f"the least-squares fit of orders ({n_num}, {n_den}) is "
                                 "numerically singular; lower the orders or change the band")
            break                                      # keep the last good iterate
        theta, d_prev = cand, d_new
        if theta_prev is not None:
            change = np.linalg.norm(theta - theta_prev) / max(np.linalg.norm(theta), 1e-300)
            if change < tol:
                break
        theta_prev = theta
    return theta


def _stabilise(den: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reflect right-half-plane roots of ``den`` into the left half-plane."""
    if den.size <= 1:
        return den, np.array([])
    r = np.roots(den)
    bad = r.real > 0
    if not np.any(bad):
        return den, np.array([])
    moved = r[bad].copy()
    r[bad] = -r[bad].real + 1j * r[bad].imag
    new = np.real(np.poly(r)) * den[0]
    return new, moved


def mimo_frf(excitations: np.ndarray, inputs: np.ndarray, outputs: np.ndarray, dt: float,
             nperseg: int = 4096) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-loop MIMO frequency response ``Y = H U`` from independent excitations.

    With feedback loops closed during the test, the plant inputs ``U`` are
    correlated with the noise; the excitations ``R`` (added to the inputs,
    mutually independent) are not, so ``H = S_ry·S_ru⁻¹`` per frequency is
    unbiased (the joint input-output method).

    Parameters
    ----------
    excitations : ndarray, shape (n, nr)
    inputs : ndarray, shape (n, nu), nu == nr
    outputs : ndarray, shape (n, ny)
    dt : float
        Sample interval, s.

    Returns
    -------
    freq_hz : ndarray
    H : ndarray, shape (nf, ny, nu), complex
    coherence : ndarray, shape (nf, ny)
        Multiple coherence of each output with all the excitations.
    """
    fs = 1.0 / dt
    nr = excitations.shape[1]
    f, _ = signal.csd(excitations[:, 0], excitations[:, 0], fs=fs, nperseg=nperseg)
    s_rr = np.zeros((len(f), nr, nr), complex)
    s_ru = np.zeros((len(f), nr, inputs.shape[1]), complex)
    s_ry = np.zeros((len(f), nr, outputs.shape[1]), complex)
    for i in range(nr):
        for j in range(nr):
            s_rr[:, i, j] = signal.csd(excitations[:, i], excitations[:, j], fs=fs, nperseg=nperseg)[1]
        for j in range(inputs.shape[1]):
            s_ru[:, i, j] = signal.csd(excitations[:, i], inputs[:, j], fs=fs, nperseg=nperseg)[1]
        for j in range(outputs.shape[1]):
            s_ry[:, i, j] = signal.csd(excitations[:, i], outputs[:, j], fs=fs, nperseg=nperseg)[1]
    h_t = np.linalg.solve(s_ru, s_ry)
    coh = np.zeros((len(f), outputs.shape[1]))
    for j in range(outputs.shape[1]):
        s_yy = signal.welch(outputs[:, j], fs=fs, nperseg=nperseg)[1]
        v = s_ry[:, :, j]
        explained = np.real(np.einsum("fi,fij,fj->f", np.conj(v), np.linalg.inv(s_rr), v))
        coh[:, j] = np.clip(explained / np.maximum(s_yy, 1e-300), 0.0, 1.0)
    return f, np.transpose(h_t, (0, 2, 1)), coh


def periodic_frf(inputs: Sequence[np.ndarray], outputs: Sequence[np.ndarray], period: int,
                 dt: float, skip: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """MIMO frequency response from periodic excitation, one or more experiments.

    Each experiment repeats one excitation period; after ``skip`` periods
    (the transient) the responses are periodic too, so the DFT of each later
    period is exact at the excited frequencies — no window and no leakage,
    which a Welch estimate of a lightly damped or slowly decaying system
    suffers from. The periods are averaged (noise falls as 1/√periods) and,
    per frequency, ``H = Y U⁺`` over the experiments (least squares when there
    are more experiments than inputs). The inputs are the measured plant
    inputs, so loops closed during the test do not bias the estimate
    (Pintelon & Schoukens, *System Identification*, ch. 2 and 7).

    Parameters
    ----------
    inputs : sequence of ndarray, each shape (n, nu)
        Plant inputs of every experiment (at least ``nu`` experiments whose
        excitations differ).
    outputs : sequence of ndarray, each shape (n, ny)
        Plant outputs of every experiment.
    period : int
        Samples per excitation period.
    dt : float
        Sample interval, s.
    skip : int
        Leading periods dropped as transient.

    Returns
    -------
    freq_hz : ndarray
        The DFT frequencies of one period without DC, Hz.
    H : ndarray, shape (nf, ny, nu), complex
    """
    if len(inputs) != len(outputs) or not inputs:
        raise InputError(f"{len(inputs)} input and {len(outputs)} output records; give one of "
                         "each per experiment")
    nu = np.asarray(inputs[0]).reshape(len(inputs[0]), -1).shape[1]
    if len(inputs) < nu:
        raise InputError(f"{len(inputs)} experiments for {nu} inputs; need at least {nu}")

    def spectrum(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, float).reshape(len(x), -1)
        n_per = len(x) // period - skip
        if n_per < 1:
            raise InputError(f"a record of {len(x)} samples holds no period of {period} "
                             f"samples after the {skip} skipped")
        x = x[skip * period:(skip + n_per) * period]
        return np.fft.rfft(x.reshape(n_per, period, -1), axis=1).mean(axis=0)[1:]

    u = np.stack([spectrum(x) for x in inputs], axis=-1)   # (nf, nu, n_exp)
    y = np.stack([spectrum(x) for x in outputs], axis=-1)  # (nf, ny, n_exp)
    h = y @ np.linalg.pinv(u)
    return np.fft.rfftfreq(period, dt)[1:], h


def fit_discrete_transfer_function(frf: FrequencyResponse, dt: float, n_num: int, n_den: int,
                                   weight="relative", max_iter: int = 50,
                                   tol: float = 1e-10) -> control.TransferFunction:
    """Discrete-time rational fit ``B(z⁻¹)/A(z⁻¹)`` of a response sampled at ``dt``.

    For a response measured between sampled signals (a digital controller's
    output and a sampled sensor), a model in ``z`` holds the zero-order holds,
    the computation delays and the aliasing exactly, up to Nyquist, where a
    continuous model discretised afterwards does not. Levy's linearisation
    (``Σ w |B − H A|²``, ``A`` monic), then Sanathanan–Koerner iterations
    (each equation divided by ``|A_prev|``) towards the output error
    ``Σ w |B/A − H|²``.

    Parameters
    ----------
    frf : FrequencyResponse
        Single-output response; frequencies below Nyquist.
    dt : float
        Sample interval of the model, s.
    n_num, n_den : int
        Degrees in ``z⁻¹`` of ``B`` (``b0 … b_m``) and ``A`` (``1, a1 … a_n``).
    weight : {'coherence', 'relative', 'none'} or array_like
        As in :func:`fit_transfer_function`.
    max_iter : int
        Largest number of SK iterations.
    tol : float
        Relative change of the coefficients that stops the iterations.

    Returns
    -------
    control.TransferFunction
        Discrete (``dt``). Poles outside the unit circle are reflected
        (``p → 1/p̄``: same magnitude response) and a :class:`RuntimeWarning`
        says so.
    """
    frf = _siso(frf)
    if n_num < 0 or n_den < 0 or int(n_num) != n_num or int(n_den) != n_den:
        raise InputError(f"n_num={n_num}, n_den={n_den}; both must be integers >= 0")
    if not dt > 0 or np.any(frf.freq_hz >= 0.5 / dt):
        raise InputError(f"dt={dt} s: the response must lie below Nyquist ({0.5 / dt:g} Hz)")
    n_num, n_den = int(n_num), int(n_den)
    wt = _weights(frf, weight)
    keep = wt > 0
    if 2 * int(keep.sum()) < n_num + 1 + n_den:
        raise InputError(f"{int(keep.sum())} usable frequencies for {n_num + 1 + n_den} "
                         "coefficients; widen the band or lower the orders")
    h = frf.H[keep]
    zinv = np.exp(-2j * np.pi * frf.freq_hz[keep] * dt)
    vb = zinv[:, None] ** np.arange(n_num + 1)[None, :]
    va = zinv[:, None] ** np.arange(1, n_den + 1)[None, :]
    m0 = np.hstack([vb, -h[:, None] * va])
    sq = np.sqrt(wt[keep])
    a_prev = np.ones(h.size, complex)
    theta = theta_prev = None
    for _ in range(max_iter):
        g = sq / np.abs(a_prev)
        m = np.vstack([(m0 * g[:, None]).real, (m0 * g[:, None]).imag])
        rhs = np.concatenate([(h * g).real, (h * g).imag])
        scale = np.linalg.norm(m, axis=0)
        scale[scale == 0] = 1.0
        theta = np.linalg.lstsq(m / scale, rhs, rcond=None)[0] / scale
        a_prev = 1.0 + va @ theta[n_num + 1:]
        if theta_prev is not None and \
                np.linalg.norm(theta - theta_prev) < tol * np.linalg.norm(theta):
            break
        theta_prev = theta
    b = theta[:n_num + 1].copy()
    b[np.abs(b) < 1e-12 * np.abs(b).max()] = 0.0  # round-off where the response has none
    a = np.concatenate([[1.0], theta[n_num + 1:]])
    poles = np.roots(a)
    outside = np.abs(poles) > 1.0
    if np.any(outside):
        warnings.warn(f"fit_discrete_transfer_function: {int(outside.sum())} pole(s) outside the "
                      "unit circle reflected inside (magnitude kept, phase changed); consider "
                      "other orders or another band", RuntimeWarning, stacklevel=2)
        g = np.prod(np.abs(poles[outside]))  # |z − p| = |p|·|z − 1/p̄| on the unit circle
        poles[outside] = 1.0 / np.conj(poles[outside])
        a = np.real(np.poly(poles)) * g
    n = max(n_num, n_den)  # polynomials in z⁻¹ → powers of z, highest first
    return control.tf(np.concatenate([b, np.zeros(n - n_num)]),
                      np.concatenate([a, np.zeros(n - n_den)]), dt)


def fit_transfer_function(frf: FrequencyResponse, n_num: int, n_den: int,
                          fmin: float | None = None, fmax: float | None = None,
                          weight="coherence", max_iter: int = 100,
                          tol: float = 1e-10) -> control.TransferFunction:
    """Continuous-time rational least-squares fit ``N(s)/D(s)`` of a response.

    Levy's linearisation (minimise ``Σ w |N(jω) − H D(jω)|²``, linear in the
    coefficients, ``D`` monic) gives the start; Sanathanan–Koerner
    iterations then divide each equation by ``|D_prev(jω)|`` so that the
    minimised quantity tends to the weighted output error
    ``Σ w |N/D − H|²``. Frequencies are scaled by the geometric mean of the
    band and the least-squares columns normalised, for conditioning.

    Parameters
    ----------
    frf : FrequencyResponse
        Single-output response to fit (``frf.output(k)`` selects one).
    n_num, n_den : int
        Degrees of numerator and denominator (``n_den`` = number of poles).
    fmin, fmax : float, optional
        Band fitted, Hz (default: the whole response).
    weight : {'coherence', 'relative', 'none'} or array_like
        ``'coherence'`` weights each frequency by its coherence γ²
        (absolute error); ``'relative'`` by γ²/|H|² (relative error, for
        responses spanning decades); ``'none'`` uniformly; or one
        non-negative weight per frequency in the band.
    max_iter : int
        Maximum number of SK iterations.
    tol : float
        Stop when the relative change of the coefficient vector is below this.

    Returns
    -------
    control.TransferFunction
        Continuous-time, monic denominator. Poles found in the right
        half-plane are reflected (``p → −conj(p)``: same magnitude response,
        different phase) and a :class:`RuntimeWarning` says so.

    Raises
    ------
    InputError
        On bad degrees or a band with too few frequencies.
    """
    frf = _siso(frf)
    if n_num < 0 or n_den < 0 or int(n_num) != n_num or int(n_den) != n_den:
        raise InputError(f"n_num={n_num}, n_den={n_den}; both must be integers >= 0")
    n_num, n_den = int(n_num), int(n_den)
    band = frf.band(fmin, fmax)
    wt = _weights(band, weight)
    keep = wt > 0
    n_par = n_num + 1 + n_den
    if 2 * int(keep.sum()) < n_par:
        raise InputError(f"{int(keep.sum())} usable frequencies in {fmin}..{fmax} Hz for "
                         f"{n_par} coefficients; widen the band or lower the orders")
    w = 2 * np.pi * band.freq_hz[keep]
    num, den = _sk_fit(w, band.H[keep], wt[keep], n_num, n_den, max_iter, tol)
    den, moved = _stabilise(den)
    if moved.size:
        warnings.warn(
            f"fit_transfer_function: {moved.size} unstable pole(s) {np.round(moved, 4)} rad/s "
            "reflected into the left half-plane (magnitude kept, phase changed); "
            "consider other orders or another band", RuntimeWarning, stacklevel=2)
    num = np.trim_zeros(num, "f") if np.any(num) else np.array([0.0])
    return control.tf(num, den)


def fit_error_pct(frf: FrequencyResponse, model, fmin: float | None = None,
                  fmax: float | None = None, weight="coherence") -> float:
    """Weighted relative RMS misfit of a model against a response, %.

    ``100·sqrt(Σ w |M − H|² / Σ w |H|²)`` over the band.

    Parameters
    ----------
    frf : FrequencyResponse
        Single-output response.
    model : control.TransferFunction, DelayModel or callable of s
        The model evaluated at ``j·2π·frf.freq_hz``.
    fmin, fmax : float, optional
        Band, Hz.
    weight : str or array_like
        As in :func:`fit_transfer_function`.

    Returns
    -------
    float
        Misfit, % of the response's weighted RMS magnitude.
    """
    band = _siso(frf).band(fmin, fmax)
    wt = _weights(band, weight)
    Hm = _evaluate(model, band.freq_hz)
    return float(100 * np.sqrt(np.sum(wt * np.abs(Hm - band.H) ** 2)
                               / np.sum(wt * np.abs(band.H) ** 2)))


def fit_delay_model(frf: FrequencyResponse, order: int, fmin: float | None = None,
                    fmax: float | None = None, weight="coherence", n_num: int = 0,
                    delay_bounds: tuple[float, float] | None = None,
                    n_grid: int = 61, polish: bool = True) -> DelayModel:
    """Fit ``G(s)·e^{−sτ}``: a low-order (by default all-pole) model times a delay.

    For a trial τ the response is advanced by ``e^{+jωτ}`` and fitted by
    :func:`fit_transfer_function`; τ minimises the weighted output error of the
    complete model. A coarse scan over ``delay_bounds`` precedes a bounded
    scalar refinement, because the error is not unimodal in τ; the SK fixed
    point is then polished by nonlinear least squares (``polish``).

    Parameters
    ----------
    frf : FrequencyResponse
        Single-output response.
    order : int
        Number of poles of ``G``.
    fmin, fmax : float, optional
        Band fitted, Hz.
    weight : str or array_like
        As in :func:`fit_transfer_function`.
    n_num : int
        Numerator degree of ``G`` (0: all-pole, ``b0/D(s)``).
    delay_bounds : (float, float), optional
        Range searched for τ, s. Default ``(0, max(2·τ_eq, 2/f_max_band))``
        with τ_eq the phase-slope delay of the band.
    n_grid : int
        Points of the coarse scan.
    polish : bool
        Finish with a Levenberg–Marquardt minimisation of the weighted output
        error over the coefficients and τ together (kept only if it lowers
        the error and stays stable with τ ≥ 0).

    Returns
    -------
    DelayModel
        ``tf`` (stable, see :func:`fit_transfer_function`) and ``delay_s``, s.
    """
    frf = _siso(frf)
    band = frf.band(fmin, fmax)
    if band.freq_hz.size < order + n_num + 2:
        raise InputError(f"{band.freq_hz.size} frequencies in the band; too few for order "
                         f"{order}")
    wt = _weights(band, weight)
    w = 2 * np.pi * band.freq_hz
    if delay_bounds is None:
        pos = band.freq_hz[band.freq_hz > 0]
        t_eq = abs(equivalent_delay(band, pos.min(), pos.max())) if pos.size > 2 else 0.0
        delay_bounds = (0.0, max(2 * t_eq, 2.0 / pos.max()))
    lo, hi = map(float, delay_bounds)
    if not 0 <= lo < hi:
        raise InputError(f"delay_bounds=({lo}, {hi}) s; need 0 <= low < high")

    def fit_at(tau: float):
        adv = FrequencyResponse(band.freq_hz, band.H * np.exp(1j * w * tau), band.coherence)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            tf = fit_transfer_function(adv, n_num, order, weight=wt)
        model = DelayModel(tf, tau)
        return float(np.sum(wt * np.abs(model(1j * w) - band.H) ** 2)), tf

    taus = np.linspace(lo, hi, max(3, int(n_grid)))
    costs = np.array([fit_at(t)[0] for t in taus])
    i = int(np.argmin(costs))
    a, b = taus[max(i - 1, 0)], taus[min(i + 1, taus.size - 1)]
    res = optimize.minimize_scalar(lambda t: fit_at(t)[0], bounds=(a, b), method="bounded",
                                   options={"xatol": 1e-9 + 1e-7 * hi})
    tau = float(res.x) if res.fun <= costs[i] else float(taus[i])
    # Final fit at the chosen delay, this time letting the stability warning through.
    adv = FrequencyResponse(band.freq_hz, band.H * np.exp(1j * w * tau), band.coherence)
    tf = fit_transfer_function(adv, n_num, order, weight=wt)
    if polish:
        tf, tau = _polish_delay_model(w, band.H, wt, tf, tau)
    return DelayModel(tf, tau)


def _polish_delay_model(w, H, wt, tf, tau):
    """Levenberg–Marquardt on (coefficients, τ) of the weighted output error.

    Works in the scaled variable s/w0; keeps the start when it does not
    improve the cost or the result is unstable or has a negative delay.
    """
    num, den = _tf_coeffs(tf)
    w_abs = np.abs(w[w != 0])
    w0 = float(np.sqrt(w_abs.min() * w_abs.max())) if w_abs.size else 1.0
    m, nd = num.size - 1, den.size - 1
    bs = num[::-1] * w0 ** np.arange(m + 1)           # ascending, scaled
    as_ = den[::-1] * w0 ** np.arange(nd + 1)
    lead0 = as_[-1]
    bs, as_ = bs / lead0, as_ / lead0
    sp = 1j * w / w0
    sq = np.sqrt(wt)
    norm = np.sqrt(np.sum(wt * np.abs(H) ** 2))

    def model(p):
        b, a, t = p[:m + 1], p[m + 1:m + 1 + nd], p[-1]
        N = np.polyval(b[::-1], sp)
        D = np.polyval(np.concatenate([a, [1.0]])[::-1], sp)
        return N / D * np.exp(-sp * t)

    def resid(p):
        r = sq * (model(p) - H) / norm
        return np.concatenate([r.real, r.imag])

    p0 = np.concatenate([bs, as_[:-1], [tau * w0]])
    cost0 = float(np.sum(resid(p0) ** 2))
    try:
        sol = optimize.least_squares(resid, p0, method="lm", xtol=1e-12, ftol=1e-12)
    except Exception:  # pragma: no cover - numerical failure keeps the start
        return tf, tau
    p = sol.x
    a_new = np.concatenate([p[m + 1:m + 1 + nd], [1.0]])
    if (2 * sol.cost >= cost0 or p[-1] < 0
            or (nd > 0 and np.any(np.roots(a_new[::-1]).real >= 0))):
        return tf, tau
    b_s = p[:m + 1] / w0 ** np.arange(m + 1)
    a_s = a_new / w0 ** np.arange(nd + 1)
    lead = a_s[-1]
    num_new = np.trim_zeros(b_s[::-1] / lead, "f")
    return control.tf(num_new if num_new.size else [0.0], a_s[::-1] / lead), float(p[-1] / w0)


# ---------------------------------------------------------------------------
# Delay from phase
# ---------------------------------------------------------------------------
def _phase_on(frf_or_model, fmin: float, fmax: float, n: int = 2048):
    if isinstance(frf_or_model, FrequencyResponse):
        frf = _siso(frf_or_model)
        ph = np.unwrap(np.angle(frf.H))
        sel = _band_mask(frf.freq_hz, fmin, fmax)
        return frf.freq_hz[sel], ph[sel], frf.coherence[sel]
    f = np.linspace(fmin, fmax, n)
    return f, np.unwrap(np.angle(_evaluate(frf_or_model, f))), np.ones(n)


def equivalent_delay(frf_or_tf, fmin: float, fmax: float, weighted: bool = True) -> float:
    """Delay equivalent to the phase slope over a band, s.

    Least-squares straight line ``φ(ω) ≈ φ0 − τ ω`` through the unwrapped
    phase (rad) against angular frequency over ``fmin ≤ f ≤ fmax``;
    returns τ. Exact for a pure delay; ``1/a`` for a first-order lag
    ``a/(s+a)`` in a band well below ``a``. (The intercept is free, so a
    constant phase offset does not count as delay.)

    Parameters
    ----------
    frf_or_tf : FrequencyResponse, control.TransferFunction, DelayModel or callable
        Measured response (single output) or model; a model is evaluated on
        2048 points across the band.
    fmin, fmax : float
        Band, Hz, ``0 <= fmin < fmax``.
    weighted : bool
        Weight a measured response's frequencies by their coherence.

    Returns
    -------
    float
        Equivalent delay, s (positive for a lag).
    """
    if not (0 <= fmin < fmax):
        raise InputError(f"band {fmin}..{fmax} Hz; need 0 <= fmin < fmax")
    f, ph, coh = _phase_on(frf_or_tf, fmin, fmax)
    if f.size < 2:
        raise InputError(f"fewer than 2 frequencies in {fmin}..{fmax} Hz")
    wt = coh if weighted else np.ones(f.size)
    if not np.any(wt > 0):
        wt = np.ones(f.size)
    w = 2 * np.pi * f
    A = np.column_stack([np.ones(f.size), w]) * np.sqrt(wt)[:, None]
    coef = np.linalg.lstsq(A, ph * np.sqrt(wt), rcond=None)[0]
    return float(-coef[1])


def best_fit(frf: FrequencyResponse, orders, fmin: float, fmax: float, good_pct: float,
             skip_failures: bool = False):
    """Fit the orders in turn; the first clean fit under ``good_pct`` %, else the best one.

    A fit that warns (ill-conditioned) is kept only while nothing better has
    been found.

    Parameters
    ----------
    frf : FrequencyResponse
    orders : sequence of (int, int)
        ``(numerator, denominator)`` orders, in the order to try.
    fmin, fmax : float
        The fit band, Hz.
    good_pct : float
        A clean fit with a relative error under this (%) ends the search.
    skip_failures : bool
        Pass over an order whose fit raises (else the exception propagates).

    Returns
    -------
    (control.TransferFunction, float)
        The model and its fit error, %.
    """
    best = None
    for nn, nd in orders:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                tf = fit_transfer_function(frf, nn, nd, fmin=fmin, fmax=fmax)
            except Exception:  # noqa: BLE001 - with skip_failures a fit that fails is not chosen
                if not skip_failures:
                    raise
                continue
        err = fit_error_pct(frf, tf, fmin, fmax)
        if best is None or (err < best[1] and not caught):
            best = (tf, err)
        if err < good_pct and not caught:
            break
    return best


def coherence_weighted_delay(frf: FrequencyResponse, fmin: float = 0.5,
                             fmax: float = 5.0) -> float:
    """Mean phase delay over ``fmin … fmax`` Hz, weighted by coherence, s.

    Parameters
    ----------
    frf : FrequencyResponse
    fmin, fmax : float
        The band, Hz.
    """
    band = frf.band(fmin, fmax)
    return float(np.average([phase_delay(frf, f) for f in band.freq_hz],
                            weights=band.coherence))


def phase_delay(frf_or_tf, f_hz: float) -> float:
    """Phase delay ``−φ(f)/(2πf)`` at one frequency, s.

    The phase is unwrapped continuously up from low frequency (for a model,
    from ``f/1000``), with its low-frequency value in (−π, π]. This is the
    "lag at 1 Hz / at 10 Hz" figure quoted for actuators.

    Parameters
    ----------
    frf_or_tf : FrequencyResponse, control.TransferFunction, DelayModel or callable
        Response (interpolated linearly in unwrapped phase) or model.
    f_hz : float
        Frequency, Hz (> 0).

    Returns
    -------
    float
        Phase delay, s.
    """
    if not f_hz > 0:
        raise InputError(f"f_hz={f_hz}; must be > 0")
    if isinstance(frf_or_tf, FrequencyResponse):
        frf = _siso(frf_or_tf)
        ph = np.radians(frf.phase_deg)
        if not frf.freq_hz[0] <= f_hz <= frf.freq_hz[-1]:
            raise InputError(f"f_hz={f_hz} outside the response's {frf.freq_hz[0]}.."
                             f"{frf.freq_hz[-1]} Hz")
        phi = float(np.interp(f_hz, frf.freq_hz, ph))
    else:
        f = np.linspace(f_hz / 1000, f_hz, 4001)
        ph = np.unwrap(np.angle(_evaluate(frf_or_tf, f)))
        ph = ph - 2 * np.pi * np.round((ph[0] - np.angle(np.exp(1j * ph[0]))) / (2 * np.pi))
        phi = float(ph[-1])
    return -phi / (2 * np.pi * f_hz)


# ---------------------------------------------------------------------------
# Excitation and the one-call identification
# ---------------------------------------------------------------------------
def band_limited_noise(n: int, dt: float, f_hi: float, rms: float = 1.0,
                       f_lo: float = 0.0, seed: int | None = 0) -> np.ndarray:
    """Gaussian noise with a flat spectrum between ``f_lo`` and ``f_hi``.

    Built in the frequency domain (random phases, unit magnitude in the band,
    zero outside) so the band edges are sharp; scaled to the requested RMS.

    Parameters
    ----------
    n : int
        Number of samples.
    dt : float
        Sample interval, s.
    f_hi : float
        Upper band edge, Hz (≤ Nyquist).
    rms : float
        RMS of the result, in the unit of the excitation.
    f_lo : float
        Lower band edge, Hz.
    seed : int or None
        Seed of :func:`numpy.random.default_rng`.

    Returns
    -------
    ndarray, shape (n,)
    """
    if n < 2 or not dt > 0 or not 0 <= f_lo < f_hi:
        raise InputError(f"n={n}, dt={dt} s, band {f_lo}..{f_hi} Hz; need n >= 2, dt > 0, "
                         "0 <= f_lo < f_hi")
    rng = np.random.default_rng(seed)
    f = np.fft.rfftfreq(n, dt)
    spec = np.zeros(f.size, dtype=complex)
    sel = (f >= f_lo) & (f <= f_hi) & (f > 0)
    spec[sel] = np.exp(2j * np.pi * rng.random(int(sel.sum())))
    x = np.fft.irfft(spec, n)
    s = np.sqrt(np.mean(x ** 2))
    if s == 0:
        raise InputError(f"no frequency of the {n}-sample record lies in {f_lo}..{f_hi} Hz")
    return x * (rms / s)


def identify(excite: np.ndarray, run: Callable[[np.ndarray], np.ndarray], dt: float,
             n_num: int = 0, n_den: int = 2, delay: bool = False,
             fmin: float | None = None, fmax: float | None = None,
             nperseg: int | None = None, discard: int = 0,
             weight="coherence") -> IdentificationResult:
    """Run an excitation through a system and identify it.

    Parameters
    ----------
    excite : array_like, shape (n,)
        Input history (e.g. from :func:`band_limited_noise`), input units.
    run : callable
        ``run(u) -> y``: returns the response history (same length) of the
        system under test, e.g. a virtual actuator stepped at ``dt``.
    dt : float
        Sample interval, s.
    n_num, n_den : int
        Model degrees (with ``delay=True``, ``n_den`` is the pole count of the
        rational part and ``n_num`` its numerator degree).
    delay : bool
        Fit ``G(s)·e^{−sτ}`` (:func:`fit_delay_model`) instead of a rational
        model.
    fmin, fmax : float, optional
        Band used for the fit and the equivalent delay, Hz (default: from the
        first non-zero frequency to the highest frequency whose coherence is
        above 0.5).
    nperseg : int, optional
        Welch segment length, samples (see :func:`h1_frf`).
    discard : int
        Initial samples dropped from both histories (start-up transient).
    weight : str or array_like
        As in :func:`fit_transfer_function`.

    Returns
    -------
    IdentificationResult
    """
    u = np.asarray(excite, dtype=float).ravel()
    y = np.asarray(run(u.copy()), dtype=float).ravel()
    if y.size != u.size:
        raise InputError(f"run(u) returned {y.size} samples for {u.size} inputs")
    u, y = u[discard:], y[discard:]
    frf = h1_frf(u, y, dt, nperseg=nperseg)
    f = frf.freq_hz
    if fmin is None:
        fmin = float(f[1])
    if fmax is None:
        good = f[(frf.coherence > 0.5) & (f >= fmin)]
        fmax = float(good.max()) if good.size else float(f[-1])
    if delay:
        model = fit_delay_model(frf, n_den, fmin, fmax, weight=weight, n_num=n_num)
    else:
        model = fit_transfer_function(frf, n_num, n_den, fmin, fmax, weight=weight)
    return IdentificationResult(
        u=u, y=y, dt=dt, frf=frf, model=model,
        equivalent_delay_s=equivalent_delay(frf, fmin, fmax),
        fit_error_pct=fit_error_pct(frf, model, fmin, fmax, weight=weight))


# ---------------------------------------------------------------------------
# Plot
# ---------------------------------------------------------------------------
def bode_plot(frf: FrequencyResponse | None, model=None, path: str | Path | None = None,
              title: str | None = None, labels: Sequence[str] | None = None,
              fmin: float | None = None, fmax: float | None = None) -> Path:
    """Write a Bode plot (magnitude, phase, coherence) as a PNG.

    Uses matplotlib's Agg canvas directly (no display, no pyplot state).

    Parameters
    ----------
    frf : FrequencyResponse or None
        Measured response (every output is drawn); ``None`` to plot models only
        (then ``fmin`` and ``fmax`` are required).
    model : model or sequence of models, optional
        ``control.TransferFunction``, :class:`DelayModel` or callable of s,
        drawn as lines over the response's frequencies.
    path : str or Path
        PNG file to write.
    title : str, optional
        Figure title.
    labels : sequence of str, optional
        Legend labels of the models.
    fmin, fmax : float, optional
        Frequency range drawn, Hz.

    Returns
    -------
    Path
        The file written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if path is None:
        raise InputError("bode_plot needs path= (the PNG file to write)")
    path = Path(path)
    models = [] if model is None else (list(model) if isinstance(model, (list, tuple))
                                       else [model])
    if frf is not None:
        shown = frf.band(fmin, fmax)
        shown = shown.band(shown.freq_hz[shown.freq_hz > 0].min() if np.any(shown.freq_hz > 0)
                           else None, None)
        f_line = shown.freq_hz
    else:
        if fmin is None or fmax is None or not 0 < fmin < fmax:
            raise InputError("bode_plot without a response needs 0 < fmin < fmax (Hz)")
        shown = None
        f_line = np.geomspace(fmin, fmax, 1000)
    n_rows = 3 if shown is not None else 2
    fig = Figure(figsize=(7, 2.6 * n_rows), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_rows, 1, sharex=True)
    ax_m, ax_p = axes[0], axes[1]
    if shown is not None:
        H = shown.H.reshape(shown.freq_hz.size, -1)
        ph = shown.phase_deg.reshape(shown.freq_hz.size, -1)
        coh = shown.coherence.reshape(shown.freq_hz.size, -1)
        for k in range(H.shape[1]):
            lab = "H1 estimate" if H.shape[1] == 1 else f"H1 output {k}"
            ax_m.loglog(shown.freq_hz, np.abs(H[:, k]), ".", ms=2.5, label=lab)
            ax_p.semilogx(shown.freq_hz, ph[:, k], ".", ms=2.5)
            axes[2].semilogx(shown.freq_hz, coh[:, k], "-", lw=1)
        axes[2].set_ylim(0, 1.05)
        axes[2].set_ylabel("coherence")
    for i, m in enumerate(models):
        Hm = _evaluate(m, f_line)
        lab = labels[i] if labels is not None and i < len(labels) else f"model {i}"
        ax_m.loglog(f_line, np.abs(Hm), "-", lw=1.4, label=lab)
        phm = np.degrees(np.unwrap(np.angle(Hm)))
        phm -= 360 * np.round((phm[0] - np.degrees(np.angle(Hm[0]))) / 360)
        ax_p.semilogx(f_line, phm, "-", lw=1.4)
    ax_m.set_ylabel("|H|")
    ax_p.set_ylabel("phase (deg)")
    axes[-1].set_xlabel("frequency (Hz)")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    if shown is not None or models:
        ax_m.legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
    return path


def bode_grid(pairs: Mapping[str, FrequencyResponse], path: str | Path, model=None,
              model_pair: str | None = None, title: str | None = None,
              fmin: float | None = None, fmax: float | None = None) -> Path:
    """Write a Bode grid of every input–output pair (magnitude, phase, coherence) as a PNG.

    One cell per pair — rows the outputs, columns the inputs of names
    ``"INPUT->OUTPUT"`` (a name without ``->`` gets a column of its own) —
    each cell its magnitude, phase and coherence stacked, the fitted
    ``model`` over the pair ``model_pair``. Matplotlib's Agg canvas (no
    display).

    Parameters
    ----------
    pairs : mapping
        ``{"INPUT->OUTPUT": FrequencyResponse}`` (SISO each).
    path : str or Path
        PNG file to write.
    model : model, optional
        Drawn over ``model_pair`` (``control.TransferFunction``, :class:`DelayModel`, callable).
    model_pair : str, optional
        The pair the model was fitted to (default: the first).
    title : str, optional
    fmin, fmax : float, optional
        Frequency range drawn, Hz.

    Returns
    -------
    Path
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not pairs:
        raise InputError("bode_grid needs at least one input-output pair")
    path = Path(path)
    names = list(pairs)
    split = [n.split("->", 1) if "->" in n else [n, n] for n in names]
    inputs = list(dict.fromkeys(s[0] for s in split))
    outputs = list(dict.fromkeys(s[1] for s in split))
    fig = Figure(figsize=(4.4 * len(inputs), 5.4 * len(outputs)), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(len(outputs), len(inputs))
    model_pair = names[0] if model_pair is None else model_pair
    for name, (u, y) in zip(names, split):
        frf = _siso(pairs[name]).band(fmin, fmax)
        frf = frf.band(frf.freq_hz[frf.freq_hz > 0].min() if np.any(frf.freq_hz > 0) else None,
                       None)
        cell = grid[outputs.index(y), inputs.index(u)].subgridspec(3, 1, height_ratios=(3, 3, 2))
        ax_m = fig.add_subplot(cell[0])
        ax_p = fig.add_subplot(cell[1], sharex=ax_m)
        ax_c = fig.add_subplot(cell[2], sharex=ax_m)
        f = frf.freq_hz
        ax_m.loglog(f, np.abs(frf.H), ".", ms=2.0, label="H1 estimate")
        ax_p.semilogx(f, frf.phase_deg, ".", ms=2.0)
        ax_c.semilogx(f, frf.coherence, "-", lw=1)
        if model is not None and name == model_pair and f.size:
            Hm = _evaluate(model, f)
            ax_m.loglog(f, np.abs(Hm), "-", lw=1.3, label="fitted model")
            phm = np.degrees(np.unwrap(np.angle(Hm)))
            ax_p.semilogx(f, phm - 360 * np.round((phm[0] - frf.phase_deg[0]) / 360), "-", lw=1.3)
            ax_m.legend(loc="best", fontsize=7)
        ax_m.set_title(name, fontsize=9)
        ax_m.set_ylabel("|H|", fontsize=8)
        ax_p.set_ylabel("phase (deg)", fontsize=8)
        ax_c.set_ylabel("coherence", fontsize=8)
        ax_c.set_ylim(0, 1.05)
        ax_c.set_xlabel("frequency (Hz)", fontsize=8)
        for ax in (ax_m, ax_p, ax_c):
            ax.grid(True, which="both", alpha=0.3)
            ax.tick_params(labelsize=7)
        for ax in (ax_m, ax_p):
            ax.tick_params(labelbottom=False)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=100)
    return path
