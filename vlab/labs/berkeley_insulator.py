"""berkeley-insulator: RTHS of a 230-kV porcelain insulator post on a shake table (seed 003).

The physical half is one insulator post (the jaw post of a vertical-break
disconnect switch, open blade) bolted through a load cell to the 1.22 m ×
1.22 m UC-Berkeley table: a steel platform on rollers, held down against
overturning, driven by one 111.2 kN, ±127 mm, 889 mm/s actuator. The
computational half is the SDOF support structure under the insulator,
``m ü + c u̇ + k u − f = −m ü_g`` (k = 9.63 kN/mm, m = 2.63 t, ζ = 1 %,
T = 0.104 s), integrated by explicit Newmark (central difference) at 1 ms;
every millisecond the table is commanded to the support top's absolute
displacement ``u_g + u`` and the load cell's force ``f`` (the force the
insulator exerts on the support top, its inertia and damping included) goes
back into the equation (:class:`vlab.hybrid.displacement_partition.DisplacementPartition`).

Insulator model *(choice, LABS.md: tuned to ≈ 5 Hz)*: a 2.29 m post (the
height of a 230-kV station post), 150 kg of porcelain with sheds spread over
its height, a 25 kg jaw-contact fitting at the top and a 20 kg base flange
above the load cell. The porcelain core (⌀ 0.14 m, E = 100 GPa, aluminous
porcelain) is a chain of rigid segments joined by hinges of stiffness
``EI/ℓ`` (ℓ the segment length); the cemented base flange is a rotational
spring whose stiffness is solved so that the first fixed-base frequency of
the MuJoCo model is ``insulator.frequency_hz`` (5.13 Hz, the frequency the seed
identified in RTHS). The porcelain alone would be about 15 Hz: the base
connection is what makes a post this flexible. Damping: a dashpot at the
flange solved for ``insulator.damping_ratio`` in the first mode, the segment
hinges stiffness-proportional (the same ratio at the rod's own bending
frequency). Strain gauges on the two faces of the base (±x): ``ε = ±M·c/(E·I)``
with ``M`` the bending moment at the base (a MuJoCo torque sensor at the
flange hinge) and ``c`` the core radius. Failure strain 800 µε *(choice)*:
the strain at the base under the 8.9 kN (2000 lbf) rated cantilever load at
the top, as a pull-over test would find it.

Table hardware *(choice, within the seed's figures)*: 700 kg platform,
rollers with 2 kN·s/m viscous and 1 kN Coulomb friction, piston area
``111.2 kN / 21 MPa``, rated flow ``0.889 m/s × area``, 2.5 l oil column
(≈ 42 Hz with the insulator), 1.6 ms servo-valve. Two table controllers:

* ``table.control=displacement`` — PID on the LVDT with differential-pressure
  stabilisation (:class:`vlab.loading.servo.TableServo`), the seed's set-up;
  its delay is compensated by the feed-forward error compensator identified
  on the bare table (``--compensator feedforward-error``, the default);
* ``table.control=tvc`` — three-variable control
  (:class:`vlab.loading.tvc.ThreeVariableController`).

The reference is a *virtual conventional shake-table test*
(:func:`conventional_test`): the same MuJoCo insulator on a physical MuJoCo
support (slide joint with the support's m, k, c) on an ideal table driven by
the same ground motion (``reference.*``). ``reference_target.*`` is the exact
response of the linearised whole model (:func:`linear_reference`).

Motion: the seed used a Landers-based record matched to the IEEE 693 RRS. The
default here is ``synthetic:ieee693`` (High level, 2 %) matched from 1 Hz
(``f_min=1``), scaled to the 0.5 g ZPA: matched from 0.3 Hz its ground
displacement is 0.23–1 m, far beyond the ±127 mm stroke, while from 1 Hz it is
≈ 0.06 m (≈ 0.045 m after the table's 0.2 Hz high-pass) and every frequency
that matters here (support 1.9–10 Hz, insulator 5 Hz) is still matched.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.feedforward_error import FeedforwardError
from vlab.errors import InputError
from vlab.hybrid.displacement_partition import DisplacementPartition
from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure, damped_modes
from vlab.loading.hydraulics import HydraulicActuatorSpec, ServoValve
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import Sensor, SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab.loading.tvc import ReferenceGenerator, ThreeVariableController, TVCSettings
from vlab.params import Param, ParamSet
from vlab.specimen import Specimen, substeps_per_control_step

G = 9.80665
#: default support frequency: k = 9.63 kN/mm with m = 2.63 t (T = 0.104 s)
F_SUPPORT = math.sqrt(9.63e6 / 2630.0) / (2 * math.pi)

PARAMS = (
    Param("support.mass", 2630.0, "kg", "mass of the SDOF support structure (computed)", minimum=1.0),
    Param("support.frequency_hz", round(F_SUPPORT, 4), "Hz",
          "support frequency; k = m(2πf)² (default: k = 9.63 kN/mm, T = 0.104 s)",
          minimum=0.1, maximum=50.0),
    Param("support.damping_ratio", 0.01, "-", "support damping ratio (c = 2ζ√(km))",
          minimum=0.0, maximum=0.5),
    Param("loop.rate_hz", 1000.0, "Hz", "control (loop) rate; 1000, 1024, 2048, 4096 …",
          minimum=100.0, maximum=20000.0),
    Param("loop.dt_physics_s", 0.0, "s",
          "MuJoCo physics step; must divide the control step (0: control step / 5)", minimum=0.0),
    Param("substructure.integrator", "central-difference", "-",
          "integrator of the support (seed: explicit Newmark)",
          choices=("central-difference", "cr", "kr-alpha", "exact", "rk4")),
    Param("insulator.height", 2.29, "m", "height of the porcelain post", minimum=0.2, maximum=10.0),
    Param("insulator.mass", 150.0, "kg", "porcelain mass (sheds included), spread over the height",
          minimum=1.0),
    Param("insulator.top_mass", 25.0, "kg", "jaw-contact fitting at the top", minimum=0.0),
    Param("insulator.flange_mass", 20.0, "kg", "base flange above the load cell", minimum=0.1),
    Param("insulator.segments", 5, "-", "rigid segments of the porcelain chain", minimum=2,
          maximum=20),
    Param("insulator.core_diameter", 0.14, "m", "diameter of the porcelain core at the gauges",
          minimum=0.01),
    Param("insulator.youngs_modulus", 1.0e11, "Pa", "Young's modulus of the porcelain",
          minimum=1e8),
    Param("insulator.frequency_hz", 5.13, "Hz", "first fixed-base frequency (sets the flange "
          "stiffness; seed: 5.13 Hz in RTHS)", minimum=0.5, maximum=50.0),
    Param("insulator.damping_ratio", 0.02, "-", "first-mode damping ratio of the post",
          minimum=0.0, maximum=0.3),
    Param("insulator.failure_strain", 8.0e-4, "-", "failure strain of the porcelain at the base "
          "(pull-over test)", minimum=1e-6),
    Param("table.control", "displacement", "-", "table servo-controller: PID on displacement "
          "(seed) or three-variable control", choices=("displacement", "tvc")),
    Param("table.platform_mass", 700.0, "kg", "platform mass (1.22 m × 1.22 m steel)", minimum=1.0),
    Param("table.roller_damping", 2000.0, "N·s/m", "viscous friction of the rollers", minimum=0.0),
    Param("table.friction", 1000.0, "N", "Coulomb friction of rollers and actuator seals",
          minimum=0.0),
    Param("table.force_capacity", 111.2e3, "N", "actuator force capacity (area × supply pressure)",
          minimum=1.0),
    Param("table.stroke", 0.127, "m", "actuator stroke (±)", minimum=1e-3),
    Param("table.velocity_capacity", 0.889, "m/s", "actuator velocity at rated valve flow",
          minimum=1e-3),
    Param("table.oil_volume", 2.5e-3, "m³", "actuator chamber volume including hoses", minimum=1e-6),
    Param("table.highpass_hz", 0.2, "Hz", "high-pass of the ground part of the table's "
          "displacement target", minimum=0.01, maximum=2.0),
    Param("table.kp", 1000.0, "V/m", "displacement control: proportional gain", minimum=0.0),
    Param("table.ki", 0.0, "V/(m·s)", "displacement control: integral gain", minimum=0.0),
    Param("table.kd", 0.0, "V·s/m", "displacement control: derivative gain", minimum=0.0),
    Param("table.velocity_feedforward", 0.0, "-", "displacement control: fraction of the "
          "reference velocity fed forward (0: PID only)", minimum=0.0, maximum=1.5),
    Param("table.dp_gain", 6.0e-5, "V/N", "differential-pressure feedback (both controllers)",
          minimum=0.0),
    Param("table.dp_highpass_hz", 0.5, "Hz", "high-pass of the differential-pressure feedback",
          minimum=0.0),
    Param("table.tvc_kd", 1000.0, "V/m", "TVC displacement gain", minimum=0.0),
    Param("table.tvc_kv", 5.0, "V·s/m", "TVC velocity gain", minimum=0.0),
    Param("table.tvc_ka", 0.0, "V·s²/m", "TVC acceleration gain", minimum=0.0),
    Param("table.tvc_velocity_feedforward", 1.0, "-", "TVC velocity feed-forward, fraction of "
          "the valve's inverse velocity gain", minimum=0.0, maximum=1.5),
    Param("table.tvc_lead_s", 0.0021, "s", "TVC acceleration feed-forward as a lead time "
          "(valve time constant + half a step)", minimum=0.0, maximum=0.1),
    Param("table.tvc_velocity_crossover_hz", 5.0, "Hz", "TVC velocity estimate: LVDT below, "
          "accelerometer above", minimum=0.1),
    Param("hydraulics.supply_pressure", 21.0e6, "Pa", "supply pressure", minimum=1e5),
    Param("hydraulics.bulk_modulus", 1.4e9, "Pa", "effective bulk modulus of the oil", minimum=1e7),
    Param("hydraulics.valve_time_constant", 0.0016, "s", "servo-valve time constant",
          minimum=1e-5),
    Param("sensors.acc_noise", 0.02, "m/s²", "accelerometer noise RMS", minimum=0.0),
    Param("sensors.force_noise", 5.0, "N", "load-cell noise RMS", minimum=0.0),
    Param("sensors.lvdt_noise", 5.0e-6, "m", "LVDT noise RMS", minimum=0.0),
    Param("sensors.strain_noise", 1.0e-6, "-", "strain-gauge noise RMS", minimum=0.0),
    Param("sensors.adc_bits", 16, "bit", "A/D resolution over each sensor's range",
          minimum=8, maximum=32),
)

ACTUATORS = ("table",)
OUTPUTS = ("support.disp", "support.abs_acc", "insulator.top_abs_acc", "insulator.base_strain",
           "insulator.base_force")
#: what each named output is (``vlab describe``)
OUTPUT_MEANINGS = {
    "support.disp": "support-top displacement relative to the ground, m (RTHS: computed)",
    "support.abs_acc": "support-top absolute acceleration, m/s² (RTHS: computed ü + ü_g)",
    "insulator.top_abs_acc": "accelerometer at the insulator top, m/s² (RTHS: measured)",
    "insulator.base_strain": "strain gauge on the −x face of the base (tension +), - "
                             "(RTHS: measured; the +x gauge reads the opposite)",
    "insulator.base_force": "horizontal force of the insulator on the support top, N "
                            "(RTHS: load cell, inertia and damping included)",
}
SENSORS = ("table.lvdt", "table.acc", "table.dp_force", "insulator.load_cell",
           "insulator.top_acc", "insulator.strain_a", "insulator.strain_b")

FLANGE_THICKNESS = 0.03
PLATFORM_HALF = (0.61, 0.61, 0.075)
SUPPORT_HEIGHT = 2.4
HOLDDOWN_ARM = 1.0          # m between the two hold-down beams' lines of action


# --------------------------------------------------------------------------------------
# parameters → models
def loop_steps(p: ParamSet) -> tuple[float, float]:
    """Control step and physics step, s."""
    dt = 1.0 / p["loop.rate_hz"]
    dtp = p["loop.dt_physics_s"] or dt / 5
    return dt, dtp


def support_structure(p: ParamSet) -> LinearStructure:
    """The SDOF support structure (computational substructure).

    Returns
    -------
    LinearStructure
        ``m``, ``c = 2ζ√(km)``, ``k = m(2πf)²``; one DOF named ``support``.
    """
    m = p["support.mass"]
    k = m * (2 * math.pi * p["support.frequency_hz"]) ** 2
    c = 2 * p["support.damping_ratio"] * math.sqrt(k * m)
    return LinearStructure([[m]], [[c]], [[k]], dof_names=("support",))


def actuator_specs(p: ParamSet) -> tuple[HydraulicActuatorSpec]:
    """The table actuator (one channel, ``table``)."""
    area = p["table.force_capacity"] / p["hydraulics.supply_pressure"]
    return (HydraulicActuatorSpec(
        piston_area_m2=area, oil_volume_m3=p["table.oil_volume"],
        bulk_modulus_pa=p["hydraulics.bulk_modulus"],
        supply_pressure_pa=p["hydraulics.supply_pressure"],
        rated_flow_m3_s=p["table.velocity_capacity"] * area,
        valve_time_constant_s=p["hydraulics.valve_time_constant"],
        leakage_m3_s_pa=2e-12, stroke_m=p["table.stroke"]),)


@dataclass(frozen=True)
class InsulatorDesign:
    """The insulator's chain model, derived from the parameters.

    Attributes
    ----------
    height : float
        Post height, m.
    n_segments : int
        Rigid porcelain segments.
    segment_length, segment_mass : float
        m, kg.
    top_mass, flange_mass : float
        kg.
    core_radius : float
        Radius of the porcelain core at the gauges, m (``c`` of ``M·c/(EI)``).
    ei : float
        Flexural rigidity of the core, N·m².
    hinge_stiffness : float
        ``EI/ℓ`` of the joints between segments, N·m/rad.
    hinge_damping : float
        Dashpot of those joints, N·m·s/rad.
    flange_stiffness, flange_damping : float
        The base flange's rotational spring (N·m/rad, ``inf``: rigid) and
        dashpot (N·m·s/rad).
    base_stiffness : float
        The base hinge: the flange in series with the porcelain's lowest half
        segment, ``1/(1/k_f + ℓ/(2EI))``, N·m/rad.
    frequency_hz, damping_ratio : float
        First fixed-base mode of the linearised MuJoCo model.
    rod_frequency_hz : float
        First frequency of the porcelain chain on a rigid flange, Hz.
    omega_max : float
        Largest undamped circular frequency of the chain, rad/s.
    """

    height: float
    n_segments: int
    segment_length: float
    segment_mass: float
    top_mass: float
    flange_mass: float
    core_radius: float
    ei: float
    hinge_stiffness: float
    hinge_damping: float
    flange_stiffness: float
    flange_damping: float
    base_stiffness: float = 0.0
    frequency_hz: float = 0.0
    damping_ratio: float = 0.0
    rod_frequency_hz: float = 0.0
    omega_max: float = 0.0

    @property
    def total_mass(self) -> float:
        """Mass above the load cell, kg."""
        return self.segment_mass * self.n_segments + self.top_mass + self.flange_mass

    @property
    def strain_per_moment(self) -> float:
        """``c/(EI)``: strain per N·m of base bending moment."""
        return self.core_radius / self.ei


def _add_insulator(spec: mujoco.MjSpec, parent, z0: float, d: InsulatorDesign) -> None:
    """Add flange, porcelain chain, top fitting and the insulator's sensors under ``parent``."""
    cyl, S, OBJ = mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtSensor, mujoco.mjtObj
    porcelain = [0.55, 0.33, 0.22, 1]
    base = parent.add_body(name="insulator_base", pos=[0, 0, z0])
    base.add_geom(name="flange", type=cyl, size=[0.16, FLANGE_THICKNESS / 2, 0],
                  pos=[0, 0, FLANGE_THICKNESS / 2], mass=d.flange_mass, rgba=[0.5, 0.5, 0.52, 1],
                  contype=0, conaffinity=0)
    base.add_site(name="load_cell")
    body, z = base, FLANGE_THICKNESS
    r_geom = 1.4 * d.core_radius     # sheds: the mass sits a little outside the core
    ell = d.segment_length
    for i in range(d.n_segments):
        body = body.add_body(name=f"insulator_seg{i + 1}", pos=[0, 0, z])
        flange = i == 0
        body.add_joint(name=f"insulator_h{i + 1}", type=mujoco.mjtJoint.mjJNT_HINGE,
                       axis=[0, 1, 0],
                       stiffness=d.base_stiffness if flange else d.hinge_stiffness,
                       damping=d.flange_damping if flange else d.hinge_damping)
        body.add_geom(type=cyl, fromto=[0, 0, 0, 0, 0, ell], size=[r_geom, 0, 0],
                      mass=d.segment_mass, rgba=porcelain, contype=0, conaffinity=0)
        for j in range(1, 4):   # sheds, drawn only
            body.add_geom(type=cyl, size=[r_geom * 1.45, 0.008, 0], pos=[0, 0, ell * j / 4],
                          mass=0.0, rgba=porcelain, contype=0, conaffinity=0, group=1)
        if flange:
            body.add_site(name="base_gauge")
        z = ell
    if d.top_mass > 0:
        body.add_geom(name="jaw", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.12, 0.06, 0.05],
                      pos=[0, 0, ell + 0.05], mass=d.top_mass, rgba=[0.75, 0.75, 0.78, 1],
                      contype=0, conaffinity=0)
    body.add_site(name="insulator_top", pos=[0, 0, ell])
    spec.add_sensor(name="load_cell", type=S.mjSENS_FORCE, objtype=OBJ.mjOBJ_SITE,
                    objname="load_cell")
    spec.add_sensor(name="base_moment", type=S.mjSENS_TORQUE, objtype=OBJ.mjOBJ_SITE,
                    objname="base_gauge")
    spec.add_sensor(name="top_acc", type=S.mjSENS_ACCELEROMETER, objtype=OBJ.mjOBJ_SITE,
                    objname="insulator_top")


def _base_spec(name: str) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1],
                            rgba=[0.85, 0.85, 0.85, 1], contype=0, conaffinity=0)
    return spec


def _fixed_base_spec(d: InsulatorDesign, gravity: bool = True) -> mujoco.MjSpec:
    """The insulator alone on a rigid base (the table frame)."""
    spec = _base_spec("berkeley-insulator-fixed-base")
    if not gravity:
        spec.option.gravity = [0, 0, 0]
    _add_insulator(spec, spec.worldbody, 0.0, d)
    return spec


def _chain_matrices(d: InsulatorDesign, gravity: bool = True):
    """Mass matrix and gravity stiffness of the fixed-base chain (hinge springs excluded)."""
    model = _fixed_base_spec(d, gravity).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    n = model.nv
    M = np.zeros((n, n))
    mujoco.mj_fullM(model, data, M)
    Kg = np.zeros((n, n))
    eps = 1e-6
    for j in range(n):
        for sgn in (1.0, -1.0):
            data.qpos[:] = 0.0
            data.qpos[j] = sgn * eps
            mujoco.mj_forward(model, data)
            Kg[:, j] += sgn * data.qfrc_bias / (2 * eps)
    data.qpos[:] = 0.0
    return M, 0.5 * (Kg + Kg.T)


def _freqs(M, K) -> np.ndarray:
    import scipy.linalg
    lam = scipy.linalg.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.maximum(lam, 0.0))


def design_insulator(height: float, mass: float, top_mass: float, flange_mass: float,
                     segments: int, core_diameter: float, youngs_modulus: float,
                     frequency_hz: float | None, damping_ratio: float,
                     flange_stiffness: float | None = None, gravity: bool = True) -> InsulatorDesign:
    """Build the insulator's chain model and tune its base flange.

    Parameters
    ----------
    height, mass, top_mass, flange_mass : float
        m, kg, kg, kg.
    segments : int
        Rigid segments of the porcelain.
    core_diameter : float
        Porcelain core diameter, m (solid circular section).
    youngs_modulus : float
        Pa.
    frequency_hz : float or None
        Wanted first fixed-base frequency, Hz; the flange's rotational
        stiffness is solved for it. None: use ``flange_stiffness``.
    damping_ratio : float
        First-mode damping ratio (flange dashpot) and the ratio of the rod's
        own bending mode (hinge dashpots, stiffness-proportional).
    flange_stiffness : float or None, optional
        Base rotational stiffness, N·m/rad, when ``frequency_hz`` is None
        (``math.inf``: a rigid base, the porcelain alone).
    gravity : bool, optional
        Include the weight's (P-Δ) stiffness.

    Returns
    -------
    InsulatorDesign

    Raises
    ------
    InputError
        When the porcelain alone is not stiffer than the wanted frequency.
    """
    n = int(segments)
    if n < 2:
        raise InputError(f"insulator.segments={segments!r}: expected at least 2")
    ell = height / n
    r = core_diameter / 2
    ei = youngs_modulus * math.pi * core_diameter ** 4 / 64
    k_h = ei / ell
    proto = InsulatorDesign(height, n, ell, mass / n, top_mass, flange_mass, r, ei, k_h, 0.0,
                            math.inf, 0.0)
    M, Kg = _chain_matrices(proto, gravity)

    def k_base(kf):   # the flange in series with the porcelain's lowest half segment
        return 2 * k_h if math.isinf(kf) else 1.0 / (1.0 / kf + 0.5 / k_h)

    def K_of(kf):
        return Kg + np.diag([k_base(kf)] + [k_h] * (n - 1))

    w_rod = _freqs(M, K_of(math.inf))
    f_rod = w_rod[0] / (2 * math.pi)
    if frequency_hz is not None:
        if not frequency_hz < 0.999 * f_rod:
            raise InputError(f"insulator.frequency_hz={frequency_hz:g} Hz: the porcelain chain "
                             f"alone (rigid flange) is {f_rod:.3g} Hz; ask for less or stiffen it "
                             "(insulator.core_diameter, insulator.youngs_modulus)")
        from scipy.optimize import brentq

        def gap(logk):
            return _freqs(M, K_of(math.exp(logk)))[0] / (2 * math.pi) - frequency_hz
        lo, hi = math.log(k_h) - 2.0, math.log(k_h) + 2.0
        while gap(lo) > 0:
            lo -= 2.0
        while gap(hi) < 0:
            hi += 2.0
        kf = math.exp(brentq(gap, lo, hi, xtol=1e-13, rtol=1e-13))
    else:
        kf = math.inf if flange_stiffness is None else float(flange_stiffness)
    K = K_of(kf)
    # rod hinges: stiffness-proportional, ζ at the rod's own first bending frequency
    beta = 2 * damping_ratio / w_rod[0]
    c_h = float(beta * k_h)
    w = _freqs(M, K)

    def zeta_of(cf):
        _f, z = damped_modes(M, np.diag([cf] + [c_h] * (n - 1)), K)
        return float(z[0])
    cf = 0.0
    if damping_ratio > 0 and zeta_of(0.0) < damping_ratio:
        from scipy.optimize import brentq
        hi = 2 * damping_ratio * k_base(kf) / w[0]
        while zeta_of(hi) < damping_ratio:
            hi *= 2
        cf = brentq(lambda c: zeta_of(c) - damping_ratio, 0.0, hi, xtol=1e-10 * hi)
    _f, z = damped_modes(M, np.diag([cf] + [c_h] * (n - 1)), K)
    return InsulatorDesign(height, n, ell, mass / n, top_mass, flange_mass, r, ei, k_h, c_h, kf,
                           cf, base_stiffness=k_base(kf), frequency_hz=float(w[0] / (2 * math.pi)),
                           damping_ratio=float(z[0]), rod_frequency_hz=float(f_rod),
                           omega_max=float(w[-1]))


_INSULATOR_KEYS = ("insulator.height", "insulator.mass", "insulator.top_mass",
                   "insulator.flange_mass", "insulator.segments", "insulator.core_diameter",
                   "insulator.youngs_modulus", "insulator.frequency_hz",
                   "insulator.damping_ratio")


@functools.lru_cache(maxsize=32)
def _design_cached(values: tuple) -> InsulatorDesign:
    return design_insulator(*values)


def insulator_design(p: ParamSet) -> InsulatorDesign:
    """The insulator model of the preset parameters (cached)."""
    return _design_cached(tuple(p[k] for k in _INSULATOR_KEYS))


def _check_physics_step(p: ParamSet, d: InsulatorDesign) -> None:
    _dt, dtp = loop_steps(p)
    if d.omega_max * dtp > 1.5:
        raise InputError(f"loop.dt_physics_s={dtp:g} s is too long for the insulator chain (its "
                         f"highest frequency {d.omega_max / (2 * math.pi):.0f} Hz needs ω·Δt ≤ 1.5): "
                         f"use at most {1.5 / d.omega_max:.2g} s or fewer insulator.segments")


def build_physical(p: ParamSet, ideal: bool = False, specimen: bool = True) -> mujoco.MjSpec:
    """The MuJoCo model of the physical half, built with MjSpec from the parameters.

    Realistic: the table platform on a slide joint (roller friction; the slide
    joint is the hold-down: it takes the overturning moment, reported by a
    torque sensor), the actuator's oil column, and on the platform the load
    cell, flange and porcelain chain. Ideal: the insulator alone in the
    table's frame (the ideal table imposes its acceleration exactly, through
    the frame's apparent gravity).

    Parameters
    ----------
    p : ParamSet
    ideal : bool, optional
        The ideal loading system's model.
    specimen : bool, optional
        False: the bare table (for the feed-forward error identification).

    Returns
    -------
    mujoco.MjSpec
    """
    d = insulator_design(p)
    if ideal:
        return _fixed_base_spec(d)
    spec = _base_spec("berkeley-insulator" if specimen else "berkeley-bare-table")
    S, OBJ, box = mujoco.mjtSensor, mujoco.mjtObj, mujoco.mjtGeom.mjGEOM_BOX
    hx, hy, hz = PLATFORM_HALF
    world = spec.worldbody
    table = world.add_body(name="table", pos=[0, 0, 0.1 + hz])
    table.add_joint(name="table", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0],
                    damping=p["table.roller_damping"], frictionloss=p["table.friction"])
    table.add_geom(name="platform", type=box, size=[hx, hy, hz], mass=p["table.platform_mass"],
                   rgba=[0.3, 0.35, 0.45, 1], contype=0, conaffinity=0)
    table.add_site(name="table_acc", pos=[0, 0, hz])
    table.add_site(name="platform")
    for sy in (-1, 1):   # hold-down beams over the platform's edges, and rollers
        world.add_geom(type=box, size=[hx + 0.25, 0.05, 0.04], pos=[0, sy * (hy + 0.02), 0.1 + 2 * hz + 0.05],
                       rgba=[0.25, 0.25, 0.28, 1], contype=0, conaffinity=0)
        world.add_geom(type=box, size=[hx + 0.3, 0.08, 0.05], pos=[0, sy * (hy - 0.1), 0.05],
                       rgba=[0.4, 0.4, 0.4, 1], contype=0, conaffinity=0)
    world.add_geom(name="reaction_block", type=box, size=[0.15, 0.4, 0.3], pos=[-hx - 0.75, 0, 0.3],
                   rgba=[0.4, 0.4, 0.4, 1], contype=0, conaffinity=0)
    table.add_geom(name="actuator", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.06, 0, 0],
                   fromto=[-hx - 0.6, 0, 0, -hx, 0, 0], mass=0.0, rgba=[0.7, 0.7, 0.75, 1],
                   contype=0, conaffinity=0)
    if specimen:
        _add_insulator(spec, table, hz, d)
    (act,) = actuator_specs(p)
    act.add_to_spec(spec, "table", "table", on_tendon=False)
    spec.add_sensor(name="table_lvdt", type=S.mjSENS_JOINTPOS, objtype=OBJ.mjOBJ_JOINT,
                    objname="table")
    spec.add_sensor(name="table_acc", type=S.mjSENS_ACCELEROMETER, objtype=OBJ.mjOBJ_SITE,
                    objname="table_acc")
    spec.add_sensor(name="table_dp", type=S.mjSENS_ACTUATORFRC, objtype=OBJ.mjOBJ_ACTUATOR,
                    objname="table")
    spec.add_sensor(name="holddown", type=S.mjSENS_TORQUE, objtype=OBJ.mjOBJ_SITE,
                    objname="platform")
    return spec


def build_conventional(p: ParamSet) -> mujoco.MjSpec:
    """The virtual conventional shake-table test: insulator on a physical SDOF support.

    The support is a body on a slide joint with the support's mass, stiffness
    and damping (the same as the computational substructure's); the insulator
    is the same model as in the RTHS. The model is in the frame of an ideal
    table: the ground acceleration acts through the apparent gravity.
    """
    d = insulator_design(p)
    s = support_structure(p)
    spec = _base_spec("berkeley-insulator-cst")
    S, OBJ, box = mujoco.mjtSensor, mujoco.mjtObj, mujoco.mjtGeom.mjGEOM_BOX
    sup = spec.worldbody.add_body(name="support", pos=[0, 0, SUPPORT_HEIGHT])
    sup.add_joint(name="support", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0],
                  stiffness=float(s.K[0, 0]), damping=float(s.C[0, 0]))
    sup.add_geom(name="support_top", type=box, size=[0.3, 0.3, 0.05], mass=float(s.M[0, 0]),
                 rgba=[0.35, 0.45, 0.35, 1], contype=0, conaffinity=0)
    sup.add_geom(name="support_column", type=box, size=[0.1, 0.1, SUPPORT_HEIGHT / 2],
                 pos=[0, 0, -SUPPORT_HEIGHT / 2], mass=0.0, rgba=[0.35, 0.45, 0.35, 1],
                 contype=0, conaffinity=0)
    sup.add_site(name="support_acc", pos=[0, 0, 0.05])
    _add_insulator(spec, sup, 0.05, d)
    spec.add_sensor(name="support_acc", type=S.mjSENS_ACCELEROMETER, objtype=OBJ.mjOBJ_SITE,
                    objname="support_acc")
    spec.add_sensor(name="support_lvdt", type=S.mjSENS_JOINTPOS, objtype=OBJ.mjOBJ_JOINT,
                    objname="support")
    return spec


# --------------------------------------------------------------------------------------
# sensors, table rig and loading systems
def sensors(p: ParamSet, ideal: bool, specimen: bool = True) -> list[Sensor]:
    """The DAQ channels.

    Table (realistic only): LVDT, accelerometer, differential pressure as
    force. Insulator: the base load cell (force of the table on the
    insulator), the top accelerometer and the two base strain gauges
    (``strain_a`` on the −x face, ``strain_b`` on the +x face), each
    ``∓τ_y·c/(EI)`` from the torque at the flange hinge.
    """
    q = 2.0 ** -(p["sensors.adc_bits"] - 1)
    acc_noise, f_noise = p["sensors.acc_noise"], p["sensors.force_noise"]
    out = []
    if not ideal:
        (act,) = actuator_specs(p)
        out += [Sensor("table.lvdt", "table_lvdt", 0, 1.0, "m", p["sensors.lvdt_noise"],
                       p["table.stroke"] * q),
                Sensor("table.acc", "table_acc", 0, 1.0, "m/s²", acc_noise, 5 * G * q),
                Sensor("table.dp_force", "table_dp", 0, 1.0, "N", 10 * f_noise,
                       act.force_capacity_n * q)]
    if specimen:
        k = insulator_design(p).strain_per_moment
        out += [Sensor("insulator.load_cell", "load_cell", 0, 1.0, "N", f_noise, 25e3 * q),
                Sensor("insulator.top_acc", "top_acc", 0, 1.0, "m/s²", acc_noise, 10 * G * q),
                Sensor("insulator.strain_a", "base_moment", 1, -k, "-", p["sensors.strain_noise"],
                       2e-3 * q),
                Sensor("insulator.strain_b", "base_moment", 1, k, "-", p["sensors.strain_noise"],
                       2e-3 * q)]
    return out


def table_servo_settings(p: ParamSet) -> TableServoSettings:
    """Gains of the displacement (PID) table controller."""
    return TableServoSettings(kp=p["table.kp"], ki=p["table.ki"], kd=p["table.kd"],
                              velocity_feedforward=p["table.velocity_feedforward"],
                              dp_gain=p["table.dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"])


def tvc_settings(p: ParamSet) -> TVCSettings:
    """Gains of the three-variable table controller."""
    (act,) = actuator_specs(p)
    return TVCSettings.from_actuator(
        act, kd=p["table.tvc_kd"], kv=p["table.tvc_kv"], ka=p["table.tvc_ka"],
        velocity_feedforward=p["table.tvc_velocity_feedforward"], lead_s=p["table.tvc_lead_s"],
        dp_gain=p["table.dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"],
        velocity_crossover_hz=p["table.tvc_velocity_crossover_hz"])


class TableRig:
    """The realistic table: platform (with or without the insulator), valve, controller, DAQ.

    Parameters
    ----------
    p : ParamSet
    n_steps : int
        Loop steps of the run (sensor noise is drawn for all of them).
    rng : numpy.random.Generator
    specimen : bool, optional
        With the insulator (False: the bare table).

    Attributes
    ----------
    x_meas, a_meas, dp_meas : float
        The latest LVDT (m), accelerometer (m/s²) and differential-pressure
        force (N) readings.
    u : float
        The last servo-valve command, V.
    """

    def __init__(self, p: ParamSet, n_steps: int, rng: np.random.Generator, specimen: bool = True):
        dt, dtp = loop_steps(p)
        if specimen:
            _check_physics_step(p, insulator_design(p))
        self.dt = dt
        self.specimen = Specimen(build_physical(p, specimen=specimen), dt, dtp)
        (self.act_spec,) = actuator_specs(p)
        self.valve = ServoValve(self.act_spec, dt)
        self.sensors = SensorArray(sensors(p, False, specimen), self.specimen, n_steps, rng)
        s = self.sensors
        self.i_x, self.i_a, self.i_dp = s.index("table.lvdt"), s.index("table.acc"), s.index("table.dp_force")
        self.i_act = self.specimen.actuator_index("table")
        self.mode = p["table.control"]
        self._tvc = self._servo = self._ref = None
        if self.mode == "tvc":
            self._tvc = ThreeVariableController(tvc_settings(p), self.act_spec, dt)
        else:
            self._servo = TableServo(table_servo_settings(p), self.act_spec, dt)
            self._ref = ReferenceGenerator(dt)
        self._ctrl, self._af = self.specimen.ctrl, self.specimen.actuator_force
        self.x_meas = self.a_meas = self.dp_meas = 0.0
        self.u = 0.0

    def drive(self, x_cmd: float) -> None:
        """Servo-valve command for a displacement command due at the end of the step."""
        if self._tvc is not None:
            u = self._tvc.step(x_cmd, self.x_meas, self.a_meas, self.dp_meas)
        else:
            v_r = self._ref.step(x_cmd)[1]
            u = self._servo.step(x_cmd, v_r, self.x_meas, self.dp_meas)
        self.u = u
        i = self.i_act
        self._ctrl[i] = self.valve.flow_rate(u, self._af[i])

    def measure(self, k: int) -> np.ndarray:
        """Refresh the sensors after the physics step; return the DAQ values (sample ``k``)."""
        self.specimen.sense()
        v = self.sensors.read(k)
        self.x_meas, self.a_meas, self.dp_meas = v[self.i_x], v[self.i_a], v[self.i_dp]
        return v


_BARE_CACHE: dict = {}
_BARE_KEYS = ("table.", "hydraulics.", "loop.", "sensors.")


def bare_table_simulate(p: ParamSet, command: np.ndarray, seed: int = 0) -> np.ndarray:
    """Run the bare table (no specimen) on a displacement command history.

    What the seed did to identify its error function ("RTHS runs conducted on
    the bare shaking table"); this is ``plant.simulate`` of the table channel.
    Results are cached per table parameters and command.

    Parameters
    ----------
    p : ParamSet
    command : ndarray
        Displacement command at every loop step, m (``command[k]`` due at the
        end of step k).
    seed : int, optional
        Seed of the sensor noise.

    Returns
    -------
    ndarray
        The LVDT reading at the end of every step, m.
    """
    import hashlib
    cmd = np.ascontiguousarray(command, float)
    items = tuple(sorted((k, v) for k, v in p.values.items() if k.startswith(_BARE_KEYS)))
    key = (items, hashlib.sha1(cmd.tobytes()).hexdigest(), seed)
    if key in _BARE_CACHE:
        return _BARE_CACHE[key].copy()
    n = cmd.size
    rig = TableRig(p, n, np.random.default_rng(seed), specimen=False)
    out = np.empty(n)
    adv = rig.specimen.advance
    for k in range(n):
        rig.drive(cmd[k])
        adv()
        rig.measure(k + 1)
        out[k] = rig.x_meas
    if len(_BARE_CACHE) > 32:
        _BARE_CACHE.clear()
    _BARE_CACHE[key] = out
    return out.copy()


def table_plant_model(p: ParamSet) -> PlantModel:
    """What the table channel's compensator is given: the bare table to run."""
    dt, _ = loop_steps(p)
    return PlantModel(dt=dt, simulate=lambda cmd: bare_table_simulate(p, cmd))


class TableLoading:
    """The realistic loading system: compensator, table controller, table, DAQ.

    Parameters
    ----------
    p : ParamSet
    compensator : Compensator
        On the table's command path (target → command), reset already.
    n_steps : int
    rng : numpy.random.Generator
    """

    def __init__(self, p: ParamSet, compensator: Compensator, n_steps: int,
                 rng: np.random.Generator):
        self.rig = TableRig(p, n_steps, rng)
        self.specimen = self.rig.specimen
        self.compensator = compensator
        self.interlocks = ActuatorInterlocks(self.specimen, ACTUATORS, (self.rig.act_spec,))
        s = self.rig.sensors
        self._i = [s.index(c) for c in ("insulator.load_cell", "insulator.top_acc",
                                        "insulator.strain_a", "insulator.strain_b")]
        self._i_hold = self.specimen.sensor_index("holddown") + 1
        self.interface = np.zeros(1)
        self.target = self.command = 0.0
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "table.acc_measured",
                "table.acc_true", "table.valve_v", "insulator.load_cell",
                "insulator.top_acc_measured", "insulator.strain_a", "insulator.strain_b",
                "insulator.top_acc_true", "insulator.strain_true", "table.holddown_moment",
                "table.stroke", "table.velocity", "table.force"]

    def bind(self, record) -> None:
        """Look up the record's column indices once."""
        self._cols = [record.col(c) for c in self.columns()]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Compensate the table target, then the controller's valve command."""
        self.target = targets[0]
        self.command = self.compensator.step(t, self.target, self.rig.x_meas)
        self.rig.drive(self.command)

    def measure(self, n: int) -> np.ndarray:
        """Read the DAQ; the interface value is ``f = −(load cell)``, the insulator's force."""
        v = self.rig.measure(n + 1)
        self.interface[0] = -v[self._i[0]]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and actuator state of step ``n``."""
        rig = self.rig
        v, tv = rig.sensors.values, rig.sensors.true_values
        d = self.specimen.data
        i = rig.i_act
        ilc, itop, isa, isb = self._i
        vals = (self.target, self.command, rig.x_meas, rig.a_meas, tv[rig.i_a], rig.u, v[ilc],
                v[itop], v[isa], v[isb], tv[itop], tv[isa], self.specimen.sensordata[self._i_hold],
                d.actuator_length[i], d.actuator_velocity[i], d.actuator_force[i])
        for j, x in zip(self._cols, vals):
            row[j] = x

    def check(self, t: float):
        """Stroke, velocity and force capacities of the table actuator."""
        return self.interlocks.check(t)


class IdealTableLoading:
    """The ideal table: it reproduces the support top's acceleration exactly.

    The insulator is simulated in the table's frame (MuJoCo RK4): the table's
    acceleration ``a`` acts as the apparent gravity ``−a`` along x, its mean
    over the step while the physics advances and its end value when the
    sensors are read, which also makes the accelerometers read absolute
    acceleration. ``a`` is the ground acceleration plus the support's relative
    acceleration extrapolated over the step
    (:meth:`DisplacementPartition.interface_acceleration`). Sensors are exact.
    """

    def __init__(self, p: ParamSet, partition: DisplacementPartition, n_steps: int):
        dt, dtp = loop_steps(p)
        d = insulator_design(p)
        _check_physics_step(p, d)
        self.specimen = Specimen(build_physical(p, ideal=True), dt, dtp, integrator="rk4")
        self.sensors = SensorArray(sensors(p, True), self.specimen, n_steps,
                                   np.random.default_rng(0), ideal=True)
        s = self.sensors
        self._i = [s.index(c) for c in ("insulator.load_cell", "insulator.top_acc",
                                        "insulator.strain_a", "insulator.strain_b")]
        self.partition = partition
        self.gravity = self.specimen.model.opt.gravity
        self.interface = np.zeros(1)
        self.target = 0.0
        self._acc_end = 0.0
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "table.acc_measured",
                "table.acc_true", "insulator.load_cell", "insulator.top_acc_measured",
                "insulator.strain_a", "insulator.strain_b"]

    def bind(self, record) -> None:
        """Look up the record's column indices once."""
        self._cols = [record.col(c) for c in self.columns()]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Impose the table's mean acceleration over the step."""
        self.target = targets[0]
        mean, self._acc_end = self.partition.interface_acceleration(n)
        self.gravity[0] = -mean

    def measure(self, n: int) -> np.ndarray:
        """Exact readings at the end of the step; ``f = −(load cell)``."""
        self.gravity[0] = -self._acc_end
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        self.interface[0] = -v[self._i[0]]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Target = command = measured; the imposed acceleration; the insulator's sensors."""
        v = self.sensors.values
        a = self._acc_end
        vals = (self.target, self.target, self.target, a, a, v[self._i[0]], v[self._i[1]],
                v[self._i[2]], v[self._i[3]])
        for j, x in zip(self._cols, vals):
            row[j] = x

    def check(self, t: float):
        """An ideal loading system has no limits."""
        return None


# --------------------------------------------------------------------------------------
# the references: virtual conventional test and exact linear model
def _loop_acc(p: ParamSet, motion) -> np.ndarray:
    from vlab.motion import Motion
    dt, _ = loop_steps(p)
    if isinstance(motion, Motion):
        return np.asarray(motion.resampled(dt).acc, float)
    acc = np.asarray(motion, float)
    if acc.ndim != 1 or acc.size < 2 or not np.all(np.isfinite(acc)):
        raise InputError(f"ground acceleration: expected a finite 1-D array at the loop step "
                         f"(m/s²), found shape {acc.shape}")
    return acc


def _cst_sensors(p: ParamSet) -> list[Sensor]:
    q = 2.0 ** -(p["sensors.adc_bits"] - 1)
    return [Sensor("support.lvdt", "support_lvdt", 0, 1.0, "m", p["sensors.lvdt_noise"], 0.2 * q),
            Sensor("support.acc", "support_acc", 0, 1.0, "m/s²", p["sensors.acc_noise"], 5 * G * q),
            *sensors(p, True)]


def conventional_test(p: ParamSet, motion, seed=None, noise: bool = False) -> dict:
    """The virtual conventional shake-table test (CST) of insulator and physical support.

    The insulator of the RTHS on a MuJoCo support (slide joint with the
    support's mass, stiffness and damping; :func:`build_conventional`), on an
    ideal table that reproduces ``motion`` exactly (apparent gravity in the
    table's frame, MuJoCo RK4 at the physics step, the ground acceleration
    held at its mean over each loop step).

    Parameters
    ----------
    p : ParamSet
    motion : Motion or ndarray
        The ground motion; an array is the acceleration at the loop step,
        m/s², from t = 0.
    seed : int, optional
        Seed of the sensor noise (with ``noise``).
    noise : bool, optional
        Read the sensors through the DAQ (noise, quantisation).

    Returns
    -------
    dict of ndarray
        ``time`` and the named outputs (:data:`OUTPUTS`) at every loop step
        from t = 0, plus ``insulator.strain_b`` (the +x gauge) and
        ``ground_acc``.
    """
    dt, dtp = loop_steps(p)
    acc = _loop_acc(p, motion)
    n = acc.size - 1
    _check_physics_step(p, insulator_design(p))
    sp = Specimen(build_conventional(p), dt, dtp, integrator="rk4")
    arr = SensorArray(_cst_sensors(p), sp, n, np.random.default_rng(seed), ideal=not noise)
    out = np.zeros((n + 1, len(arr.sensors)))
    g = sp.model.opt.gravity
    g[0] = -acc[0]
    sp.sense()
    out[0] = arr.read(0)
    adv, sense, read = sp.advance, sp.sense, arr.read
    for k in range(n):
        g[0] = -0.5 * (acc[k] + acc[k + 1])
        adv()
        g[0] = -acc[k + 1]
        sense()
        out[k + 1] = read(k + 1)
    return {"time": dt * np.arange(n + 1), "ground_acc": acc, "support.disp": out[:, 0],
            "support.abs_acc": out[:, 1], "insulator.top_abs_acc": out[:, 3],
            "insulator.base_strain": out[:, 4], "insulator.base_force": -out[:, 2],
            "insulator.strain_b": out[:, 5]}


@dataclass(frozen=True)
class LinearModel:
    """The linearised conventional test: structure and output maps.

    ``y = Dq·q + Dv·q̇ + Da·q̈ + Dg·ü_g`` for the outputs of :data:`OUTPUTS`
    (q: support slide, then the insulator hinges).

    Attributes
    ----------
    structure : LinearStructure
        M, C, K of support + insulator, ``ι`` = the support's slide.
    Dq, Dv, Da : ndarray, shape (n_out, n_dof)
    Dg : ndarray, shape (n_out,)
    """

    structure: LinearStructure
    Dq: np.ndarray
    Dv: np.ndarray
    Da: np.ndarray
    Dg: np.ndarray


def _linearise(p: ParamSet) -> LinearModel:
    model = build_conventional(p).compile()
    data = mujoco.MjData(model)
    n = model.nv
    mujoco.mj_forward(model, data)
    M = np.zeros((n, n))
    mujoco.mj_fullM(model, data, M)

    def force(q, v):
        data.qpos[:], data.qvel[:] = q, v
        mujoco.mj_forward(model, data)
        return data.qfrc_passive - data.qfrc_bias

    K, C = np.zeros((n, n)), np.zeros((n, n))
    z = np.zeros(n)
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1e-7
        K[:, j] = -(force(e, z) - force(-e, z)) / 2e-7
        e[j] = 1e-5
        C[:, j] = -(force(z, e) - force(z, -e)) / 2e-5
    K, C = 0.5 * (K + K.T), 0.5 * (C + C.T)
    C[np.abs(C) < 1e-9 * np.max(np.abs(C))] = 0.0
    iota = np.zeros(n)
    iota[0] = 1.0
    structure = LinearStructure(M, C, K, iota=iota,
                                dof_names=["support"] + [f"hinge{i}" for i in range(1, n)])
    k_eps = insulator_design(p).strain_per_moment
    adr = {s: int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, s)])
           for s in ("support_lvdt", "support_acc", "top_acc", "base_moment", "load_cell")}

    def y(q, v, a, ag):
        data.qpos[:], data.qvel[:], data.qacc[:] = q, v, a
        model.opt.gravity[0] = -ag
        mujoco.mj_inverse(model, data)
        sd = data.sensordata
        return np.array([sd[adr["support_lvdt"]], sd[adr["support_acc"]], sd[adr["top_acc"]],
                         -k_eps * sd[adr["base_moment"] + 1], -sd[adr["load_cell"]]])

    Dq, Dv, Da = (np.zeros((len(OUTPUTS), n)) for _ in range(3))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1e-7
        Dq[:, j] = (y(e, z, z, 0) - y(-e, z, z, 0)) / 2e-7
        e[j] = 1e-5
        Dv[:, j] = (y(z, e, z, 0) - y(z, -e, z, 0)) / 2e-5
        e[j] = 1.0
        Da[:, j] = (y(z, z, e, 0) - y(z, z, -e, 0)) / 2.0
    Dg = (y(z, z, z, 1.0) - y(z, z, z, -1.0)) / 2.0
    model.opt.gravity[0] = 0.0
    return LinearModel(structure, Dq, Dv, Da, Dg)


@functools.lru_cache(maxsize=16)
def _linear_cached(items: tuple) -> LinearModel:
    return _linearise(ParamSet(PARAMS, dict(items)))


def linearised_conventional(p: ParamSet) -> LinearModel:
    """The linearised MuJoCo conventional test (cached per parameters)."""
    return _linear_cached(tuple(sorted(p.values.items())))


def linear_reference(p: ParamSet, motion) -> dict:
    """Exact response of the linearised whole model (support + insulator).

    Parameters
    ----------
    p : ParamSet
    motion : Motion or ndarray
        The ground motion (an array: acceleration at the loop step, m/s²).

    Returns
    -------
    dict of ndarray
        ``time`` and the named outputs at every loop step from t = 0.
    """
    dt, _ = loop_steps(p)
    acc = _loop_acc(p, motion)
    lin = linearised_conventional(p)
    x, v, a_abs = simulate_linear(lin.structure, acc, dt)
    qdd = a_abs - np.outer(acc, lin.structure.iota)
    y = x @ lin.Dq.T + v @ lin.Dv.T + qdd @ lin.Da.T + np.outer(acc, lin.Dg)
    out = {"time": dt * np.arange(acc.size)}
    for i, name in enumerate(OUTPUTS):
        out[name] = y[:, i]
    return out


def coupled_frequencies(p: ParamSet) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (Hz) and damping ratios of the whole (support + insulator) linear model."""
    s = linearised_conventional(p).structure
    return damped_modes(s.M, s.C, s.K)
