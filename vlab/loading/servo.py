"""The servo-controller of a shake table (or of any displacement-controlled actuator).

``u = PID(x_ref − x) + K_vf·v_ref − K_dp·HP(F_oil)``, clipped to the D/A range:

* a displacement PID on the LVDT;
* optional velocity feed-forward of the reference, as a fraction of the
  valve's velocity gain (1 = the flow the reference velocity needs);
* differential-pressure stabilisation: the high-passed oil-column force
  (differential pressure × area) fed back negatively acts like a leakage
  orifice at high frequency and damps the oil-column resonance, which otherwise
  limits the displacement loop gain to about 2ζ_h·ω_h (METHODS.md,
  three-variable control).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct

import numpy as np

from vlab.controllers.linear import PID, DigitalFilter, filter_step, pid_step
from vlab.jit import njit
from vlab.loading.hydraulics import HydraulicActuatorSpec


@dataclass(frozen=True)
class TableServoSettings:
    """Gains of a table servo-controller.

    Attributes
    ----------
    kp : float
        Proportional gain, V/m.
    ki : float
        Integral gain, V/(m·s).
    kd : float
        Derivative gain, V·s/m.
    velocity_feedforward : float
        Fraction of the reference velocity fed forward (0: PID only).
    dp_gain : float
        Differential-pressure feedback gain, V/N of oil-column force.
    dp_highpass_hz : float
        Corner of the high-pass on the differential-pressure feedback, Hz.
    """

    kp: float
    ki: float = 0.0
    kd: float = 0.0
    velocity_feedforward: float = 0.0
    dp_gain: float = 0.0
    dp_highpass_hz: float = 0.5


class TableServo:
    """A table servo-controller stepped at the loop rate.

    Parameters
    ----------
    settings : TableServoSettings
    spec : HydraulicActuatorSpec
        The actuator it drives (D/A range, velocity gain).
    dt : float
        Loop step, s.
    """

    def __init__(self, settings: TableServoSettings, spec: HydraulicActuatorSpec, dt: float):
        self.pid = PID(settings.kp, settings.ki, settings.kd, dt, limit=spec.voltage_limit_v)
        self.k_vf = settings.velocity_feedforward / spec.velocity_capacity_m_s * spec.voltage_limit_v
        self.k_dp = settings.dp_gain
        w = 2 * math.pi * settings.dp_highpass_hz
        self.dp_filter = DigitalFilter.from_tf(ct.tf([1.0, 0.0], [1.0, w]), dt)
        #: what :func:`table_servo_step` takes
        self.kernel = (self.pid.kernel, self.dp_filter.kernel, np.array([self.k_vf, self.k_dp]))

    def step(self, x_ref: float, v_ref: float, x_meas: float, f_oil: float) -> float:
        """Valve command, V, from the reference, its velocity and the measurements."""
        return table_servo_step(self.kernel, x_ref, v_ref, x_meas, f_oil)


@njit
def table_servo_step(servo, x_ref: float, v_ref: float, x_meas: float, f_oil: float) -> float:
    """One step of a :class:`TableServo` (a kernel): valve command, V.

    Parameters
    ----------
    servo : tuple
        :attr:`TableServo.kernel`.
    x_ref, v_ref : float
        Displacement reference (m) and its velocity (m/s).
    x_meas : float
        Measured displacement, m.
    f_oil : float
        Measured oil-column force, N.
    """
    pid, dp_filter, c = servo
    return (pid_step(pid, x_ref - x_meas) + c[0] * v_ref
            - c[1] * filter_step(dp_filter, f_oil))
