"""MIMO model-based actuator control: inverse feed-forward + LQG feedback (Phillips & Spencer 2013).

Several actuators on one specimen are coupled through it: a force of one
actuator moves the others' pistons (the off-diagonals of ``G_df`` in the
seed's ``G_du(s) = [I + (G_s + A s G_a) G_df]⁻¹ G_s G_a G_df``). This module
generalises :class:`vlab.controllers.model_based.ModelBased` to that case.

Model. The command → measured-displacement response ``G_du(jω)`` identified on
the set-up (an ``ny × ny`` FRF) is fitted by a *matrix all-pole* model,
the left matrix fraction with a constant numerator::

    G(s) = (C_0 + C_1 s + … + C_n sⁿ)⁻¹,          C_k real ny × ny

by linear least squares on ``Σ_k C_k (jω)^k Ĝ(jω) ≈ I`` (each row of the
``C_k`` separately, frequencies scaled for conditioning, weights from the
coherence). The model's poles are the eigenvalues of its block-companion
realisation; an unstable fit is refused and the next lower order tried.

Feed-forward. The model's inverse, ``u_ff = Σ_k C_k r⁽ᵏ⁾``, from the target
vector ``r`` and its derivatives by backward differences (the last ``n + 2``
targets, evaluated half a step back, at the centre of the zero-order hold),
exactly as the SISO compensator: the off-diagonals of ``C_k`` are what
removes the coupling.

Feedback. An LQG regulator on the tracking error, designed with ``dlqr`` and
``dlqe`` on the zero-order-hold model augmented with the integral of each
channel's tracking error: the model runs in parallel on ``u_ff`` (nominal
trajectory), a steady-state Kalman filter (current-estimator form) estimates
the deviation from the measurements, and ``u_fb = −K [δx̂; q]``.

Without the coupling (:class:`DiagonalModelBased`, ``coupled=False``) each
channel's model is fitted to the diagonal element ``Ĝ_ii`` alone: the
feed-forward and the LQG are then three independent SISO designs, and the
coupling through the specimen acts as an unmodelled disturbance.

Sampling convention: the FRF from the sequences ``u[k]`` (held over step
``k``) and ``y[k]`` (measured at the end of step ``k``) equals the continuous
response times ``e^{+jωΔt/2}`` (the hold lags half a step, the indexing
advances one); :meth:`MimoModelBased.design` removes that factor before the
fit.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
from scipy import linalg

from vlab.controllers.polynomial import lagrange_weights
from vlab.errors import InputError
from vlab.jit import matvec, njit

__all__ = ["fit_matrix_all_pole", "MatrixAllPoleModel", "MimoModelBased", "DiagonalModelBased",
           "mimo_model_based_step"]


class MatrixAllPoleModel:
    """``G(s) = (Σ_k C_k s^k)⁻¹`` with real ``ny × ny`` coefficient matrices.

    Parameters
    ----------
    coefficients : ndarray, shape (n + 1, ny, ny)
        ``C_0 … C_n`` in SI units (sᵏ per channel unit); ``C_n`` invertible.
    """

    def __init__(self, coefficients: np.ndarray) -> None:
        c = np.asarray(coefficients, float)
        if c.ndim != 3 or c.shape[1] != c.shape[2] or c.shape[0] < 2:
            raise InputError(f"matrix all-pole model: coefficients must have shape (n+1, ny, ny) "
                             f"with n >= 1, found {c.shape}")
        self.coefficients = c
        self.order = c.shape[0] - 1
        self.n_channels = c.shape[1]

    def state_space(self):
        """Block-companion realisation ``ẋ = A x + B u``, ``y = C x`` with ``x = [y, ẏ, …]``.

        Returns
        -------
        A, B, C : ndarray
            ``A`` (n·ny × n·ny), ``B`` (n·ny × ny), ``C`` (ny × n·ny).
        """
        n, m = self.order, self.n_channels
        cn_inv = np.linalg.inv(self.coefficients[n])
        a = np.zeros((n * m, n * m))
        for k in range(n - 1):
            a[k * m:(k + 1) * m, (k + 1) * m:(k + 2) * m] = np.eye(m)
        for k in range(n):
            a[(n - 1) * m:, k * m:(k + 1) * m] = -cn_inv @ self.coefficients[k]
        b = np.zeros((n * m, m))
        b[(n - 1) * m:, :] = cn_inv
        c = np.zeros((m, n * m))
        c[:, :m] = np.eye(m)
        return a, b, c

    def poles(self) -> np.ndarray:
        """Poles of the model, rad/s."""
        return np.linalg.eigvals(self.state_space()[0])

    def frequency_response(self, freq_hz: np.ndarray) -> np.ndarray:
        """``G(j2πf)``, shape (nf, ny, ny)."""
        s = 2j * np.pi * np.asarray(freq_hz, float)
        out = np.empty((s.size, self.n_channels, self.n_channels), complex)
        for i, si in enumerate(s):
            poly = sum(self.coefficients[k] * si ** k for k in range(self.order + 1))
            out[i] = np.linalg.inv(poly)
        return out

    @property
    def static_gain(self) -> np.ndarray:
        """``G(0) = C_0⁻¹``."""
        return np.linalg.inv(self.coefficients[0])


def _fit_rows(s_hat: np.ndarray, h: np.ndarray, wt: np.ndarray, order: int) -> np.ndarray:
    """Least squares of ``Σ_k ĉ_k s_hatᵏ H ≈ I`` for every row; returns ĉ (order+1, ny, ny)."""
    nf, ny, _ = h.shape
    sq = np.sqrt(wt)
    blocks = [((s_hat ** k)[:, None, None] * np.transpose(h, (0, 2, 1))) for k in range(order + 1)]
    amat = np.concatenate(blocks, axis=2) * sq[:, None, None]     # (nf, ny, ny(order+1))
    amat = amat.reshape(nf * ny, ny * (order + 1))
    a_ri = np.vstack([amat.real, amat.imag])
    coef = np.zeros((order + 1, ny, ny))
    for r in range(ny):
        rhs = np.zeros((nf, ny), complex)
        rhs[:, r] = 1.0
        rhs = (rhs * sq[:, None]).reshape(-1)
        b_ri = np.concatenate([rhs.real, rhs.imag])
        theta, *_ = np.linalg.lstsq(a_ri, b_ri, rcond=None)
        coef[:, r, :] = theta.reshape(order + 1, ny)
    return coef


def fit_matrix_all_pole(freq_hz: np.ndarray, frf: np.ndarray, order: int, fmin: float,
                        fmax: float, coherence: np.ndarray | None = None,
                        coupled: bool = True) -> MatrixAllPoleModel:
    """Fit ``(Σ_k C_k sᵏ)⁻¹`` to a measured square MIMO frequency response.

    Parameters
    ----------
    freq_hz : ndarray, shape (nf,)
        Frequencies, Hz.
    frf : ndarray, shape (nf, ny, ny)
        Measured response (output, input).
    order : int
        Number of poles per channel ``n`` (≥ 1).
    fmin, fmax : float
        Band fitted, Hz.
    coherence : ndarray, shape (nf, ny), optional
        Weights: the mean coherence of the outputs at each frequency.
    coupled : bool
        Fit the full matrices (True) or each diagonal element alone, giving
        diagonal ``C_k`` (False).

    Returns
    -------
    MatrixAllPoleModel

    Raises
    ------
    InputError
        For a band without enough frequencies, or when no order from
        ``order`` down to 1 gives a stable model with invertible ``C_n``.
    """
    f = np.asarray(freq_hz, float)
    h = np.asarray(frf, complex)
    if h.ndim != 3 or h.shape[1] != h.shape[2] or h.shape[0] != f.size:
        raise InputError(f"frf must have shape (nf, ny, ny) with nf = {f.size}, found {h.shape}")
    sel = (f >= fmin) & (f <= fmax) & (f > 0)
    if sel.sum() < 2 * (order + 1):
        raise InputError(f"fit_matrix_all_pole: {int(sel.sum())} frequencies in {fmin}..{fmax} Hz "
                         f"for order {order}; widen the band")
    f, h = f[sel], h[sel]
    wt = np.ones(f.size) if coherence is None else np.clip(np.mean(np.asarray(coherence)[sel], axis=1), 0, 1)
    w_top = 2.0 * math.pi * f.max()
    s_hat = 2j * math.pi * f / w_top
    ny = h.shape[1]
    last = None
    for n in range(int(order), 0, -1):
        if coupled:
            chat = _fit_rows(s_hat, h, wt, n)
        else:
            chat = np.zeros((n + 1, ny, ny))
            for i in range(ny):
                chat[:, i, i] = _fit_rows(s_hat, h[:, i:i + 1, i:i + 1], wt, n)[:, 0, 0]
        coef = chat / (w_top ** np.arange(n + 1))[:, None, None]
        try:
            model = MatrixAllPoleModel(coef)
            poles = model.poles()
        except np.linalg.LinAlgError:
            last = "singular leading coefficient"
            continue
        if np.all(poles.real < 0):
            return model
        last = f"unstable poles {np.round(poles[poles.real >= 0], 2)} rad/s"
    raise InputError(f"fit_matrix_all_pole: no stable model of order {order} or lower ({last}); "
                     "change the band or the order")


def _as_balanced(a: np.ndarray, b: np.ndarray, c: np.ndarray):
    scale = linalg.matrix_balance(a, permute=False, separate=True)[1][0]
    t, ti = np.diag(scale), np.diag(1.0 / scale)
    return ti @ a @ t, ti @ b, c @ t



@njit
def _step(hist, target, measured, out, ffw, uff, ad, bd, cd, gain_m, gain_k, dx, q, xref, prev,
          ym, innov, tmp, tmp2, aug, ufb, dt, feedback) -> None:
    """One step of :class:`MimoModelBased` on its arrays (the feed-forward, then the LQG)."""
    for k in range(hist.shape[0] - 1, 0, -1):
        hist[k] = hist[k - 1]
    hist[0] = target
    matvec(ffw, hist.reshape(-1), uff)
    out[:] = uff
    if feedback:
        matvec(cd, xref, ym)
        matvec(cd, dx, innov)
        for i in range(ym.shape[0]):
            innov[i] = measured[i] - (ym[i] + innov[i])
        matvec(gain_m, innov, tmp)
        nx = dx.shape[0]
        for i in range(nx):
            dx[i] += tmp[i]
        for i in range(q.shape[0]):
            q[i] += dt * (prev[i] - measured[i])
        aug[:nx] = dx
        aug[nx:] = q
        matvec(gain_k, aug, ufb)
        for i in range(ufb.shape[0]):
            ufb[i] = -ufb[i]
            out[i] += ufb[i]
        matvec(ad, dx, tmp)
        matvec(bd, ufb, tmp2)
        for i in range(nx):
            dx[i] = tmp[i] + tmp2[i]
    matvec(ad, xref, tmp)
    matvec(bd, uff, tmp2)
    for i in range(xref.shape[0]):
        xref[i] = tmp[i] + tmp2[i]
    prev[:] = target


@njit
def mimo_model_based_step(controller, target, measured, out) -> None:
    """:meth:`MimoModelBased.step` as a kernel: prime on the first target, then one step.

    Parameters
    ----------
    controller : tuple
        :attr:`MimoModelBased.kernel`.
    target : ndarray
        Targets due at the end of this step, m.
    measured : ndarray
        Measurements at the end of the previous step, m.
    out : ndarray
        Filled with the commands, m.
    """
    (hist, ffw, uff, ad, bd, cd, gain_m, gain_k, dx, q, xref, prev, ym, innov, tmp, tmp2, aug,
     ufb, xref_unit, started, dt, feedback) = controller
    if not started[0]:
        for k in range(hist.shape[0]):
            hist[k] = target
        matvec(xref_unit, target, xref)
        prev[:] = target
        started[0] = True
    _step(hist, target, measured, out, ffw, uff, ad, bd, cd, gain_m, gain_k, dx, q, xref, prev,
          ym, innov, tmp, tmp2, aug, ufb, dt, feedback)


class MimoModelBased:
    """Inverse-model feed-forward + LQG feedback for coupled actuators (Phillips & Spencer 2013).

    Designed by :meth:`design` from an identified FRF, stepped by :meth:`step`
    with vectors (one entry per actuator).

    Parameters
    ----------
    ff_order : int
        Poles per channel of the identified model (3: velocity, acceleration
        and jerk feed-forward).
    fit_hz : float
        Upper end of the fitted band, Hz.
    fmin_hz : float
        Lower end of the fitted band, Hz.
    feedback : bool
        Add the LQG feedback (False: feed-forward only).
    q_error : float
        Weight on the squared output deviations, relative to ``r_input``.
    q_integral : float
        Weight on the squared integrals of the tracking errors, 1/s².
    r_input : float
        Weight on the squared feedback commands.
    process_noise : float
        Standard deviation of the input disturbance assumed by the Kalman
        filter, m (model error seen as a command error).
    sensor_noise : float
        Standard deviation of the LVDT noise, m.
    coupled : bool
        Identify and compensate the coupling through the specimen (False:
        independent SISO designs on the diagonal, see :class:`DiagonalModelBased`).
    channels : tuple of str, optional
        The channels it drives (the MIMO protocol of :mod:`vlab.controllers.mimo`);
        default: those of the plant model given to :meth:`reset`.
    """

    name = "mimo-model-based"
    summary = ("MIMO inverse-model feed-forward + LQG on the identified coupled servo-hydraulic "
               "model (Phillips & Spencer 2013)")

    def __init__(self, ff_order: int = 3, fit_hz: float = 25.0, fmin_hz: float = 0.5,
                 feedback: bool = True, q_error: float = 3.0, q_integral: float = 3.0e3,
                 r_input: float = 1.0, process_noise: float = 3.0e-5,
                 sensor_noise: float = 2.0e-5, coupled: bool | None = None,
                 channels: tuple | None = None) -> None:
        if isinstance(ff_order, bool) or not isinstance(ff_order, (int, np.integer)) \
                or not 1 <= ff_order <= 5:
            raise InputError(f"{self.name}: ff_order {ff_order!r} must be an integer 1..5")
        for label, v in (("fit_hz", fit_hz), ("fmin_hz", fmin_hz), ("r_input", r_input),
                         ("process_noise", process_noise), ("sensor_noise", sensor_noise)):
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{self.name}: {label} {v!r} must be a finite number > 0")
        for label, v in (("q_error", q_error), ("q_integral", q_integral)):
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"{self.name}: {label} {v!r} must be a finite number >= 0")
        self.ff_order = int(ff_order)
        self.fit_hz = float(fit_hz)
        self.fmin_hz = float(fmin_hz)
        self.feedback = bool(feedback)
        self.q_error = float(q_error)
        self.q_integral = float(q_integral)
        self.r_input = float(r_input)
        self.process_noise = float(process_noise)
        self.sensor_noise = float(sensor_noise)
        if coupled is not None:
            self.coupled = bool(coupled)
        self.model: MatrixAllPoleModel | None = None
        self.dt = None
        self.channels = tuple(channels) if channels is not None else None

    coupled = True

    # ------------------------------------------------------------------ design
    def design(self, freq_hz: np.ndarray, frf: np.ndarray, dt: float,
               coherence: np.ndarray | None = None) -> None:
        """Identify the model from a measured FRF and design feed-forward, LQR and Kalman filter.

        Parameters
        ----------
        freq_hz : ndarray, shape (nf,)
            Frequencies, Hz.
        frf : ndarray, shape (nf, ny, ny)
            Command → measured displacement, from the sampled sequences (see
            the module's sampling convention).
        dt : float
            Loop step, s.
        coherence : ndarray, shape (nf, ny), optional
            Multiple coherence of each output (fit weights).
        """
        if not dt > 0:
            raise InputError(f"{self.name}: dt={dt!r} s must be > 0")
        if self.fit_hz >= 0.5 / dt:
            raise InputError(f"{self.name}: fit_hz {self.fit_hz:g} Hz must be below the Nyquist "
                             f"frequency {0.5 / dt:g} Hz")
        self.dt = float(dt)
        f = np.asarray(freq_hz, float)
        h_c = np.asarray(frf, complex) * np.exp(-1j * np.pi * f * dt)[:, None, None]
        model = fit_matrix_all_pole(f, h_c, self.ff_order, self.fmin_hz, self.fit_hz,
                                    coherence, coupled=self.coupled)
        self.model = model
        sel = (f >= self.fmin_hz) & (f <= self.fit_hz) & (f > 0)
        g = model.frequency_response(f[sel])
        err = np.linalg.norm(g - h_c[sel], axis=(1, 2)) / np.maximum(np.linalg.norm(h_c[sel], axis=(1, 2)), 1e-12)
        self.fit_error_pct = float(100.0 * np.sqrt(np.mean(err ** 2)))
        n, m = model.order, model.n_channels
        coef = model.coefficients
        # feed-forward: Σ_j W_j r_{k−j}
        w = np.zeros((n + 2, m, m))
        for k in range(n + 1):
            lw = lagrange_weights(n + 1, -0.5, k) / dt ** k
            for j in range(n + 2):
                w[j] += coef[k] * lw[j]
        self._ffw = np.ascontiguousarray(np.transpose(w, (1, 0, 2)).reshape(m, (n + 2) * m))
        self._hist = np.zeros((n + 2, m))
        # model, balanced, ZOH
        a, b, c = _as_balanced(*model.state_space())
        sysd = ct.c2d(ct.ss(a, b, c, np.zeros((m, m))), dt, method="zoh")
        ad, bd, cd = np.asarray(sysd.A), np.asarray(sysd.B), np.asarray(sysd.C)
        nx = ad.shape[0]
        self._ad, self._bd, self._cd = ad, bd, cd
        # LQR on [δx; q], q(k+1) = q(k) − Δt·C δx(k+1)
        aa = np.zeros((nx + m, nx + m))
        aa[:nx, :nx] = ad
        aa[nx:, :nx] = -dt * cd @ ad
        aa[nx:, nx:] = np.eye(m)
        ba = np.vstack([bd, -dt * cd @ bd])
        qa = np.zeros((nx + m, nx + m))
        qa[:nx, :nx] = self.q_error * cd.T @ cd
        qa[nx:, nx:] = self.q_integral * np.eye(m)
        k_gain, _, _ = ct.dlqr(aa, ba, qa, self.r_input * np.eye(m))
        self._K = np.ascontiguousarray(k_gain)
        qn = self.process_noise ** 2 * (bd @ bd.T)
        _, p_cov, _ = ct.dlqe(ad, np.eye(nx), cd, 0.5 * (qn + qn.T),
                              self.sensor_noise ** 2 * np.eye(m))
        self._M = np.ascontiguousarray(
            p_cov @ cd.T @ np.linalg.inv(cd @ p_cov @ cd.T + self.sensor_noise ** 2 * np.eye(m)))
        self.closed_loop_poles = np.linalg.eigvals(aa - ba @ k_gain)
        self._xref_unit = np.ascontiguousarray(
            np.linalg.solve(np.eye(nx) - ad, bd @ coef[0]))              # per unit target vector
        self._nx, self._m = nx, m
        self._xref = np.zeros(nx)
        self._dx = np.zeros(nx)
        self._q = np.zeros(m)
        self._aug = np.zeros(nx + m)
        self._tmp = np.zeros(nx)
        self._tmp2 = np.zeros(nx)
        self._ym = np.zeros(m)
        self._innov = np.zeros(m)
        self._uff = np.zeros(m)
        self._ufb = np.zeros(m)
        self._prev = np.zeros(m)
        self._out = np.zeros(m)
        self._started = np.zeros(1, dtype=np.bool_)
        self._restart()

    def reset(self, plant=None) -> None:
        """Start a run: design on the plant's measured FRF, then prime at the first target.

        Parameters
        ----------
        plant : MimoPlantModel, optional
            The channels' measured frequency response (``plant.frf``) and loop
            step (the MIMO protocol); without it, the last design is kept.
        """
        if plant is not None:
            if plant.frf is None:
                raise InputError(f"{self.name}: needs the measured frequency response of the "
                                 f"channels (plant.frf)")
            if self.channels is None:
                self.channels = tuple(plant.channels)
            f, h, coh = plant.frf
            self.design(f, h, plant.dt, coh)
        self._restart()

    def _restart(self) -> None:
        if self.model is None:
            raise InputError(f"{self.name}: call design() with an identified FRF first")
        self._started[0] = False
        self._dx[:] = 0.0
        self._q[:] = 0.0
        #: what :func:`mimo_model_based_step` takes (the design and settings of this run)
        self.kernel = (self._hist, self._ffw, self._uff, self._ad, self._bd, self._cd, self._M,
                       self._K, self._dx, self._q, self._xref, self._prev, self._ym, self._innov,
                       self._tmp, self._tmp2, self._aug, self._ufb, self._xref_unit, self._started,
                       float(self.dt), bool(self.feedback))

    # -------------------------------------------------------------------- loop
    def step(self, t: float, target: np.ndarray, measured: np.ndarray,
             out: np.ndarray | None = None) -> np.ndarray:
        """Commands for this step.

        Parameters
        ----------
        t : float
            Time of the step, s (unused).
        target : ndarray, shape (ny,)
            Targets due at the end of this step, m.
        measured : ndarray, shape (ny,)
            Measurements at the end of the previous step, m.
        out : ndarray, shape (ny,), optional
            Filled with the commands, m, and returned (default: an array the
            controller owns, overwritten at the next step).

        Returns
        -------
        ndarray
            ``out``.
        """
        if out is None:
            out = self._out
        mimo_model_based_step(self.kernel, target, measured, out)
        return out


class DiagonalModelBased(MimoModelBased):
    """The same controller designed without the coupling: one SISO model per actuator.

    Each channel's all-pole model is fitted to its own diagonal response; the
    feed-forward and the LQG act channel by channel. Compare with
    :class:`MimoModelBased` to see what handling the coupling gains.
    """

    name = "diagonal-model-based"
    summary = ("decentralised (SISO per actuator) inverse-model feed-forward + LQG; the coupling "
               "through the specimen is ignored")
    coupled = False
