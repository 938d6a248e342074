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
  like in :class:`vlab.loading.servo.TableServo`;
* :class:`TableController` — a lab's table controller, ``table.control =
  pid|tvc``: the PID servo or TVC behind one kernel
  (:func:`table_control_step`), so that a compiled block's types do not
  depend on the choice.

How the gains are chosen at commissioning, from the identified table:
:mod:`vlab.loading.tvc_tuning`.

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
import numpy as np

from vlab.controllers.linear import DigitalFilter, filter_step
from vlab.jit import njit
from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab.loading.servo import TableServo, TableServoSettings, table_servo_step

__all__ = ["TVCSettings", "ReferenceGenerator", "ThreeVariableController", "TableController",
           "reference_step", "tvc_step", "table_control_step", "CONTROL_MODES"]

#: ``table.control`` values: the displacement PID servo, three-variable control
CONTROL_MODES = ("pid", "tvc")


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
        # [x_{k-1}, x_{k-2}, x_{k-3}, started, x_r, v_r, a_r] and [1/(2Δt), 1/Δt²]
        self._state = np.zeros(7)
        self._coef = np.array([0.5 / self.dt, 1.0 / self.dt ** 2])
        #: what :func:`reference_step` takes
        self.kernel = (self._state, self._coef)
        self.reset()

    def reset(self) -> None:
        """Forget the history."""
        self._state[:] = 0.0

    @property
    def x(self) -> float:
        """The last reference displacement, m."""
        return float(self._state[4])

    @property
    def v(self) -> float:
        """The last reference velocity, m/s."""
        return float(self._state[5])

    @property
    def a(self) -> float:
        """The last reference acceleration, m/s²."""
        return float(self._state[6])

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
        reference_step(self.kernel, x)
        s = self._state
        return float(s[4]), float(s[5]), float(s[6])


@njit
def reference_step(ref, x: float) -> None:
    """:meth:`ReferenceGenerator.step` (a kernel): ``x_r, v_r, a_r`` into its state[4:7].

    Parameters
    ----------
    ref : tuple
        :attr:`ReferenceGenerator.kernel`; its history is advanced.
    x : float
        Displacement command, m.
    """
    s, c = ref
    if s[3] == 0.0:
        s[0] = x
        s[1] = x
        s[2] = x
        s[3] = 1.0
    h1, h2, h3 = s[0], s[1], s[2]
    s[4] = x
    s[5] = (3.0 * x - 4.0 * h1 + h2) * c[0]
    s[6] = (2.0 * x - 5.0 * h1 + 4.0 * h2 - h3) * c[1]
    s[2] = h2
    s[1] = h1
    s[0] = x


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
        s = settings
        self._gains = np.array([s.kd, s.kv, s.ka, s.kvf, s.kaf, s.dp_gain, self.limit,
                                self._alpha, self.dt])
        # [v̂, x_{k-1} of the LVDT, whether it is known, started]
        self._state = np.zeros(4)
        #: what :func:`tvc_step` takes
        self.kernel = (self.reference.kernel, self.dp_filter.kernel, self._gains, self._state)
        self.reset()

    def reset(self) -> None:
        """Zero the reference history, the velocity estimate and the filters."""
        self.reference.reset()
        self.dp_filter.reset()
        self._state[:] = 0.0

    @property
    def v_est(self) -> float:
        """The last complementary velocity estimate, m/s."""
        return float(self._state[0])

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
        return tvc_velocity_estimate(self._gains, self._state, x_meas, a_meas)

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
        return tvc_step(self.kernel, x_cmd, x_meas, a_meas, f_oil)


@njit
def tvc_velocity_estimate(gains, state, x_meas: float, a_meas: float) -> float:
    """:meth:`ThreeVariableController.velocity_estimate` (a kernel), m/s.

    Parameters
    ----------
    gains, state : ndarray
        ``ThreeVariableController.kernel[2]`` and ``[3]``; the estimate is advanced.
    x_meas : float
        LVDT reading, m.
    a_meas : float
        Accelerometer reading, m/s².
    """
    if state[2] == 0.0:
        state[1] = x_meas
        state[2] = 1.0
    al, dt = gains[7], gains[8]
    v = al * (state[0] + a_meas * dt) + (1.0 - al) * (x_meas - state[1]) / dt
    state[0] = v
    state[1] = x_meas
    return v


@njit
def tvc_step(tvc, x_cmd: float, x_meas: float, a_meas: float, f_oil: float) -> float:
    """:meth:`ThreeVariableController.step` (a kernel): the valve command, V.

    Parameters
    ----------
    tvc : tuple
        :attr:`ThreeVariableController.kernel`; its state is advanced.
    x_cmd : float
        Displacement command due at the end of the step, m.
    x_meas, a_meas, f_oil : float
        Latest LVDT (m), accelerometer (m/s²) and differential-pressure force (N) readings.
    """
    ref, dp_filter, g, state = tvc
    r = ref[0]
    x_0, v_0, a_0 = r[4], r[5], r[6]         # the reference at the measurement's instant
    reference_step(ref, x_cmd)
    x_r, v_r, a_r = r[4], r[5], r[6]
    if state[3] == 0.0:
        x_0, v_0, a_0 = x_r, 0.0, 0.0
        state[3] = 1.0
    v = tvc_velocity_estimate(g, state, x_meas, a_meas)
    u = (g[0] * (x_0 - x_meas) + g[1] * (v_0 - v) + g[2] * (a_0 - a_meas)
         + g[3] * v_r + g[4] * a_r - g[5] * filter_step(dp_filter, f_oil))
    lim = g[6]
    return lim if u > lim else (-lim if u < -lim else u)


class TableController:
    """A table's servo-controller: the displacement PID servo or three-variable control.

    One kernel for both (:func:`table_control_step`): the controller not in use
    is an inert one with every gain zero, never stepped.

    Parameters
    ----------
    mode : str
        ``"pid"`` (:class:`~vlab.loading.servo.TableServo`) or ``"tvc"``
        (:class:`ThreeVariableController`).
    servo : TableServoSettings
        The PID servo's gains (used with ``mode="pid"``).
    tvc : TVCSettings or None
        TVC's gains (needed with ``mode="tvc"``).
    spec : HydraulicActuatorSpec
        The table actuator.
    dt : float
        Loop step, s.
    """

    def __init__(self, mode: str, servo: TableServoSettings, tvc: TVCSettings | None,
                 spec: HydraulicActuatorSpec, dt: float):
        if mode not in CONTROL_MODES:
            raise ValueError(f"table.control = {mode!r}: expected one of {', '.join(CONTROL_MODES)}")
        if mode == "tvc" and tvc is None:
            raise ValueError("table.control = 'tvc' needs TVC settings")
        self.mode = mode
        self.servo = TableServo(servo if mode == "pid" else TableServoSettings(kp=0.0), spec, dt)
        self.tvc = ThreeVariableController(tvc if mode == "tvc" else TVCSettings(kd=0.0), spec, dt)
        #: what :func:`table_control_step` takes
        self.kernel = (1 if mode == "tvc" else 0, self.servo.kernel, self.tvc.kernel)

    def reset(self) -> None:
        """Zero the controllers' states (the PID servo's through its filters)."""
        self.tvc.reset()
        self.servo.pid.reset()
        self.servo.dp_filter.reset()

    def step(self, x_cmd: float, v_ref: float, x_meas: float, a_meas: float,
             f_oil: float) -> float:
        """Valve command, V (:func:`table_control_step`)."""
        return table_control_step(self.kernel, x_cmd, v_ref, x_meas, a_meas, f_oil)


@njit
def table_control_step(ctl, x_cmd: float, v_ref: float, x_meas: float, a_meas: float,
                       f_oil: float) -> float:
    """:meth:`TableController.step` (a kernel): the valve command, V.

    Parameters
    ----------
    ctl : tuple
        :attr:`TableController.kernel`.
    x_cmd : float
        Displacement command due at the end of the step, m.
    v_ref : float
        Its velocity, m/s (the PID servo's feed-forward; TVC differentiates the
        command stream itself).
    x_meas, a_meas, f_oil : float
        Latest LVDT (m), accelerometer (m/s²) and differential-pressure force (N) readings.
    """
    if ctl[0] == 1:
        return tvc_step(ctl[2], x_cmd, x_meas, a_meas, f_oil)
    return table_servo_step(ctl[1], x_cmd, v_ref, x_meas, f_oil)
