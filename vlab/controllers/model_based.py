"""Model-based feed-forward + LQG feedback (Carrion & Spencer 2007; Phillips & Spencer 2013).

Feed-forward: the inverse of a low-order all-pole model of the loading system,
``G(s) = b0/(sⁿ + a_{n−1} sⁿ⁻¹ + … + a0)``, applied to the target:

    u_ff = (1/b0) (x_d⁽ⁿ⁾ + a_{n−1} x_d⁽ⁿ⁻¹⁾ + … + a0 x_d),

from the target and its derivatives (velocity, acceleration, jerk for n = 3).
Feedback: an LQG regulator (LQR state feedback on a Kalman-filter estimate)
acting on the tracking error, designed on the same model augmented with an
integrator of the tracking error. The model is identified at :meth:`reset`
from ``plant.tf`` (and the delay not in it) by a least-squares fit of its
inverse frequency response.

The helpers :func:`dc_group_delay` and :func:`channel_frequency_response` are
shared with the Smith predictor.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
from scipy import linalg

from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.polynomial import lagrange_weights
from vlab.errors import InputError

__all__ = ["ModelBased", "dc_group_delay", "channel_frequency_response", "fit_all_pole"]


def dc_group_delay(tf) -> float:
    """Low-frequency group delay of a stable LTI model, s.

    ``Σ_poles −Re(1/p) + Σ_zeros Re(1/z)``: a stable pole ``p`` lags by
    ``−Re(1/p)``, a right-half-plane zero (as in a Padé delay) lags and a
    left-half-plane zero leads.

    Parameters
    ----------
    tf : control.LTI
        Continuous model (TransferFunction or StateSpace) without poles at 0.

    Returns
    -------
    float
        The delay, s.
    """
    tau = 0.0
    for p in np.atleast_1d(tf.poles()):
        if abs(p) > 1e-12:
            tau -= float(np.real(1.0 / p))
    for z in np.atleast_1d(tf.zeros()):
        if abs(z) > 1e-12 and np.isfinite(z):
            tau += float(np.real(1.0 / z))
    return tau


def channel_frequency_response(plant: PlantModel, omega: np.ndarray) -> np.ndarray:
    """Frequency response of the channel, command → measurement, at ``omega`` (rad/s).

    ``plant.tf(jω)·e^{−jω τ_x}``, with ``τ_x = max(0, plant.delay_s − τ_tf)`` the
    part of the channel's equivalent delay that the model ``plant.tf`` (whose
    own low-frequency delay is ``τ_tf``) does not contain; a pure delay
    ``plant.delay_s`` when ``plant.tf`` is None.

    Parameters
    ----------
    plant : PlantModel
        The channel's model.
    omega : ndarray
        Angular frequencies, rad/s.

    Returns
    -------
    ndarray of complex
    """
    omega = np.asarray(omega, float)
    if plant.tf is None:
        return np.exp(-1j * omega * float(plant.delay_s))
    tf = plant.transfer_function()
    extra = max(0.0, float(plant.delay_s) - dc_group_delay(tf))
    resp = np.array([complex(np.squeeze(tf(1j * w))) for w in omega])
    return resp * np.exp(-1j * omega * extra)


def fit_all_pole(plant: PlantModel, order: int, fit_hz: float) -> np.ndarray:
    """Identify ``1/G(s) ≈ c0 + c1 s + … + cn sⁿ`` on ``(0, fit_hz]`` by least squares.

    ``c0 = 1/G(0)`` is kept exact (the static gain); ``c1 … cn`` minimise the
    misfit of the inverse frequency response weighted by ``|G|``. Right-half-plane
    roots of the fitted polynomial (an unstable model) are reflected into the
    left half plane, which keeps its magnitude.

    Parameters
    ----------
    plant : PlantModel
        The channel (``plant.tf`` and ``plant.delay_s``).
    order : int
        Number of poles ``n`` of the model, ≥ 1.
    fit_hz : float
        Upper end of the fitted band, Hz.

    Returns
    -------
    ndarray
        ``[c0, c1, …, cn]`` in SI units (sⁱ per channel unit), ``cn > 0``.
    """
    w_top = 2.0 * math.pi * fit_hz
    omega = np.linspace(w_top / 400.0, w_top, 400)
    h = channel_frequency_response(plant, omega)
    h0 = complex(channel_frequency_response(plant, np.array([0.0]))[0])
    if not (abs(h0) > 0 and abs(h0.imag) < 1e-9 * abs(h0)):
        raise InputError(f"model-based compensator: the channel's static gain {h0!r} must be "
                         "real and nonzero")
    c0 = 1.0 / h0.real
    if np.max(np.abs(h - h0)) <= 1e-9 * abs(h0):
        raise InputError(f"model-based compensator: the channel's response is its static gain "
                         f"{h0.real:g} up to fit_hz = {fit_hz:g} Hz (no lag, e.g. a pure delay of "
                         f"0 ms): there is no model to invert; use --compensator none")
    inv = 1.0 / h
    weight = np.abs(h)
    s_hat = 1j * omega / w_top
    cols = np.stack([s_hat ** i for i in range(1, order + 1)], axis=1) * weight[:, None]
    rhs = (inv - c0) * weight
    a_mat = np.vstack([cols.real, cols.imag])
    b_vec = np.concatenate([rhs.real, rhs.imag])
    c_hat, *_ = np.linalg.lstsq(a_mat, b_vec, rcond=None)
    coef = np.concatenate([[c0], c_hat / w_top ** np.arange(1, order + 1)])
    roots = np.roots(coef[::-1])
    if np.any(roots.real >= 0):
        roots = np.where(roots.real >= 0, -np.abs(roots.real) - 1e-9 + 1j * roots.imag, roots)
        coef = np.real(np.poly(roots))[::-1] * coef[-1]
        coef *= c0 / coef[0]
    if not coef[-1] > 0:
        raise InputError("model-based compensator: the identified model has a non-positive "
                         f"high-frequency gain (c{order} = {coef[-1]:g}); lower ff_order or fit_hz")
    return coef


def _as_lists(mat) -> list:
    return [[float(v) for v in row] for row in np.atleast_2d(mat)]


class ModelBased(Compensator):
    """Feed-forward inverse model plus LQG feedback on the tracking error (Phillips & Spencer 2013).

    At :meth:`reset` a model with ``ff_order`` poles and no zeros,
    ``G(s) = 1/(c0 + c1 s + … + cn sⁿ)``, is fitted to the channel's frequency
    response up to ``fit_hz`` (``plant.tf`` times the delay it lacks,
    :func:`channel_frequency_response`), the static gain kept exact. Then:

    * feed-forward ``u_ff = Σ cᵢ x_t⁽ⁱ⁾``, the model's inverse, with the target
      derivatives either from backward differences of the last ``n + 2``
      targets, evaluated half a step back (the centre of the zero-order hold
      that the command goes through), or, when ``deriv_filter_hz`` is given,
      from the proper filter ``P(s)·ω_fⁿ/(s + ω_f)ⁿ`` discretised with
      ``c2d`` (Tustin; less noise amplification, ≈ ``n/ω_f`` s of extra lag);
    * feedback ``u_fb = −K [δx̂; q]``: the model is run in parallel on ``u_ff``
      (the nominal state ``x_ref``); a steady-state Kalman filter (``dlqe``,
      current-estimator form) estimates the deviation ``δx = x − x_ref`` from
      ``y_m − C x_ref``; ``q`` integrates the tracking error ``x_t − x_m``; ``K``
      is the ``dlqr`` gain of the deviation model augmented with ``q``, for the
      cost ``Σ q_error δy² + q_integral q² + r_input u_fb²``.

    Parameters
    ----------
    ff_order : int, optional
        Number of poles of the identified model (3: velocity, acceleration and
        jerk feed-forward, as Phillips & Spencer).
    fit_hz : float, optional
        Upper end of the identification band, Hz.
    deriv_filter_hz : float or None, optional
        None: target derivatives by backward differences (exact for smooth
        targets, but noise in the target is amplified by ``~1/Δtⁿ``). A
        frequency, Hz: derivatives through an ``n``-th order critically damped
        low-pass at that frequency.
    feedback : bool, optional
        Add the LQG feedback (False: feed-forward only).
    q_error : float, optional
        Weight on the squared output deviation, relative to ``r_input``
        (dimensionless for a displacement channel).
    q_integral : float, optional
        Weight on the squared integral of the tracking error, 1/s².
    r_input : float, optional
        Weight on the squared feedback command.
    process_noise : float, optional
        Standard deviation of the input disturbance assumed by the Kalman
        filter, channel units (model error seen as a command error).
    sensor_noise : float, optional
        Standard deviation of the measurement noise, channel units.
    """

    name = "model-based"
    summary = "Phillips & Spencer (2013) inverse-model feed-forward + LQG feedback on the tracking error"

    def __init__(self, ff_order: int = 3, fit_hz: float = 20.0,
                 deriv_filter_hz: float | None = None, feedback: bool = True,
                 q_error: float = 3.0, q_integral: float = 3.0e3, r_input: float = 1.0,
                 process_noise: float = 3.0e-5, sensor_noise: float = 1.6e-5) -> None:
        if isinstance(ff_order, bool) or not isinstance(ff_order, (int, np.integer)) \
                or not 1 <= ff_order <= 6:
            raise InputError(f"model-based compensator: ff_order {ff_order!r} must be an "
                             "integer 1..6 (poles of the identified model)")
        for label, value in (("fit_hz", fit_hz), ("r_input", r_input),
                             ("process_noise", process_noise), ("sensor_noise", sensor_noise)):
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"model-based compensator: {label} {value!r} must be a finite "
                                 "number > 0")
        for label, value in (("q_error", q_error), ("q_integral", q_integral)):
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"model-based compensator: {label} {value!r} must be a finite "
                                 "number >= 0")
        if deriv_filter_hz is not None and not (math.isfinite(deriv_filter_hz)
                                                and deriv_filter_hz > 0):
            raise InputError(f"model-based compensator: deriv_filter_hz {deriv_filter_hz!r} Hz "
                             "must be > 0 (or None for backward differences)")
        self.ff_order = int(ff_order)
        self.fit_hz = float(fit_hz)
        self.deriv_filter_hz = deriv_filter_hz
        self.feedback = bool(feedback)
        self.q_error = float(q_error)
        self.q_integral = float(q_integral)
        self.r_input = float(r_input)
        self.process_noise = float(process_noise)
        self.sensor_noise = float(sensor_noise)
        self.coefficients = None
        self.model = None

    # ------------------------------------------------------------------ design
    def reset(self, plant: PlantModel) -> None:
        """Identify the model, then design the feed-forward, the LQR gain and the Kalman filter.

        Parameters
        ----------
        plant : PlantModel
            Uses ``plant.dt``, ``plant.tf`` and ``plant.delay_s``.
        """
        super().reset(plant)
        dt = plant.dt
        if self.fit_hz >= 0.5 / dt:
            raise InputError(f"model-based compensator: fit_hz {self.fit_hz:g} Hz must be below "
                             f"the Nyquist frequency {0.5 / dt:g} Hz")
        n = self.ff_order
        coef = fit_all_pole(plant, n, self.fit_hz)
        self.coefficients = coef
        self.model = ct.tf([1.0], list(coef[::-1]))

        # feed-forward
        if self.deriv_filter_hz is None:
            w = np.zeros(n + 2)
            for i in range(n + 1):
                w += coef[i] * lagrange_weights(n + 1, -0.5, i) / dt ** i
            self._ffw = [float(v) for v in w]
            self._ffss = None
        else:
            # state-variable filter ω_fⁿ/(s + ω_f)ⁿ with scaled states z_i = y_f⁽ⁱ⁾/ω_fⁱ
            # (well conditioned, unlike the companion form of the product), output
            # u = Σ_{i<n} c_i ω_fⁱ z_i + c_n ω_fⁿ z_n, z_n = r − Σ binom(n, i) z_i
            wf = 2.0 * math.pi * self.deriv_filter_hz
            binom = [math.comb(n, i) for i in range(n)]
            a_c = np.zeros((n, n))
            for i in range(n - 1):
                a_c[i, i + 1] = wf
            a_c[n - 1, :] = [-wf * bi for bi in binom]
            b_c = np.zeros((n, 1))
            b_c[n - 1, 0] = wf
            top = coef[n] * wf ** n
            c_c = np.array([[coef[i] * wf ** i - top * binom[i] for i in range(n)]])
            # Tustin, not ZOH: the output is a small difference of large direct and
            # dynamic parts, and ZOH would shift one by half a step against the other
            ffd = ct.c2d(ct.ss(a_c, b_c, c_c, [[top]]), dt, method="tustin")
            self._ffss = (_as_lists(ffd.A), [float(v) for v in np.ravel(ffd.B)],
                          [float(v) for v in np.ravel(ffd.C)], float(np.ravel(ffd.D)[0]))
            self._ffx = [0.0] * ffd.nstates
            self._fftmp = [0.0] * ffd.nstates
            self._ffw = None
        self._hist = [0.0] * (n + 2)

        # model: balanced continuous realisation, then zero-order hold
        sysc = ct.ss(self.model)
        scale = linalg.matrix_balance(np.asarray(sysc.A), permute=False, separate=True)[1][0]
        tmat = np.diag(scale)
        tinv = np.diag(1.0 / scale)
        sysc = ct.ss(tinv @ sysc.A @ tmat, tinv @ sysc.B, sysc.C @ tmat, sysc.D)
        sysd = ct.c2d(sysc, dt, method="zoh")
        ad, bd, cd = np.asarray(sysd.A), np.asarray(sysd.B), np.asarray(sysd.C)
        self._A, self._B, self._C = _as_lists(ad), [float(v) for v in bd[:, 0]], [float(v) for v in cd[0]]
        self._nx = ad.shape[0]

        # LQR on [δx; q], q(k+1) = q(k) − Δt·C δx(k+1) (the error integral)
        nx = self._nx
        aa = np.zeros((nx + 1, nx + 1))
        aa[:nx, :nx] = ad
        aa[nx, :nx] = -dt * (cd @ ad)[0]
        aa[nx, nx] = 1.0
        ba = np.zeros((nx + 1, 1))
        ba[:nx, 0] = bd[:, 0]
        ba[nx, 0] = -dt * (cd @ bd).item()
        qa = np.zeros((nx + 1, nx + 1))
        qa[:nx, :nx] = self.q_error * (cd.T @ cd)
        qa[nx, nx] = self.q_integral
        k_gain, _, _ = ct.dlqr(aa, ba, qa, np.array([[self.r_input]]))
        self._K = [float(v) for v in np.ravel(k_gain)]

        # Kalman filter on δx (input disturbance, sensor noise), current-estimator gain
        _, p_cov, _ = ct.dlqe(ad, bd, cd, np.array([[self.process_noise ** 2]]),
                              np.array([[self.sensor_noise ** 2]]))
        m_gain = p_cov @ cd.T / ((cd @ p_cov @ cd.T).item() + self.sensor_noise ** 2)
        self._M = [float(v) for v in m_gain[:, 0]]
        self.closed_loop_poles = np.linalg.eigvals(aa - ba @ k_gain)

        # steady states per unit target (for a run that starts away from zero)
        self._xref_unit = [float(v) for v in
                           np.linalg.solve(np.eye(nx) - ad, bd[:, 0] * coef[0])]
        if self._ffss is not None:
            fa = np.asarray(ffd.A)
            self._ffx_unit = [float(v) for v in
                              np.linalg.solve(np.eye(fa.shape[0]) - fa, np.ravel(ffd.B))]
        self._xref = [0.0] * nx
        self._dx = [0.0] * nx
        self._tmp = [0.0] * nx
        self._q = 0.0
        self._prev_target = 0.0
        self._started = False

    # -------------------------------------------------------------------- loop
    def _feedforward(self, target: float) -> float:
        if self._ffw is not None:
            h = self._hist
            for j in range(len(h) - 1, 0, -1):
                h[j] = h[j - 1]
            h[0] = target
            w = self._ffw
            u = 0.0
            for j in range(len(w)):
                u += w[j] * h[j]
            return u
        a, b, c, d = self._ffss
        x = self._ffx
        y = d * target
        for i in range(len(x)):
            y += c[i] * x[i]
        tmp = self._fftmp
        for i in range(len(x)):
            acc = b[i] * target
            row = a[i]
            for j in range(len(x)):
                acc += row[j] * x[j]
            tmp[i] = acc
        x[:] = tmp
        return y

    def _prime(self, target: float) -> None:
        """Start from rest at ``target``: histories and filter states at steady state."""
        for j in range(len(self._hist)):
            self._hist[j] = target
        # steady state of the model driven by the static-inverse command
        for i, v in enumerate(self._xref_unit):
            self._xref[i] = v * target
        if self._ffss is not None:
            for i, v in enumerate(self._ffx_unit):
                self._ffx[i] = v * target
        self._prev_target = target
        self._started = True

    def step(self, t: float, target: float, measured: float) -> float:
        """Return ``u_ff + u_fb`` for this step.

        Parameters
        ----------
        t : float
            Time of the step, s (unused).
        target : float
            Target due at the end of this step.
        measured : float
            Measurement at the end of the previous step.

        Returns
        -------
        float
            The command.
        """
        if not self._started:
            self._prime(target)
        u_ff = self._feedforward(target)
        u = u_ff
        a, b, c = self._A, self._B, self._C
        nx = self._nx
        xref = self._xref
        tmp = self._tmp
        if self.feedback:
            dx = self._dx
            # measurement update of the deviation estimate
            yref = 0.0
            ydx = 0.0
            for i in range(nx):
                yref += c[i] * xref[i]
                ydx += c[i] * dx[i]
            innov = (measured - yref) - ydx
            m = self._M
            for i in range(nx):
                dx[i] += m[i] * innov
            # integral of the tracking error (previous target vs its measurement)
            self._q += self.dt * (self._prev_target - measured)
            k = self._K
            u_fb = -k[nx] * self._q
            for i in range(nx):
                u_fb -= k[i] * dx[i]
            u = u_ff + u_fb
            # time update of the deviation
            for i in range(nx):
                acc = b[i] * u_fb
                row = a[i]
                for j in range(nx):
                    acc += row[j] * dx[j]
                tmp[i] = acc
            for i in range(nx):
                dx[i] = tmp[i]
        # the nominal (feed-forward only) trajectory of the model
        for i in range(nx):
            acc = b[i] * u_ff
            row = a[i]
            for j in range(nx):
                acc += row[j] * xref[j]
            tmp[i] = acc
        for i in range(nx):
            xref[i] = tmp[i]
        self._prev_target = target
        return u
