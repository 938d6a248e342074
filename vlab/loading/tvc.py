"""Three-variable control (TVC) of a shake table (MTS; METHODS.md, seed 003).

A displacement-only table loop tracks displacement well but, with its limited
bandwidth, loses acceleration at high frequency: a small displacement error at
20–30 Hz is a large acceleration error, which shows as a mismatch of the
spectral acceleration at short periods (seed 003, Fig. 8). TVC closes the loop
on displacement, velocity and acceleration together and feeds the reference
velocity and acceleration forward:

    u = K_d e_x + K_v e_v + K_a e_a + K_vf v_r + K_af a_r − K_dp HP(ΔP·A)

with ``e = reference − measured`` compared at the same instant (the end of
the previous step, when the sensors were read) and the feed-forward terms
taken at the end of the coming step. (Comparing the coming step's reference
with the last measurement would add ``K_d·v·Δt`` of unintended velocity
feed-forward.) The pieces:

* :class:`ReferenceGenerator` — the reference ``x_r, v_r, a_r`` from the
  displacement command stream, by second-order backward differences (no lag
  for a smooth command; the central-difference target of an RTHS loop has the
  integrator's acceleration as its second difference);
* a complementary velocity estimate from the LVDT (low frequencies) and the
  table accelerometer (high frequencies);
* :class:`ThreeVariableController` — the control law above, clipped to the
  D/A range; the differential-pressure term damps the oil-column resonance
  like in :class:`vlab.loading.servo.TableServo`.

Feed-forward gains follow from the actuator: the valve's velocity gain is
``K_q = v_cap / u_max`` (m/s per V), so ``K_vf = 1/K_q`` makes the valve pass
the flow the reference velocity needs; ``K_af = τ_lead·K_vf`` leads the valve
by ``τ_lead`` (its time constant plus the D/A hold), see
:meth:`TVCSettings.from_actuator`. Raising the feed-forward removes delay at
the price of a slight displacement overshoot (the seed's RTHS tuning).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct

from vlab.controllers.linear import DigitalFilter
from vlab.loading.hydraulics import HydraulicActuatorSpec

__all__ = ["TVCSettings", "ReferenceGenerator", "ThreeVariableController"]


@dataclass(frozen=True)
class TVCSettings:
    """Gains of a three-variable table controller.

    Attributes
    ----------
    kd : float
        Displacement feedback, V/m.
    kv : float
        Velocity feedback, V/(m/s).
    ka : float
        Acceleration feedback, V/(m/s²).
    kvf : float
        Velocity feed-forward, V/(m/s).
    kaf : float
        Acceleration feed-forward, V/(m/s²).
    dp_gain : float
        Differential-pressure (oil-column force) feedback, V/N.
    dp_highpass_hz : float
        Corner of the high-pass on the differential-pressure feedback, Hz.
    velocity_crossover_hz : float
        Crossover of the complementary velocity estimate (LVDT below,
        integrated accelerometer above), Hz.
    """

    kd: float
    kv: float = 0.0
    ka: float = 0.0
    kvf: float = 0.0
    kaf: float = 0.0
    dp_gain: float = 0.0
    dp_highpass_hz: float = 0.5
    velocity_crossover_hz: float = 5.0

    @classmethod
    def from_actuator(cls, spec: HydraulicActuatorSpec, kd: float, kv: float = 0.0,
                      ka: float = 0.0, velocity_feedforward: float = 1.0, lead_s: float = 0.0,
                      dp_gain: float = 0.0, dp_highpass_hz: float = 0.5,
                      velocity_crossover_hz: float = 5.0) -> "TVCSettings":
        """Settings with the feed-forward gains expressed through the actuator.

        Parameters
        ----------
        spec : HydraulicActuatorSpec
            The table actuator (velocity capacity and D/A range give the
            valve's velocity gain).
        kd, kv, ka : float
            Feedback gains, V/m, V/(m/s), V/(m/s²).
        velocity_feedforward : float, optional
            ``K_vf`` as a fraction of ``u_max/v_cap`` (1: the flow the
            reference velocity needs).
        lead_s : float, optional
            ``K_af = lead_s·K_vf``: how far the acceleration feed-forward leads
            the valve, s.
        dp_gain, dp_highpass_hz, velocity_crossover_hz : float, optional
            As the attributes.

        Returns
        -------
        TVCSettings
        """
        kvf = velocity_feedforward * spec.voltage_limit_v / spec.velocity_capacity_m_s
        return cls(kd=kd, kv=kv, ka=ka, kvf=kvf, kaf=lead_s * kvf, dp_gain=dp_gain,
                   dp_highpass_hz=dp_highpass_hz, velocity_crossover_hz=velocity_crossover_hz)


class ReferenceGenerator:
    """``x_r, v_r, a_r`` from a displacement command sampled every ``dt``.

    Second-order backward differences of the command stream::

        v_r = (3x_k − 4x_{k−1} + x_{k−2}) / (2Δt)
        a_r = (2x_k − 5x_{k−1} + 4x_{k−2} − x_{k−3}) / Δt²

    The history starts at rest at the first command.

    Parameters
    ----------
    dt : float
        Sample interval, s.
    """

    def __init__(self, dt: float):
        self.dt = float(dt)
        self._iv = 0.5 / self.dt
        self._ia = 1.0 / self.dt ** 2
        self.reset()

    def reset(self) -> None:
        """Forget the history."""
        self._h = None
        self.x = self.v = self.a = 0.0

    def step(self, x: float) -> tuple[float, float, float]:
        """Take the next command; return ``(x_r, v_r, a_r)``.

        Parameters
        ----------
        x : float
            Displacement command, m.

        Returns
        -------
        (x_r, v_r, a_r) : tuple of float
            m, m/s, m/s².
        """
        if self._h is None:
            self._h = [x, x, x]
        h1, h2, h3 = self._h
        self.x = x
        self.v = (3.0 * x - 4.0 * h1 + h2) * self._iv
        self.a = (2.0 * x - 5.0 * h1 + 4.0 * h2 - h3) * self._ia
        self._h[2], self._h[1], self._h[0] = h2, h1, x
        return x, self.v, self.a


class ThreeVariableController:
    """Displacement, velocity and acceleration feedback and feed-forward of a table.

    Parameters
    ----------
    settings : TVCSettings
    spec : HydraulicActuatorSpec
        The actuator it drives (D/A range).
    dt : float
        Loop step, s.
    """

    def __init__(self, settings: TVCSettings, spec: HydraulicActuatorSpec, dt: float):
        self.settings = settings
        self.dt = float(dt)
        self.limit = spec.voltage_limit_v
        self.reference = ReferenceGenerator(dt)
        w = 2 * math.pi * settings.dp_highpass_hz
        self.dp_filter = DigitalFilter.from_tf(ct.tf([1.0, 0.0], [1.0, w]), dt)
        self._alpha = math.exp(-2 * math.pi * settings.velocity_crossover_hz * self.dt)
        self.reset()

    def reset(self) -> None:
        """Zero the reference history, the velocity estimate and the filters."""
        self.reference.reset()
        self.dp_filter.reset()
        self.v_est = 0.0
        self._x_prev = None
        self._started = False

    def velocity_estimate(self, x_meas: float, a_meas: float) -> float:
        """Complementary velocity estimate from the LVDT and the accelerometer, m/s.

        ``v̂_k = α(v̂_{k−1} + a_k Δt) + (1 − α)(x_k − x_{k−1})/Δt`` with
        ``α = exp(−2π f_c Δt)``: the differentiated LVDT below the crossover
        ``f_c``, the integrated accelerometer above it.

        Parameters
        ----------
        x_meas : float
            LVDT reading, m.
        a_meas : float
            Accelerometer reading, m/s².

        Returns
        -------
        float
        """
        if self._x_prev is None:
            self._x_prev = x_meas
        al = self._alpha
        self.v_est = al * (self.v_est + a_meas * self.dt) + (1.0 - al) * (x_meas - self._x_prev) / self.dt
        self._x_prev = x_meas
        return self.v_est

    def step(self, x_cmd: float, x_meas: float, a_meas: float, f_oil: float) -> float:
        """Valve command, V.

        Parameters
        ----------
        x_cmd : float
            Displacement command due at the end of the step, m (its reference
        ``x_r, v_r, a_r`` drives the feed-forward; the previous one, due now,
        is compared with the measurements).
        x_meas : float
            Latest LVDT reading, m.
        a_meas : float
            Latest table accelerometer reading, m/s².
        f_oil : float
            Latest differential-pressure reading as force, N.
        """
        s = self.settings
        ref = self.reference
        x_0, v_0, a_0 = ref.x, ref.v, ref.a      # the reference at the measurement's instant
        x_r, v_r, a_r = ref.step(x_cmd)
        if not self._started:
            x_0, v_0, a_0 = x_r, 0.0, 0.0
            self._started = True
        v = self.velocity_estimate(x_meas, a_meas)
        u = (s.kd * (x_0 - x_meas) + s.kv * (v_0 - v) + s.ka * (a_0 - a_meas)
             + s.kvf * v_r + s.kaf * a_r - s.dp_gain * self.dp_filter.step(f_oil))
        lim = self.limit
        return lim if u > lim else (-lim if u < -lim else u)
