"""Force control of a hydraulic actuator pushing on a specimen that a shake table shakes.

Seed 001 (Stehman & Nakata 2014), Fig. 2: the experimental set-up is a 2-input
(table valve ``u_d``, force valve ``u_f``) 2-output (table displacement
``x_g,e``, load-cell force ``f_e``) system ``H_EXP``. Three pieces are designed
here, each from responses *identified* on the virtual set-up
(:func:`identify_h_exp`):

* ``C_f``, a loop-shaped force controller on ``H_fe,uf``: the identified
  anti-resonance of the specimen (lightly damped zeros) and the oil-column
  resonance (lightly damped poles) are inverted, so that the shaped loop is
  close to the valve's integrator, then a gain is chosen for the requested
  gain and phase margins, checked on the *measured* response;
* ``C_D = −(H_fe,ud / H_fe,uf)·PID``, the decoupling controller: since the PID's
  output is the table valve signal ``u_d``, ``C_D`` is applied as
  ``−(Ĥ_fe,ud/Ĥ_fe,uf)`` to ``u_d`` — the same signal path, with the ratio
  fitted directly to the ratio of the identified responses;
* a feed-forward delay compensator, the pseudo-inverse of the closed force
  loop (:class:`PseudoInverseFeedforward`).
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
from scipy import signal

from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.linear import DigitalFilter
from vlab.identification import (FrequencyResponse, fit_delay_model, fit_error_pct,
                                 fit_transfer_function)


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


def _quadratic(w: float, zeta: float) -> np.ndarray:
    """Coefficients of ``s² + 2ζω s + ω²``."""
    return np.array([1.0, 2.0 * zeta * w, w * w])


def _quadratic_from_root(r: complex) -> np.ndarray:
    """Coefficients of ``(s − r)(s − r̄)``."""
    return np.real(np.poly([r, np.conj(r)]))


def _relative_excess(tf) -> int:
    """How many more zeros than poles ``tf`` has (roll-off poles needed to make it proper)."""
    num, den = np.trim_zeros(tf.num[0][0], "f"), np.trim_zeros(tf.den[0][0], "f")
    return len(num) - len(den)


def _margins(L: np.ndarray, f: np.ndarray) -> tuple[float, float, float]:
    """Gain margin (dB), phase margin (deg) and crossover (Hz) of a sampled loop response.

    Every gain crossover (``|L| = 1``; margin ``180° − |∠L|`` with the phase
    wrapped to ±180°) and every crossing of ±180° (gain margin ``−20 log|L|``)
    is considered; the worst of each is returned.
    """
    mag = np.abs(L)
    ph = np.unwrap(np.angle(L))
    pm, fc = np.inf, np.nan
    for i in np.nonzero((mag[:-1] - 1.0) * (mag[1:] - 1.0) < 0)[0]:
        p = ph[i] + (ph[i + 1] - ph[i]) * (1 - mag[i]) / (mag[i + 1] - mag[i])
        margin = 180.0 - abs(np.degrees((p + np.pi) % (2 * np.pi) - np.pi))
        if margin < pm:
            pm, fc = margin, f[i]
    gm = np.inf
    g = ph % (2 * np.pi) - np.pi  # zero at ±180°
    for i in np.nonzero((np.abs(np.diff(g)) < np.pi) & (g[:-1] * g[1:] <= 0))[0]:
        gm = min(gm, -20 * np.log10(max(mag[i], 1e-300)))
    return gm, pm, fc


@dataclass
class ForceControlDesign:
    """The designed force controller, decoupling controller and loop model.

    Attributes
    ----------
    cf : control.TransferFunction
        Force controller C_f, V/N (continuous).
    decoupling : control.TransferFunction
        ``−Ĥ_fe,ud/Ĥ_fe,uf``, applied to the table valve signal, V/V.
    closed_loop : FrequencyResponse
        Predicted force loop ``T = C_f H/(1 + C_f H)`` on the measured ``H_fe,uf``.
    gain_margin_db, phase_margin_deg, crossover_hz : float
        Margins of the force loop, from the measured response.
    plant_fit_error_pct, decoupling_fit_error_pct : float
        Relative fit errors of the identified models.
    """

    cf: ct.TransferFunction
    decoupling: ct.TransferFunction
    closed_loop: FrequencyResponse
    gain_margin_db: float
    phase_margin_deg: float
    crossover_hz: float
    plant_fit_error_pct: float
    decoupling_fit_error_pct: float


def design_force_control(freq_hz: np.ndarray, h_exp: np.ndarray, fmin: float = 0.8,
                         fmax: float = 200.0, gain_margin_db: float = 8.0,
                         phase_margin_deg: float = 50.0, integral_hz: float = 0.0,
                         crossover_hz: float = 30.0, rolloff_hz: float = 150.0,
                         decoupling_order: tuple[int, int] = (3, 4),
                         decoupling_fmax: float = 100.0) -> ForceControlDesign:
    """Design C_f (loop shaping on Ĥ_fe,uf) and C_D (decoupling) from identified responses.

    Parameters
    ----------
    freq_hz : ndarray
        Frequencies of ``h_exp``, Hz.
    h_exp : ndarray, shape (nf, 2, 2)
        ``[[H_xg,ud, H_xg,uf], [H_fe,ud, H_fe,uf]]`` identified on the set-up.
    fmin, fmax : float
        Band trusted for fits and margins, Hz.
    gain_margin_db, phase_margin_deg : float
        Required margins of the force loop.
    integral_hz : float
        Corner of an integral action added to C_f, Hz (0: none — the valve already
        integrates, so the loop is of type 1 without it).
    crossover_hz : float
        Wanted gain crossover of the force loop, Hz (the gain is lowered further
        if the margins require it).
    rolloff_hz : float
        Corner of the poles that make C_f proper, Hz.
    decoupling_order : (int, int)
        Numerator and denominator degrees of the fitted ratio ``Ĥ_fe,ud/Ĥ_fe,uf``.
    decoupling_fmax : float
        Upper end of the band over which the ratio is fitted, Hz.

    Notes
    -----
    Beyond ``fmax`` the response is not known, so the loop must have rolled off
    there: ``|L(fmax)|`` is held below the gain margin as well.
    """
    band = (freq_hz >= fmin) & (freq_hz <= fmax)
    f = freq_hz[band]
    h_ff = h_exp[band, 1, 1]
    h_fd = h_exp[band, 1, 0]
    ones = np.ones(len(f))
    plant = fit_delay_model(FrequencyResponse(f, h_ff, ones), 4, n_num=2, weight="relative",
                            delay_bounds=(0.0, 0.01))
    plant_err = fit_error_pct(FrequencyResponse(f, h_ff, ones), plant)
    zeros = np.asarray(plant.tf.zeros())
    poles = np.asarray(plant.tf.poles())
    # Shape the loop towards the valve's integrator: C_f ∝ (Z + k_h)/Z, i.e. controller
    # poles on the identified anti-resonance of the specimen (the plant zeros) and
    # controller zeros on the identified oil-column resonance (the plant poles). At
    # low frequency C_f is then (ω_oil/ω_spec)² times its high-frequency gain.
    shaping = ct.tf([1.0], [1.0])
    z_res = zeros[np.imag(zeros) > 0]
    p_res = poles[np.imag(poles) > 0]
    if len(z_res):
        shaping = shaping * ct.tf([1.0], _quadratic_from_root(z_res[0]))
    if len(p_res):
        shaping = shaping * ct.tf(_quadratic_from_root(p_res[0]), [1.0])
    w_lp = 2 * np.pi * rolloff_hz
    shaping = shaping * ct.tf([w_lp], [1.0, w_lp]) ** max(0, _relative_excess(shaping))
    shaping = shaping / abs(ct.frequency_response(shaping, [2 * np.pi * f[-1]]).complex.ravel()[0])
    c0 = ct.frequency_response(shaping, 2 * np.pi * f).complex.ravel()
    l0 = c0 * h_ff

    def acceptable(gain: float) -> bool:
        gm_, pm_, _ = _margins(gain * l0, f)
        edge = -20 * np.log10(gain * abs(l0[-1]))
        return gm_ >= gain_margin_db and pm_ >= phase_margin_deg and edge >= gain_margin_db

    i_c = int(np.argmin(np.abs(f - crossover_hz)))
    k = 1.0 / abs(l0[i_c])
    lo, hi = np.log10(k) - 6, np.log10(k)
    if not acceptable(k):
        for _ in range(60):  # bisection on log10 of the gain
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if acceptable(10 ** mid) else (lo, mid)
        k = 10 ** lo
    gm, pm, fc = _margins(k * l0, f)
    cf = k * shaping
    loop = k * l0
    closed = FrequencyResponse(f, loop / (1 + loop), ones)
    ratio = FrequencyResponse(f, h_fd / h_ff, ones)
    ratio_band = f <= min(fmax, decoupling_fmax)
    ratio = FrequencyResponse(f[ratio_band], ratio.H[ratio_band], ones[ratio_band])
    dec = fit_transfer_function(ratio, *decoupling_order, weight="relative")
    dec_err = fit_error_pct(ratio, dec)
    return ForceControlDesign(cf=cf, decoupling=-dec, closed_loop=closed,
                              gain_margin_db=float(gm), phase_margin_deg=float(pm),
                              crossover_hz=float(fc), plant_fit_error_pct=float(plant_err),
                              decoupling_fit_error_pct=float(dec_err))


class PseudoInverseFeedforward(Compensator):
    """Feed-forward delay compensation through a pseudo-inverse of the closed force loop.

    Seed 001: "the reference signal is sent through a pseudo-inverse model of
    the closed loop force actuator". The closed loop ``T`` (from the design, or
    identified) is fitted by a low-order all-pole model ``T̂ = b0/(sⁿ + … + a0)``
    (the *pseudo* inverse: the fit ignores the loop's small delay and far
    dynamics); the command is ``T̂⁻¹`` applied to the target through ``n`` poles
    at ``rolloff_hz`` so that the inverse is proper, discretised (Tustin).

    Parameters
    ----------
    order : int
        Poles of the fitted model (1 or 2).
    rolloff_hz : float
        Corner of the roll-off poles that make the inverse proper, Hz. They
        leave a residual lag of about ``order/(2π·rolloff_hz)`` and amplify
        measurement noise at high frequency by ``(rolloff/corner of T̂)^order``;
        a first-order model with a 150 Hz roll-off costs about 1 ms and a noise
        gain of about 5 on a 5 ms loop.
    fmax_hz : float
        Band of the fit, Hz.
    """

    name = "pseudo-inverse"
    summary = "feed-forward through a pseudo-inverse of the identified closed loop (seed 001)"

    def __init__(self, order: int = 1, rolloff_hz: float = 150.0, fmax_hz: float = 30.0):
        self.order = int(order)
        self.rolloff_hz = float(rolloff_hz)
        self.fmax_hz = float(fmax_hz)
        self.filter = DigitalFilter.gain_only(1.0)
        self.model = None

    def reset(self, plant: PlantModel) -> None:
        """Fit the closed loop ``plant.tf`` (a FrequencyResponse or TF) and build the inverse."""
        super().reset(plant)
        loop = plant.tf
        if loop is None:
            self.filter = DigitalFilter.gain_only(1.0)
            return
        if not isinstance(loop, FrequencyResponse):
            f = np.linspace(0.2, self.fmax_hz, 200)
            loop = FrequencyResponse(f, ct.frequency_response(loop, 2 * np.pi * f).complex.ravel(),
                                     np.ones(len(f)))
        m = loop.freq_hz <= self.fmax_hz
        self.model = fit_transfer_function(
            FrequencyResponse(loop.freq_hz[m], loop.H[m], np.ones(m.sum())), 0, self.order,
            weight="relative")
        # the force loop holds a static force exactly (the valve integrates): T(0) = 1
        self.model = self.model / ct.dcgain(self.model)
        wr = 2 * np.pi * self.rolloff_hz
        rolloff = ct.tf([wr ** self.order], np.poly([-wr] * self.order))
        inverse = ct.minreal(rolloff / self.model, verbose=False)
        self.filter = DigitalFilter.from_tf(inverse, plant.dt, method="tustin")
        self.filter.reset()

    def step(self, t: float, target: float, measured: float) -> float:
        """Filter the target through the inverse."""
        return self.filter.step(target)
