"""Force control of a hydraulic actuator pushing on a specimen that a shake table shakes.

Seed 001 (Stehman & Nakata 2014), Fig. 2: the experimental set-up is a 2-input
(table valve ``u_d``, force valve ``u_f``) 2-output (table displacement
``x_g,e``, load-cell force ``f_e``) system ``H_EXP``. Three pieces are designed
here, each from responses *identified* on the virtual set-up
(:mod:`vlab.labs.jhu_4story`):

* ``C_f``, a loop-shaped force controller on ``H_fe,uf``: the identified
  anti-resonance of the specimen (lightly damped zeros) and the oil-column
  resonance (lightly damped poles) are inverted, so that the shaped loop is
  close to the valve's integrator, then a gain is chosen for the requested
  gain and phase margins, checked on the *measured* response;
* ``C_D = −(H_fe,ud / H_fe,uf)·PID``, the decoupling controller
  (:class:`DecouplingController`): since the PID's output is the table valve
  signal ``u_d``, ``C_D`` acts on ``u_d``. The table valve's own known physics
  — the spool lag and the square-root flow law under the measured load
  pressure — is factored out of ``H_fe,ud``: ``C_D`` computes the valve's
  flow ``q̂(u_d, P_L)`` and applies the identified linear ratio
  ``−Ĥ_fe,q/Ĥ_fe,uf`` to it. The flow law matters: a 5 mm table step loads
  the table actuator to half its supply pressure, where its valve delivers
  about 30 % less flow than a linear valve would; even the exact
  small-signal ratio, applied to ``u_d``, then removes only 45 % of the
  interaction force, this decoupler 99.7 %;
* a feed-forward delay compensator, the pseudo-inverse of the closed force
  loop (:class:`PseudoInverseFeedforward`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import control as ct
import numpy as np

from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.linear import DigitalFilter
from vlab.identification import (FrequencyResponse, fit_delay_model,
                                 fit_discrete_transfer_function, fit_error_pct,
                                 fit_transfer_function)
from vlab.loading.hydraulics import HydraulicActuatorSpec, ServoValve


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
        ``−Ĥ_fe,q/Ĥ_fe,uf``, discrete, applied to the table valve's modelled flow
        (:class:`DecouplingController`), V/(m/s).
    closed_loop : FrequencyResponse
        Predicted force loop ``T = C_f H/(1 + C_f H)`` on the measured ``H_fe,uf``.
    gain_margin_db, phase_margin_deg, crossover_hz : float
        Margins of the force loop, from the measured response.
    plant_fit_error_pct : float
        Relative misfit of the force-plant model, %.
    decoupling_fit_error_pct : float
        Misfit of the decoupler's ratio weighted as it is fitted (by the force
        an error leaves), %.
    """

    cf: ct.TransferFunction
    decoupling: ct.TransferFunction
    closed_loop: FrequencyResponse
    gain_margin_db: float
    phase_margin_deg: float
    crossover_hz: float
    plant_fit_error_pct: float
    decoupling_fit_error_pct: float


def design_force_control(freq_hz: np.ndarray, h_exp: np.ndarray, flow_ratio: np.ndarray,
                         dt: float, fmin: float = 0.8, fmax: float = 200.0,
                         gain_margin_db: float = 8.0, phase_margin_deg: float = 50.0,
                         crossover_hz: float = 30.0, rolloff_hz: float = 150.0,
                         decoupling_order: tuple[int, int] = (4, 4),
                         decoupling_fmax: float = 150.0) -> ForceControlDesign:
    """Design C_f (loop shaping on Ĥ_fe,uf) and C_D (decoupling) from identified responses.

    Parameters
    ----------
    freq_hz : ndarray
        Frequencies of ``h_exp``, Hz.
    h_exp : ndarray, shape (nf, 2, 2)
        ``[[H_xg,ud, H_xg,uf], [H_fe,ud, H_fe,uf]]`` identified on the set-up.
    flow_ratio : ndarray, shape (nf,)
        ``Ĥ_fe,q/Ĥ_fe,uf``: the force per table-valve flow ``q̂`` (the rate of
        the table's oil-column piston position, m/s, :func:`table_flow_model`)
        over the force per force-valve volt, identified with ``(q̂, u_f)`` as
        the inputs, V/(m/s).
    dt : float
        Loop step, s (the decoupler is a discrete model at this step).
    fmin, fmax : float
        Band trusted for the force-loop fit and margins, Hz.
    gain_margin_db, phase_margin_deg : float
        Required margins of the force loop.
    crossover_hz : float
        Wanted gain crossover of the force loop, Hz (the gain is lowered further
        if the margins require it).
    rolloff_hz : float
        Corner of the poles that make C_f proper, Hz.
    decoupling_order : (int, int)
        Degrees in ``z⁻¹`` of the numerator and denominator of the fitted ratio.
    decoupling_fmax : float
        Upper end of the band over which the ratio is fitted, Hz.

    Notes
    -----
    Beyond ``fmax`` the response is not known, so the loop must have rolled off
    there: ``|L(fmax)|`` is held below the gain margin as well.

    The ratio is fitted in ``z`` (the decoupler runs between sampled signals)
    with the weight ``|Ĥ_fe,uf·S|²``, ``S = 1/(1 + C_f Ĥ_fe,uf)``: a ratio
    error ``ΔR`` leaves the force ``S·Ĥ_fe,uf·ΔR·q̂`` in the closed force
    loop, so the fit minimises the force the decoupler fails to remove.
    """
    band = (freq_hz >= fmin) & (freq_hz <= fmax)
    f = freq_hz[band]
    h_ff = h_exp[band, 1, 1]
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
    in_band = freq_hz <= decoupling_fmax
    fd = freq_hz[in_band]
    h_ffd = h_exp[in_band, 1, 1]
    sensitivity = 1.0 / (1.0 + ct.frequency_response(cf, 2 * np.pi * fd).complex.ravel() * h_ffd)
    ratio = FrequencyResponse(fd, flow_ratio[in_band], np.ones(len(fd)))
    weight = np.abs(h_ffd * sensitivity) ** 2
    dec = fit_discrete_transfer_function(ratio, dt, *decoupling_order, weight=weight)
    dec_err = fit_error_pct(ratio, dec, weight=weight)
    return ForceControlDesign(cf=cf, decoupling=-dec, closed_loop=closed,
                              gain_margin_db=float(gm), phase_margin_deg=float(pm),
                              crossover_hz=float(fc), plant_fit_error_pct=float(plant_err),
                              decoupling_fit_error_pct=float(dec_err))


def table_flow_model(table: HydraulicActuatorSpec, dt: float) -> ServoValve:
    """The decoupler's model of the table valve: spool lag and square-root flow law.

    The valve's datasheet physics (rated flow, spool time constant, supply
    pressure, piston area) stepped exactly as the valve is; the leakage is
    left out — it is a property of the actuator's oil column, which the
    identified ratio holds. ``flow_rate(u_d, F_oil)`` gives ``q̂``, m/s.
    """
    return ServoValve(dataclasses.replace(table, leakage_m3_s_pa=0.0), dt)


class DecouplingController:
    """``C_D``: the force-valve signal that cancels the table's push on the specimen.

    ``u_C = −(Ĥ_fe,q/Ĥ_fe,uf)·q̂(u_d, F_oil)`` — the table valve's flow
    modelled from the PID output ``u_d`` and the measured table oil-column
    force ``F_oil`` (differential pressure × area), through the identified
    discrete ratio.

    Parameters
    ----------
    decoupling : control.TransferFunction
        ``−Ĥ_fe,q/Ĥ_fe,uf``, discrete at ``dt`` (:class:`ForceControlDesign`).
    table : HydraulicActuatorSpec
        The table actuator.
    dt : float
        Loop step, s.
    """

    def __init__(self, decoupling: ct.TransferFunction, table: HydraulicActuatorSpec, dt: float):
        self.filter = DigitalFilter.from_tf(decoupling, dt)
        self.valve = table_flow_model(table, dt)

    @classmethod
    def inert(cls, table: HydraulicActuatorSpec, dt: float) -> "DecouplingController":
        """A zero decoupler (its kernels stand in when decoupling is off)."""
        return cls(ct.tf([0.0], [1.0], dt), table, dt)

    def reset(self) -> None:
        """Zero the filter and close the modelled spool."""
        self.filter.reset()
        self.valve.reset()

    def step(self, u_d: float, table_oil_force: float) -> float:
        """Force-valve signal, V, from the table valve signal (V) and oil-column force (N)."""
        return self.filter.step(self.valve.flow_rate(u_d, table_oil_force))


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
