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
frequency, capped at half-critical damping of the highest chain mode). Strain gauges on the two faces of the base (±x): ``ε = ±M·c/(E·I)``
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
  (:class:`vlab.loading.tvc.ThreeVariableController`): velocity and
  acceleration feed-forward from the command, acceleration feedback instead
  of ΔP feedback to damp the oil column.

What the virtual lab shows: the ΔP feedback of the displacement controller
makes the table compliant to the insulator's base shear, so the table lags at
the insulator's frequency (control–structure interaction), and the
feed-forward error compensator, a velocity lead, overshoots the table's
acceleration at short periods (seed 003, Fig. 8). The support-top
acceleration and the peak base strain still match the conventional test
within a few per cent, the insulator's histories to ≈ 20 % RMS; with TVC to
≈ 4 %.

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
from vlab import mjcf
from vlab.params import Param, ParamSet
from vlab.specimen import Specimen
from vlab.record import WritesColumns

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
          "MuJoCo physics step; must divide the control step (0: control step / 5 on the table, "
          "the longest stable RK4 step for the ideal table and the conventional test)",
          minimum=0.0),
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
    Param("table.dp_gain", 6.0e-5, "V/N", "displacement control: differential-pressure "
          "feedback (damps the oil column)", minimum=0.0),
    Param("table.dp_highpass_hz", 0.5, "Hz", "high-pass of the differential-pressure feedback "
          "(both controllers)", minimum=0.0),
    Param("table.tvc_kd", 1000.0, "V/m", "TVC displacement gain", minimum=0.0),
    Param("table.tvc_kv", 10.0, "V·s/m", "TVC velocity gain", minimum=0.0),
    Param("table.tvc_ka", 0.12, "V·s²/m", "TVC acceleration gain (damps the oil column)",
          minimum=0.0),
    Param("table.tvc_velocity_feedforward", 1.0, "-", "TVC velocity feed-forward, fraction of "
          "the valve's inverse velocity gain", minimum=0.0, maximum=1.5),
    Param("table.tvc_lead_s", 0.0011, "s", "TVC acceleration feed-forward as a lead time "
          "(valve time constant − half a step, + dp_gain·m/K_vf with ΔP feedback)",
          minimum=0.0, maximum=0.1),
    Param("table.tvc_dp_gain", 0.0, "V/N", "TVC differential-pressure feedback (0: the "
          "acceleration feedback damps the oil column)", minimum=0.0),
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
    Param("specimen.file", "", "-", "MJCF of the table with the insulator (empty: vlab/assets/"
          "berkeley-insulator.xml); what it says is the specimen"),
    Param("specimen.rig_file", "", "-", "MJCF of the conventional-test rig (empty: vlab/assets/"
          "berkeley-insulator-cst.xml)"),
)
#: the shipped specimen files (vlab/assets/): the table with the insulator, the conventional rig
SPECIMEN_FILE = "berkeley-insulator.xml"
RIG_FILE = "berkeley-insulator-cst.xml"
SPECIMEN_FILES = {"specimen.file": SPECIMEN_FILE, "specimen.rig_file": RIG_FILE}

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

_NO_SENSORS = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)   # skip sensors on physics substeps
FLANGE_THICKNESS = 0.03
PLATFORM_HALF = (0.61, 0.61, 0.075)
SUPPORT_HEIGHT = 2.4
HOLDDOWN_ARM = 1.0          # m between the two hold-down beams' lines of action


# --------------------------------------------------------------------------------------
# parameters → models
def loop_steps(p: ParamSet) -> tuple[float, float]:
    """Control step and physics step of the realistic set-up, s.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    (dt_control, dt_physics) : tuple of float
    """
    dt = 1.0 / p["loop.rate_hz"]
    dtp = p["loop.dt_physics_s"] or dt / 5
    return dt, dtp


def rk4_physics_step(p: ParamSet) -> float:
    """Physics step of the RK4 models (ideal table, conventional test), s.

    ``loop.dt_physics_s`` when set; otherwise the control step divided by the
    smallest whole number that keeps MuJoCo's RK4 stable, with margin, for
    every mode of the linearised conventional test (support + insulator):
    ``|R(λh)| ≤ 1`` and ``|λh| ≤ 2.5`` with ``R(z) = 1 + z + z²/2 + z³/6 + z⁴/24``.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    float
    """
    dt = 1.0 / p["loop.rate_hz"]
    if p["loop.dt_physics_s"]:
        return p["loop.dt_physics_s"]
    s = linearised_conventional(p).structure
    n = s.n_dof
    Minv = np.linalg.inv(s.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ s.K, -Minv @ s.C]])
    lam = np.linalg.eigvals(A)
    for k in range(1, 1000):
        z = lam * dt / k
        r = 1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24
        if np.all(np.abs(r) <= 1.0) and np.all(np.abs(z) <= 2.5):
            return dt / k
    return dt / 1000


def support_structure(p: ParamSet) -> LinearStructure:
    """The SDOF support structure (computational substructure).

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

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
    """The table actuator (one channel, ``table``).

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    tuple of HydraulicActuatorSpec
        Area ``force capacity / supply pressure``, rated flow ``velocity
        capacity × area``.
    """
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
        own bending mode (hinge dashpots, stiffness-proportional, capped at
        half-critical damping of the highest mode of the chain).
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
    w = _freqs(M, K)
    # rod hinges: stiffness-proportional, ζ at the rod's own first bending frequency, capped
    # so that the highest mode is at most half-critically damped (an overdamped chain mode
    # is a fast real pole that an explicit integrator must resolve)
    beta = min(2 * damping_ratio / w_rod[0], 1.0 / w[-1])
    c_h = float(beta * k_h)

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
    """The insulator model of the preset parameters (cached, :func:`design_insulator`).

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    InsulatorDesign
    """
    return _design_cached(tuple(p[k] for k in _INSULATOR_KEYS))


def _check_physics_step(p: ParamSet, d: InsulatorDesign) -> None:
    _dt, dtp = loop_steps(p)
    if d.omega_max * dtp > 1.5:
        raise InputError(f"loop.dt_physics_s={dtp:g} s is too long for the insulator chain (its "
                         f"highest frequency {d.omega_max / (2 * math.pi):.0f} Hz needs ω·Δt ≤ 1.5): "
                         f"use at most {1.5 / d.omega_max:.2g} s or fewer insulator.segments")


def build_physical(p: ParamSet, ideal: bool = False, specimen: bool = True) -> mujoco.MjSpec:
    """The MuJoCo model of the physical half: the specimen file, edited by ``--set``.

    Realistic: the file (``specimen.file``, default ``vlab/assets/berkeley-insulator.xml``)
    with what the parameters change written into it; the ideal model and the
    bare table take the file's values of their elements
    (:func:`vlab.mjcf.specimen_model`).

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.
    ideal : bool, optional
        The ideal loading system's model.
    specimen : bool, optional
        False: the bare table (for the feed-forward error identification).

    Returns
    -------
    mujoco.MjSpec
    """
    p0 = ParamSet(PARAMS)
    return mjcf.specimen_model(design_physical, p, p0, mjcf.specimen_file(p, SPECIMEN_FILE),
                               variant=(ideal, specimen), shipped_variant=(False, True),
                               option=(loop_steps(p)[1], "implicitfast"),
                               default_option=(loop_steps(p0)[1], "implicitfast"))


def design_physical(p: ParamSet, ideal: bool = False, specimen: bool = True) -> mujoco.MjSpec:
    """The design of the physical half, built with MjSpec from the parameters.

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
    """The conventional-test rig: the rig file, edited by ``--set``.

    The file is ``specimen.rig_file`` (default
    ``vlab/assets/berkeley-insulator-cst.xml``); see :func:`design_conventional`.
    Its insulator follows the specimen file (``specimen.file``): what that file
    changes from the shipped one is written into the rig's elements of the
    same name, so an edited insulator changes the RTHS and its reference alike.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    mujoco.MjSpec
    """
    p0 = ParamSet(PARAMS)
    # the rig's RK4 step follows from its own linearisation (rk4_physics_step), so the
    # file's <option> is what the viewer uses and the test sets the step it derives
    rig = mjcf.specimen_model(design_conventional, p, p0,
                              mjcf.specimen_file(p, RIG_FILE, "specimen.rig_file"))
    # the insulator is the specimen file's: its edits (against the shipped file) carry over
    # to the rig's elements of the same name (the table, which the rig lacks, is skipped)
    specimen = mjcf.specimen_file(p, SPECIMEN_FILE)
    changes = mjcf.edits(mjcf.load_spec(mjcf.asset_path(SPECIMEN_FILE)), mjcf.load_spec(specimen))
    return mjcf.apply_edits(rig, changes, str(specimen), strict=False)


def design_conventional(p: ParamSet) -> mujoco.MjSpec:
    """The virtual conventional shake-table test: insulator on a physical SDOF support.

    The support is a body on a slide joint with the support's mass, stiffness
    and damping (the same as the computational substructure's); the insulator
    is the same model as in the RTHS. The model is in the frame of an ideal
    table: the ground acceleration acts through the apparent gravity.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    mujoco.MjSpec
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

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.
    ideal : bool
        The ideal loading system's channels (no table channels).
    specimen : bool, optional
        Include the insulator's channels (False: the bare table).

    Returns
    -------
    list of Sensor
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
    """Gains of the displacement (PID) table controller.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    TableServoSettings
    """
    return TableServoSettings(kp=p["table.kp"], ki=p["table.ki"], kd=p["table.kd"],
                              velocity_feedforward=p["table.velocity_feedforward"],
                              dp_gain=p["table.dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"])


def tvc_settings(p: ParamSet) -> TVCSettings:
    """Gains of the three-variable table controller.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    TVCSettings
    """
    (act,) = actuator_specs(p)
    return TVCSettings.from_actuator(
        act, kd=p["table.tvc_kd"], kv=p["table.tvc_kv"], ka=p["table.tvc_ka"],
        velocity_feedforward=p["table.tvc_velocity_feedforward"], lead_s=p["table.tvc_lead_s"],
        dp_gain=p["table.tvc_dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"],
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
        self._opt = self.specimen.model.opt
        self.x_meas = self.a_meas = self.dp_meas = 0.0
        self.u = 0.0

    def drive(self, x_cmd: float) -> None:
        """Servo-valve command for a displacement command due at the end of the step.

        Parameters
        ----------
        x_cmd : float
            Displacement command, m.
        """
        if self._tvc is not None:
            u = self._tvc.step(x_cmd, self.x_meas, self.a_meas, self.dp_meas)
        else:
            v_r = self._ref.step(x_cmd)[1]
            u = self._servo.step(x_cmd, v_r, self.x_meas, self.dp_meas)
        self.u = u
        i = self.i_act
        self._ctrl[i] = self.valve.flow_rate(u, self._af[i])
        self._opt.disableflags |= _NO_SENSORS      # sensors are read after the step only

    def measure(self, k: int) -> np.ndarray:
        """Refresh the sensors after the physics step; return the DAQ values.

        Parameters
        ----------
        k : int
            Sample index of the sensor noise (the end of step ``k − 1``).
        """
        self._opt.disableflags &= ~_NO_SENSORS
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


@functools.lru_cache(maxsize=8)
def _table_identification(items: tuple):
    from scipy import signal

    from vlab.identification import identify
    from vlab.loading.table import displacement_reference
    p = ParamSet(PARAMS, dict(items))
    dt, _ = loop_steps(p)
    n = int(round(16.384 / dt))
    rng = np.random.default_rng(7)
    b, a = signal.butter(4, [0.3, min(40.0, 0.4 / dt)], btype="band", fs=1 / dt)
    acc = signal.lfilter(b, a, rng.standard_normal(n))
    acc *= 1.5 / np.std(acc)                       # ≈ 0.15 g RMS: well inside the stroke
    cmd, _, _ = displacement_reference(acc, dt, 0.3)
    res = identify(cmd, lambda u: bare_table_simulate(p, u), dt, n_den=2, delay=True,
                   fmin=0.5, fmax=30.0, nperseg=int(round(4.096 / dt)))
    return res.model.tf, float(res.equivalent_delay_s)


def table_plant_model(p: ParamSet, with_model: bool = True) -> PlantModel:
    """What the table channel's compensator is given.

    ``simulate`` runs the bare table (:func:`bare_table_simulate`); with
    ``with_model`` also a model identified on the bare table under the
    chosen controller (band-limited random motion, ≈ 0.15 g RMS, 0.3–40 Hz):
    ``tf`` the two-pole rational part of a two-pole-plus-delay fit and
    ``delay_s`` the equivalent (phase-slope) delay over 0.5–30 Hz (cached per
    table parameters).

    Parameters
    ----------
    p : ParamSet
    with_model : bool, optional
        Identify ``tf`` and ``delay_s`` (≈ 1 s); the feed-forward error
        compensator needs only ``simulate``.

    Returns
    -------
    PlantModel
    """
    dt, _ = loop_steps(p)
    tf, delay = None, 0.0
    if with_model:
        items = tuple(sorted((k, v) for k, v in p.values.items() if k.startswith(_BARE_KEYS)))
        tf, delay = _table_identification(items)
    return PlantModel(dt=dt, tf=tf, delay_s=delay, simulate=lambda cmd: bare_table_simulate(p, cmd))


class TableLoading(WritesColumns):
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

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Compensate the table target, then the controller's valve command.

        Parameters
        ----------
        n : int
            Step index.
        t : float
            Time at the end of the step, s.
        targets : ndarray
            ``[table displacement target]``, m.
        """
        self.target = targets[0]
        self.command = self.compensator.step(t, self.target, self.rig.x_meas)
        self.rig.drive(self.command)

    def measure(self, n: int) -> np.ndarray:
        """Read the DAQ; the interface value is ``f = −(load cell)``, the insulator's force.

        Parameters
        ----------
        n : int
            Step index.

        Returns
        -------
        ndarray
            ``[f]``, N.
        """
        v = self.rig.measure(n + 1)
        self.interface[0] = -v[self._i[0]]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and actuator state of step ``n``.

        Parameters
        ----------
        n : int
            Step index.
        row : ndarray
            The record's row of the step.
        """
        rig = self.rig
        v, tv = rig.sensors.values, rig.sensors.true_values
        d = self.specimen.data
        i = rig.i_act
        ilc, itop, isa, isb = self._i
        c = self._cols
        row[c[0]] = self.target
        row[c[1]] = self.command
        row[c[2]] = rig.x_meas
        row[c[3]] = rig.a_meas
        row[c[4]] = tv[rig.i_a]
        row[c[5]] = rig.u
        row[c[6]] = v[ilc]
        row[c[7]] = v[itop]
        row[c[8]] = v[isa]
        row[c[9]] = v[isb]
        row[c[10]] = tv[itop]
        row[c[11]] = tv[isa]
        row[c[12]] = self.specimen.sensordata[self._i_hold]
        row[c[13]] = d.actuator_length[i]
        row[c[14]] = d.actuator_velocity[i]
        row[c[15]] = d.actuator_force[i]

    def check(self, t: float):
        """Stroke, velocity and force capacities of the table actuator.

        Parameters
        ----------
        t : float
            Time, s (for the message).

        Returns
        -------
        str or None
            Why to stop.
        """
        return self.interlocks.check(t)


class IdealTableLoading(WritesColumns):
    """The ideal table: it reproduces the support top's acceleration exactly.

    The insulator is simulated in the table's frame (MuJoCo RK4): the table's
    acceleration ``a`` acts as the apparent gravity ``−a`` along x, its mean
    over the step while the physics advances and its end value when the
    sensors are read, which also makes the accelerometers read absolute
    acceleration. ``a`` is the ground acceleration plus the support's relative
    acceleration extrapolated over the step
    (:meth:`DisplacementPartition.interface_acceleration`). Sensors are exact.

    Parameters
    ----------
    p : ParamSet
    partition : DisplacementPartition
        The partition whose interface acceleration the table reproduces.
    n_steps : int
        Loop steps of the run.
    """

    def __init__(self, p: ParamSet, partition: DisplacementPartition, n_steps: int):
        dt, _ = loop_steps(p)
        self.specimen = Specimen(build_physical(p, ideal=True), dt, rk4_physics_step(p),
                                 integrator="rk4")
        self.sensors = SensorArray(sensors(p, True), self.specimen, n_steps,
                                   np.random.default_rng(0), ideal=True)
        s = self.sensors
        self._i = [s.index(c) for c in ("insulator.load_cell", "insulator.top_acc",
                                        "insulator.strain_a", "insulator.strain_b")]
        self.partition = partition
        self._opt = self.specimen.model.opt
        self.gravity = self._opt.gravity
        self.interface = np.zeros(1)
        self.target = 0.0
        self._acc_end = 0.0
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "table.acc_measured",
                "table.acc_true", "insulator.load_cell", "insulator.top_acc_measured",
                "insulator.strain_a", "insulator.strain_b"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Impose the table's mean acceleration over the step.

        Parameters
        ----------
        n : int
            Step index.
        t : float
            Time at the end of the step, s.
        targets : ndarray
            ``[table displacement target]``, m (recorded only).
        """
        self.target = targets[0]
        mean, self._acc_end = self.partition.interface_acceleration(n)
        self.gravity[0] = -mean
        self._opt.disableflags |= _NO_SENSORS

    def measure(self, n: int) -> np.ndarray:
        """Exact readings at the end of the step; ``f = −(load cell)``.

        Parameters
        ----------
        n : int
            Step index.

        Returns
        -------
        ndarray
            ``[f]``, N.
        """
        self.gravity[0] = -self._acc_end
        self._opt.disableflags &= ~_NO_SENSORS
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        self.interface[0] = -v[self._i[0]]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Target = command = measured; the imposed acceleration; the insulator's sensors.

        Parameters
        ----------
        n : int
            Step index.
        row : ndarray
            The record's row of the step.
        """
        v = self.sensors.values
        a = self._acc_end
        c, i = self._cols, self._i
        row[c[0]] = row[c[1]] = row[c[2]] = self.target
        row[c[3]] = row[c[4]] = a
        row[c[5]] = v[i[0]]
        row[c[6]] = v[i[1]]
        row[c[7]] = v[i[2]]
        row[c[8]] = v[i[3]]

    def check(self, t: float):
        """An ideal loading system has no limits.

        Parameters
        ----------
        t : float
            Time, s.
        """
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
    dt, _ = loop_steps(p)
    acc = _loop_acc(p, motion)
    n = acc.size - 1
    sp = Specimen(build_conventional(p), dt, rk4_physics_step(p), integrator="rk4")
    arr = SensorArray(_cst_sensors(p), sp, n, np.random.default_rng(seed), ideal=not noise)
    out = np.zeros((n + 1, len(arr.sensors)))
    opt = sp.model.opt
    g = opt.gravity
    g[0] = -acc[0]
    sp.sense()
    out[0] = arr.read(0)
    adv, sense, read = sp.advance, sp.sense, arr.read
    for k in range(n):
        g[0] = -0.5 * (acc[k] + acc[k + 1])
        opt.disableflags |= _NO_SENSORS
        adv()
        opt.disableflags &= ~_NO_SENSORS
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
def _linear_cached(items: tuple, files: tuple) -> LinearModel:
    # ``files``: the specimen and rig files' digests (an edited file is a new model)
    return _linearise(ParamSet(PARAMS, dict(items)))


def linearised_conventional(p: ParamSet) -> LinearModel:
    """The linearised MuJoCo conventional test (cached per parameters).

    ``M`` from MuJoCo's mass matrix, ``K`` and ``C`` by central differences
    of the passive and bias forces at rest (the weight's P-Δ stiffness
    included), the output maps by central differences of the sensors under
    inverse dynamics.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    LinearModel
    """
    files = (mjcf.file_digest(mjcf.specimen_file(p, SPECIMEN_FILE)),
             mjcf.file_digest(mjcf.specimen_file(p, RIG_FILE, "specimen.rig_file")))
    return _linear_cached(tuple(sorted(p.values.items())), files)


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
    """Frequencies and damping ratios of the whole (support + insulator) linear model.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    (freq_hz, zeta) : tuple of ndarray
    """
    s = linearised_conventional(p).structure
    return damped_modes(s.M, s.C, s.K)


# --------------------------------------------------------------------------------------
# compensation
class TableFeedforwardError(FeedforwardError):
    """Seed 003's feed-forward error compensation, identified on the bare 1.22 m table.

    :class:`~vlab.controllers.feedforward_error.FeedforwardError` with defaults
    for this table: identification commands up to 0.6 m/s (the RTHS's table
    velocities with margin; the actuator's capacity is 0.889 m/s) in the
    0.5–10 Hz band, 6 s each; ``plant.simulate`` runs the bare table
    (:func:`bare_table_simulate`).

    Parameters
    ----------
    v_max : float, optional
        Peak velocity of the identification commands, m/s.
    levels : sequence of float, optional
        Peak velocities of the runs as fractions of ``v_max``.
    band_hz : (float, float), optional
        Band of the identification commands, Hz.
    duration_s : float, optional
        Length of each run, s.
    n_bins : int, optional
        Velocity bins of the lookup table.
    degree : int or None, optional
        Odd polynomial instead of the lookup table.
    seed : int, optional
        Seed of the identification commands.
    """

    name = "feedforward-error"
    summary = ("seed 003: tracking error identified against velocity on the bare table, "
               "added to the command (Elkhoraibi & Mosalam 2007)")

    def __init__(self, v_max: float = 0.6, levels=(0.25, 0.5, 1.0), band_hz=(0.5, 10.0),
                 duration_s: float = 6.0, n_bins: int = 20, degree=None, seed: int = 0):
        super().__init__(v_max=v_max, levels=levels, band_hz=band_hz, duration_s=duration_s,
                         n_bins=n_bins, degree=degree, seed=seed)


# --------------------------------------------------------------------------------------
# the lab-module protocol
def assemble(p: ParamSet, ground_acc: np.ndarray, compensator: Compensator, ideal: bool,
             rng: np.random.Generator):
    """Partition, loading system and design figures of one run.

    Parameters
    ----------
    p : ParamSet
    ground_acc : ndarray
        Ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
    compensator : Compensator
        Table-channel compensator (ignored with ``ideal``).
    ideal : bool
    rng : numpy.random.Generator

    Returns
    -------
    (partition, loading, info) : tuple
    """
    dt, _ = loop_steps(p)
    n_steps = len(ground_acc) - 1
    s = support_structure(p)
    integ = make_integrator(p["substructure.integrator"], s.M, s.C, s.K, dt)
    partition = DisplacementPartition(s, integ, ground_acc, dt, "support",
                                      highpass_hz=p["table.highpass_hz"])
    d = insulator_design(p)
    (act,) = actuator_specs(p)
    f_c, z_c = coupled_frequencies(p)
    info = {"insulator": {"height_m": d.height, "mass_kg": round(d.total_mass, 2),
                          "frequency_hz": round(d.frequency_hz, 4),
                          "damping_pct": round(100 * d.damping_ratio, 3),
                          "porcelain_alone_hz": round(d.rod_frequency_hz, 3),
                          "flange_stiffness_Nm_rad": round(d.flange_stiffness, 1),
                          "failure_strain": p["insulator.failure_strain"]},
            "support": {"mass_kg": float(s.M[0, 0]), "stiffness_N_m": round(float(s.K[0, 0]), 1),
                        "damping_N_s_m": round(float(s.C[0, 0]), 2),
                        "frequency_hz": p["support.frequency_hz"],
                        "f_ss_over_f_ins": round(p["support.frequency_hz"] / d.frequency_hz, 4)},
            "whole_structure_modes": {"frequency_hz": [round(float(x), 4) for x in f_c[:2]],
                                      "damping_pct": [round(100 * float(x), 3) for x in z_c[:2]]}}
    if ideal:
        ratio = d.total_mass / float(s.M[0, 0])
        if ratio >= partition.explicit_mass_ratio_limit():
            raise InputError(f"--ideal: the insulator ({d.total_mass:.4g} kg) is {ratio:.2f} of "
                             f"the support mass; the ideal table's explicit coupling needs < 1/3 "
                             "(raise support.mass)")
        loading = IdealTableLoading(p, partition, n_steps)
    else:
        if isinstance(compensator, dict):
            compensator = compensator["table"]
        needs_model = not isinstance(compensator, FeedforwardError) and \
            type(compensator) is not Compensator
        compensator.reset(table_plant_model(p, with_model=needs_model))
        loading = TableLoading(p, compensator, n_steps, rng)
        m_move = p["table.platform_mass"] + d.total_mass
        info["table"] = {"control": p["table.control"],
                         "oil_column_hz": round(math.sqrt(act.oil_stiffness_n_m / m_move) / (2 * math.pi), 2),
                         "valve_velocity_gain_m_s_per_v": round(act.velocity_capacity_m_s / act.voltage_limit_v, 5)}
        if isinstance(compensator, FeedforwardError) and compensator.poly is None:
            tv, te = compensator.table_v, compensator.table_e
            slope = float(te[-1] / tv[-1]) if tv[-1] > 0 else 0.0
            info["feedforward_error"] = {"v_max_m_s": round(float(tv[-1]), 4),
                                         "error_at_v_max_mm": round(1e3 * float(te[-1]), 3),
                                         "equivalent_delay_ms": round(1e3 * slope, 3)}
    return partition, loading, info


def outputs(p: ParamSet, record, ground_acc: np.ndarray) -> None:
    """Add the named outputs: hybrid, virtual conventional test, exact linear model.

    ``hybrid``: support displacement and absolute acceleration computed,
    insulator top acceleration, base strain (−x gauge) and base force measured.
    ``reference``: the virtual conventional shake-table test
    (:func:`conventional_test`) on the same ground motion.
    ``reference_target``: the exact response of the linearised whole model
    (:func:`linear_reference`).

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.
    record : Record
        The run's histories.
    ground_acc : ndarray
        Ground acceleration at the loop step from t = 0, m/s².
    """
    n = record.n
    record.add("hybrid.support.disp", record["comp.support.rel_disp"])
    record.add("hybrid.support.abs_acc", record["comp.support.abs_acc"])
    record.add("hybrid.insulator.top_abs_acc", record["insulator.top_acc_measured"])
    record.add("hybrid.insulator.base_strain", record["insulator.strain_a"])
    record.add("hybrid.insulator.base_force", record["interface.force"])
    cst = conventional_test(p, ground_acc)
    lin = linear_reference(p, ground_acc)
    for name in OUTPUTS:
        record.add(f"reference.{name}", cst[name][1:n + 1])
        record.add(f"reference_target.{name}", lin[name][1:n + 1])


def identify_sdof(base: np.ndarray, top: np.ndarray, dt: float, lowpass_hz: float = 15.0,
                  decimate: int = 10) -> tuple[float, float]:
    """Frequency and damping of the insulator from its base and top accelerations.

    A second-order ARX model ``y_k + a1 y_{k−1} + a2 y_{k−2} = b0 x_k + b1 x_{k−1}
    + b2 x_{k−2}`` (x base, y top acceleration) fitted by least squares after
    a zero-phase low-pass (4th-order Butterworth) and decimation, which keep
    the first mode and drop the higher ones; the frequency and damping are
    those of its pole pair. Unlike the peak of an H1 transfer-function
    estimate it does not need the base to be excited at the insulator's
    frequency (on a support the insulator acts as a tuned mass and notches
    its own base motion there).

    Parameters
    ----------
    base, top : ndarray
        Base (input) and top (output) absolute accelerations, equal length, m/s².
    dt : float
        Sample interval, s.
    lowpass_hz : float, optional
        Low-pass corner, Hz.
    decimate : int, optional
        Keep every ``decimate``-th sample after the low-pass.

    Returns
    -------
    (f_hz, zeta) : tuple of float
        NaN when the records are too short (< 1 s).
    """
    from scipy import signal
    x, y = np.asarray(base, float), np.asarray(top, float)
    if len(x) * dt < 1.0 or not np.any(x):
        return float("nan"), float("nan")
    bb, aa = signal.butter(4, lowpass_hz, fs=1 / dt)
    xf = signal.filtfilt(bb, aa, x)[::decimate]
    yf = signal.filtfilt(bb, aa, y)[::decimate]
    n = len(xf)
    A = np.column_stack([-yf[1:n - 1], -yf[:n - 2], xf[2:], xf[1:n - 1], xf[:n - 2]])
    th, *_ = np.linalg.lstsq(A, yf[2:], rcond=None)
    poles = np.roots([1.0, th[0], th[1]]).astype(complex)
    s = np.log(poles) / (dt * decimate)
    s = s[np.imag(s) > 0]
    if s.size == 0:
        return float("nan"), float("nan")
    wn = float(np.abs(s[0]))
    return wn / (2 * math.pi), float(-np.real(s[0]) / wn)


def free_vibration(p: ParamSet, duration_s: float = 6.0, pulse_s: float = 0.01,
                   pulse_acc: float = 2.0) -> tuple[float, float, np.ndarray]:
    """Identify the insulator's frequency and damping from a free-vibration run in MuJoCo.

    The fixed-base insulator model is kicked by a half-sine base-acceleration
    pulse, then rings freely; the frequency is the number of cycles over the
    time between the first and last upward zero crossing of the top's
    displacement relative to the base (after 0.5 s, higher modes gone), the
    damping the logarithmic decrement of its positive peaks.

    Parameters
    ----------
    p : ParamSet
    duration_s : float, optional
        Length of the run, s.
    pulse_s : float, optional
        Duration of the half-sine pulse, s.
    pulse_acc : float, optional
        Its peak acceleration, m/s².

    Returns
    -------
    (f_hz, zeta, top_disp) : tuple
        Frequency (Hz), damping ratio, and the top displacement history (m).
    """
    dt, _ = loop_steps(p)
    sp = Specimen(build_physical(p, ideal=True), dt, rk4_physics_step(p), integrator="rk4")
    site = mujoco.mj_name2id(sp.model, mujoco.mjtObj.mjOBJ_SITE, "insulator_top")
    n = int(round(duration_s / dt))
    x = np.zeros(n)
    g = sp.model.opt.gravity
    for k in range(n):
        t = (k + 0.5) * dt
        g[0] = -pulse_acc * math.sin(math.pi * t / pulse_s) if t < pulse_s else 0.0
        sp.advance()
        x[k] = sp.data.site_xpos[site][0]
    t = dt * np.arange(1, n + 1)
    keep = t > 0.5
    tt, xx = t[keep], x[keep]
    up = np.flatnonzero((xx[:-1] < 0) & (xx[1:] >= 0))
    tz = tt[up] - xx[up] * (tt[up + 1] - tt[up]) / (xx[up + 1] - xx[up])
    f = (len(tz) - 1) / (tz[-1] - tz[0])
    peaks = np.array([np.max(xx[up[i]:up[i + 1]]) for i in range(len(up) - 1)])
    zeta = float(np.log(peaks[0] / peaks[-1]) / (2 * math.pi * (len(peaks) - 1)))
    return float(f), zeta, x


def table_spectra(record, dt: float, periods_s=None, damping: float = 0.05) -> dict:
    """Spectral acceleration of the achieved table motion against its target.

    The target acceleration is the second difference of the table's
    displacement target (what the table was asked to do); the achieved one is
    the platform's true acceleration.

    Parameters
    ----------
    record : Record
    dt : float
        Loop step, s.
    periods_s : array_like, optional
        Periods, s (default: 0.02–1 s, 40 values).
    damping : float, optional
        Oscillator damping ratio.

    Returns
    -------
    dict
        ``periods_s``, ``sa_target_g``, ``sa_achieved_g``, ``ratio``, and
        ``short_period_error_pct``: the mean ``|ratio − 1|`` over periods
        0.03–0.1 s (10–33 Hz), %.
    """
    from vlab.motion import response_spectrum
    per = np.geomspace(0.02, 1.0, 40) if periods_s is None else np.asarray(periods_s, float)
    x = np.concatenate([[0.0], record["table.target"]])
    a_t = np.zeros_like(x)
    a_t[1:-1] = (x[2:] - 2 * x[1:-1] + x[:-2]) / dt ** 2
    a_m = np.concatenate([[0.0], record["table.acc_true"]])
    sa_t = response_spectrum(a_t, dt, 1 / per, damping) / G
    sa_m = response_spectrum(a_m, dt, 1 / per, damping) / G
    ratio = sa_m / np.maximum(sa_t, 1e-12)
    short = (per >= 0.03) & (per <= 0.1)
    return {"periods_s": per, "sa_target_g": sa_t, "sa_achieved_g": sa_m, "ratio": ratio,
            "short_period_error_pct": float(100 * np.mean(np.abs(ratio[short] - 1)))}


def extra_report(p: ParamSet, record, ideal: bool) -> dict:
    """Insulator frequency (RTHS and CST), peak base strain, table spectra, hold-down.

    The insulator's frequency and damping are identified from each test's
    records (:func:`identify_sdof`: table or support-top acceleration in,
    insulator-top acceleration out), as the seed compared 5.13 Hz (RTHS) with
    4.87 Hz (CST).

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.
    record : Record
        The run's histories, with the outputs.
    ideal : bool
        The run had the ideal loading system.

    Returns
    -------
    dict
    """
    dt, _ = loop_steps(p)
    d = insulator_design(p)
    f_rths, z_rths = identify_sdof(record["table.acc_measured"],
                                   record["hybrid.insulator.top_abs_acc"], dt)
    f_cst, z_cst = identify_sdof(record["reference.support.abs_acc"],
                                 record["reference.insulator.top_abs_acc"], dt)
    eps_h = float(np.max(np.abs(record["hybrid.insulator.base_strain"])))
    eps_r = float(np.max(np.abs(record["reference.insulator.base_strain"])))
    fail = p["insulator.failure_strain"]
    out = {"insulator_frequency_hz": {"design": round(d.frequency_hz, 4),
                                      "rths": round(f_rths, 4), "cst": round(f_cst, 4),
                                      "difference_pct": round(100 * (f_rths - f_cst) / f_cst, 3),
                                      "damping_pct_rths": round(100 * z_rths, 3),
                                      "damping_pct_cst": round(100 * z_cst, 3)},
           "base_strain": {"peak_rths": eps_h, "peak_cst": eps_r,
                           "difference_pct": round(100 * (eps_h - eps_r) / eps_r, 3) if eps_r else 0.0,
                           "failure_strain": fail, "peak_ratio_rths": round(eps_h / fail, 4),
                           "peak_ratio_cst": round(eps_r / fail, 4)}}
    if not ideal:
        sp = table_spectra(record, dt)
        out["table_spectrum"] = {"periods_s": [round(float(x), 4) for x in sp["periods_s"]],
                                 "ratio_achieved_to_target": [round(float(x), 4) for x in sp["ratio"]],
                                 "short_period_error_pct": round(sp["short_period_error_pct"], 3)}
        mom = float(np.max(np.abs(record["table.holddown_moment"])))
        out["holddown"] = {"peak_overturning_moment_Nm": round(mom, 1),
                           "peak_beam_force_N": round(mom / HOLDDOWN_ARM, 1)}
        out["stroke_demand_m"] = round(float(np.max(np.abs(record["table.stroke"]))), 5)
    return out


# --------------------------------------------------------------------------------------
# parametric study hooks (vlab.sweep)
def sweep_metrics(p: ParamSet, result) -> dict:
    """Lab metrics of one case of a parametric study.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.
    result : vlab.rehearsal.Result
        The case's rehearsal.

    Returns
    -------
    dict
        ``f_ss_hz``, ``f_ins_hz``, ``f_ss_over_f_ins``, ``peak_base_strain``
        (largest of the two gauges, RTHS), ``peak_base_strain_ratio`` (over
        the failure strain), the same for the conventional test
        (``cst_peak_base_strain``, ``cst_peak_base_strain_ratio``), peak
        absolute accelerations of the support top and the insulator top (g),
        and the table's stroke demand (m).
    """
    rec = result.record
    d = insulator_design(p)
    fail = p["insulator.failure_strain"]
    n = rec.n
    out = {"f_ss_hz": p["support.frequency_hz"], "f_ins_hz": round(d.frequency_hz, 4),
           "f_ss_over_f_ins": round(p["support.frequency_hz"] / d.frequency_hz, 4)}
    if n == 0:
        return out
    eps = max(float(np.max(np.abs(rec["insulator.strain_a"]))),
              float(np.max(np.abs(rec["insulator.strain_b"]))))
    eps_c = float(np.max(np.abs(rec["reference.insulator.base_strain"])))
    out.update({"peak_base_strain": eps, "peak_base_strain_ratio": eps / fail,
                "cst_peak_base_strain": eps_c, "cst_peak_base_strain_ratio": eps_c / fail,
                "peak_support_abs_acc_g": float(np.max(np.abs(rec["hybrid.support.abs_acc"]))) / G,
                "peak_top_abs_acc_g": float(np.max(np.abs(rec["hybrid.insulator.top_abs_acc"]))) / G})
    if "table.stroke" in rec:
        out["stroke_demand_m"] = float(np.max(np.abs(rec["table.stroke"])))
    return out


def sweep_plot(rows: list, path) -> None:
    """Peak base strain against f_ss/f_ins, one line per support damping ratio (seed 003, Fig. 7).

    Solid: RTHS; dashed: the virtual conventional test; right axis: the
    strain over the failure strain; top axis: the support frequency.

    Parameters
    ----------
    rows : list of dict
        ``results.csv`` rows (:func:`vlab.sweep.run_sweep`).
    path : str or Path
        PNG file to write.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ok = [r for r in rows if r.get("peak_base_strain") not in (None, "")]
    fig, ax = plt.subplots(figsize=(7.5, 4.8), dpi=120)
    zkey = "support.damping_ratio"
    zetas = sorted({float(r.get(zkey, 0.01)) for r in ok})
    for i, z in enumerate(zetas):
        sel = sorted((r for r in ok if float(r.get(zkey, 0.01)) == z),
                     key=lambda r: float(r["f_ss_over_f_ins"]))
        x = [float(r["f_ss_over_f_ins"]) for r in sel]
        color = f"C{i}"
        ax.plot(x, [1e6 * float(r["peak_base_strain"]) for r in sel], "o-", color=color,
                label=f"RTHS ζ = {100 * z:g} %")
        if all(r.get("cst_peak_base_strain") not in (None, "") for r in sel):
            ax.plot(x, [1e6 * float(r["cst_peak_base_strain"]) for r in sel], "--", color=color,
                    alpha=0.7, label=f"conventional test ζ = {100 * z:g} %")
    ax.set_xlabel("f_ss / f_ins")
    ax.set_ylabel("peak base strain (µε)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    if ok:
        f_ins = float(ok[0]["f_ins_hz"])
        fail = float(ok[0]["peak_base_strain"]) / float(ok[0]["peak_base_strain_ratio"])
        top = ax.secondary_xaxis("top", functions=(lambda r: r * f_ins, lambda f: f / f_ins))
        top.set_xlabel("support frequency f_ss (Hz)")
        right = ax.secondary_yaxis("right", functions=(lambda e: e * 1e-6 / fail,
                                                        lambda q: q * fail * 1e6))
        right.set_ylabel("peak strain / failure strain")
    fig.suptitle("Peak insulator base strain against the support frequency (seed 003, Fig. 7)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def preset():
    """The berkeley-insulator :class:`~vlab.labs.Preset`."""
    import sys

    from vlab.labs import Preset, compensators_with
    m = sys.modules[__name__]
    return Preset(
        id="berkeley-insulator",
        title="230-kV porcelain insulator post on a 1.22 m shake table, SDOF support structure "
              "computed",
        partition="displacement",
        source="seed 003: Günay, Mosalam & Takhirov, RTHS on a shaking table for IEEE 693",
        params=m.PARAMS,
        actuators=m.ACTUATORS,
        sensors=m.SENSORS,
        outputs=m.OUTPUTS,
        compensators=compensators_with(TableFeedforwardError),
        default_compensator="feedforward-error",
        default_motion="synthetic:ieee693?level=high&damping=0.02&f_min=1&seed=1",
        default_pga_g=0.5,
        module=m,
    )


#: columns ``vlab sweep`` prints
SWEEP_SUMMARY = ("f_ss_over_f_ins", "peak_base_strain", "peak_base_strain_ratio",
                 "cst_peak_base_strain", "stroke_demand_m")

#: PGA of a parametric study on the default motion: the High level (0.5 g) on flexible
#: supports (f_ss ≈ 2 Hz, ζ = 1 %) asks the table for ≈ 1.8 m/s, twice its 0.889 m/s.
SWEEP_PGA_G = 0.2


def sweep_defaults(p: ParamSet) -> dict:
    """Defaults of a parametric study: the default motion scaled to 0.2 g.

    At 0.2 g the most flexible support of the seed's study (1.9 Hz, 1 %)
    needs ≈ 0.07 m of stroke and ≈ 0.72 m/s of the table, within its ±127 mm
    and 889 mm/s; strains scale linearly with the level.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    dict
    """
    return {"pga_g": SWEEP_PGA_G}
