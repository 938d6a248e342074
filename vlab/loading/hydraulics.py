"""Servo-hydraulic actuator: servo-valve, oil column and natural velocity feedback.

The model is the one of METHODS.md ("Servo-hydraulic actuator model")::

    τ_v ẋ_v = u/u_max − x_v                       (spool, normalised to ±1)
    Q = Q_max · x_v · sqrt(1 − sign(x_v)·P_L/P_s)  (valve flow, pressure drop)
    (V_t / 4β_e) Ṗ_L = Q − C_l P_L − A ẋ_p          (load pressure)
    F = A P_L

It is split between the two halves of the virtual lab so that the fast part is
integrated by MuJoCo at the physics step:

* Writing ``F = k_h (s − x_p)`` with the oil-column stiffness
  ``k_h = 4 β_e A² / V_t`` turns the pressure equation into ``ṡ = (Q − C_l P_L)/A``:
  ``s`` is the piston position the oil volume would give with a rigid
  specimen. MuJoCo holds ``s`` as the activation of an *integrator* actuator
  whose force is ``k_h·act − k_h·length`` (affine bias), so the oil column and
  the natural velocity feedback ``−A ẋ_p`` act at every physics substep on the
  real motion of the piston.
* The spool is a first-order lag stepped exactly over one control step with the
  D/A output held (zero-order hold); the flow, with its pressure-drop and
  leakage terms evaluated from the oil-column force at the start of the step, is
  the actuator's ``ctrl`` (the rate of ``s``) for the step. The hold costs the
  flow half a control step of lag, which is small against a valve time constant
  of a few milliseconds (documented, tested against the linear closed form).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from vlab.jit import njit


@dataclass(frozen=True)
class HydraulicActuatorSpec:
    """Parameters of one servo-hydraulic actuator (SI units).

    Attributes
    ----------
    piston_area_m2 : float
        Effective piston area A, m².
    oil_volume_m3 : float
        Total chamber volume V_t including hoses, m³.
    bulk_modulus_pa : float
        Effective bulk modulus β_e of the oil, Pa.
    supply_pressure_pa : float
        Supply pressure P_s, Pa; the force capacity is ``A·P_s``.
    rated_flow_m3_s : float
        Valve flow at full spool opening with no load, m³/s.
    valve_time_constant_s : float
        Spool time constant τ_v, s.
    leakage_m3_s_pa : float
        Leakage and pressure-flow coefficient K_c + C_l, m³/(s·Pa).
    stroke_m : float
        Stroke capacity (±), m.
    voltage_limit_v : float
        D/A output range of the servo-controller (±), V.
    """

    piston_area_m2: float
    oil_volume_m3: float
    bulk_modulus_pa: float
    supply_pressure_pa: float
    rated_flow_m3_s: float
    valve_time_constant_s: float
    leakage_m3_s_pa: float
    stroke_m: float
    voltage_limit_v: float = 10.0

    @classmethod
    def from_params(cls, p, prefix: str, leakage_m3_s_pa: float,
                    oil_volume_m3: float | None = None) -> "HydraulicActuatorSpec":
        """An actuator from a preset's parameters.

        Reads ``PREFIX.piston_area``, ``PREFIX.rated_flow``, ``PREFIX.stroke`` (and
        ``PREFIX.oil_volume`` unless ``oil_volume_m3`` is given) and the shared
        ``hydraulics.bulk_modulus``, ``hydraulics.supply_pressure``,
        ``hydraulics.valve_time_constant``.

        Parameters
        ----------
        p : vlab.params.ParamSet
            The preset's parameter values.
        prefix : str
            The actuator's key prefix (``table``, ``force`` …).
        leakage_m3_s_pa : float
            Leakage coefficient, m³/(s·Pa).
        oil_volume_m3 : float, optional
            Chamber volume, m³, when it is not a parameter.
        """
        return cls(piston_area_m2=p[f"{prefix}.piston_area"],
                   oil_volume_m3=p[f"{prefix}.oil_volume"] if oil_volume_m3 is None else oil_volume_m3,
                   bulk_modulus_pa=p["hydraulics.bulk_modulus"],
                   supply_pressure_pa=p["hydraulics.supply_pressure"],
                   rated_flow_m3_s=p[f"{prefix}.rated_flow"],
                   valve_time_constant_s=p["hydraulics.valve_time_constant"],
                   leakage_m3_s_pa=leakage_m3_s_pa, stroke_m=p[f"{prefix}.stroke"])

    @property
    def oil_stiffness_n_m(self) -> float:
        """Oil-column stiffness ``k_h = 4 β_e A² / V_t``, N/m."""
        return 4.0 * self.bulk_modulus_pa * self.piston_area_m2 ** 2 / self.oil_volume_m3

    @property
    def force_capacity_n(self) -> float:
        """Largest force the actuator can hold, ``A·P_s``, N."""
        return self.piston_area_m2 * self.supply_pressure_pa

    @property
    def velocity_capacity_m_s(self) -> float:
        """Piston speed at rated flow, ``Q_max/A``, m/s."""
        return self.rated_flow_m3_s / self.piston_area_m2

    def add_to_spec(self, spec: mujoco.MjSpec, name: str, target: str, on_tendon: bool) -> None:
        """Add the oil column of this actuator to a MuJoCo model being built.

        Parameters
        ----------
        spec : mujoco.MjSpec
            The model under construction.
        name : str
            Actuator name.
        target : str
            The joint or tendon whose length is the piston position x_p.
        on_tendon : bool
            ``True`` when ``target`` is a tendon.
        """
        k_h = self.oil_stiffness_n_m
        act = spec.add_actuator(name=name, target=target,
                                trntype=mujoco.mjtTrn.mjTRN_TENDON if on_tendon
                                else mujoco.mjtTrn.mjTRN_JOINT)
        act.dyntype = mujoco.mjtDyn.mjDYN_INTEGRATOR
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        gain = [0.0] * 10
        gain[0] = k_h
        act.gainprm = gain
        bias = [0.0] * 10
        bias[1] = -k_h
        act.biasprm = bias
        act.ctrllimited = False


def add_ram_through_load_cell(spec: mujoco.MjSpec, floor, actuator: HydraulicActuatorSpec,
                              name: str, chain: tuple[str, ...], load_cell_stiffness: float,
                              ram_mass: float, x: float, length: float, radius: float) -> None:
    """A force actuator on a reaction frame pushing on ``floor`` through a load cell.

    The ram is a body on a stiff slide joint ``load_cell`` (2 % damped) under
    ``floor``; its absolute position — the slide joints ``chain`` from the
    ground up to ``floor``, plus the load cell — is the tendon ``NAME_piston``,
    on which the actuator's oil column acts (:meth:`HydraulicActuatorSpec.add_to_spec`).
    The load-cell force is ``load_cell_stiffness`` times the joint's position.

    Parameters
    ----------
    spec : mujoco.MjSpec
        The model under construction.
    floor : mujoco.MjsBody
        The body the ram pushes on.
    actuator : HydraulicActuatorSpec
        The actuator's hydraulics.
    name : str
        Actuator name (the tendon is ``NAME_piston``).
    chain : tuple of str
        Slide joints from the ground to ``floor``.
    load_cell_stiffness : float
        N/m.
    ram_mass : float
        kg.
    x, length, radius : float
        Where the ram starts on the floor, its length and radius, m (drawing only).
    """
    ram = floor.add_body(name="ram", pos=[x, 0, 0])
    ram.add_joint(name="load_cell", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0],
                  stiffness=load_cell_stiffness,
                  damping=2 * 0.02 * math.sqrt(load_cell_stiffness * ram_mass))
    ram.add_geom(name="ram", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[radius, 0, 0],
                 fromto=[0.02, 0, 0, length, 0, 0], mass=ram_mass, rgba=[0.7, 0.7, 0.75, 1],
                 contype=0, conaffinity=0)
    piston = spec.add_tendon(name=f"{name}_piston")
    for joint in (*chain, "load_cell"):
        piston.wrap_joint(joint, 1.0)
    actuator.add_to_spec(spec, name, f"{name}_piston", on_tendon=True)


class ServoValve:
    """The Python-side state of one actuator: spool position and flow.

    The arithmetic is the kernel :func:`servo_valve_flow`; :attr:`kernel` is
    what it takes (coefficients and the spool state, in arrays).

    Parameters
    ----------
    spec : HydraulicActuatorSpec
        Actuator parameters.
    dt : float
        Control step, s (the D/A hold interval).
    """

    def __init__(self, spec: HydraulicActuatorSpec, dt: float):
        self.spec = spec
        self.dt = dt
        tau = spec.valve_time_constant_s
        decay = math.exp(-dt / tau)
        # [D/A limit V, 1/limit, mean of (x_v − x_ss) over the step per unit offset, decay,
        #  1/area, 1/supply pressure, rated flow m³/s, leakage m³/(s·Pa)]
        self._coef = np.array([spec.voltage_limit_v, 1.0 / spec.voltage_limit_v,
                               tau / dt * (1.0 - decay), decay, 1.0 / spec.piston_area_m2,
                               1.0 / spec.supply_pressure_pa, spec.rated_flow_m3_s,
                               spec.leakage_m3_s_pa])
        #: the spool position (element 0) as an array, for compiled kernels (watchdogs)
        self.spool_state = self._state = np.zeros(1)
        #: what :func:`servo_valve_flow` takes
        self.kernel = (self._coef, self._state)

    @property
    def spool(self) -> float:
        """Spool position, fraction of full opening."""
        return float(self._state[0])

    @spool.setter
    def spool(self, value: float) -> None:
        self._state[0] = value

    def reset(self) -> None:
        """Close the valve."""
        self._state[0] = 0.0

    def flow_rate(self, voltage: float, force: float) -> float:
        """Advance the spool over one step; return ``ṡ`` for the step, m/s.

        Parameters
        ----------
        voltage : float
            Servo-valve command held over the step, V (clipped to the D/A range).
        force : float
            Oil-column force ``A·P_L`` at the start of the step, N.
        """
        return servo_valve_flow(self.kernel, voltage, force)


@njit
def servo_valve_flow(valve, voltage: float, force: float) -> float:
    """One step of a servo-valve (a kernel): the spool's first-order lag, then the flow.

    Parameters
    ----------
    valve : tuple
        :attr:`ServoValve.kernel`; its spool state is advanced.
    voltage : float
        Command held over the step, V (clipped to the D/A range).
    force : float
        Oil-column force ``A·P_L`` at the start of the step, N.

    Returns
    -------
    float
        Piston velocity the mean flow over the step drives, m/s.
    """
    c, state = valve
    umax = c[0]
    if voltage > umax:
        voltage = umax
    elif voltage < -umax:
        voltage = -umax
    x_ss = voltage * c[1]
    x0 = state[0]
    x_mean = x_ss + (x0 - x_ss) * c[2]
    state[0] = x_ss + (x0 - x_ss) * c[3]
    p_load = force * c[4]
    drop = 1.0 - (p_load if x_mean >= 0.0 else -p_load) * c[5]
    if drop < 0.0:
        drop = 0.0
    q = c[6] * x_mean * math.sqrt(drop) - c[7] * p_load
    return q * c[4]
