r"""ub-3story: unified force-based real-time dynamic hybrid simulation (seed 000).

The whole structure is a 3-storey linear shear building (LABS.md, ub-3story);
the middle storey is built on a small shake table with a hydraulic actuator
at its top, the base storey and the top storey are computed
(:mod:`vlab.hybrid.unified`). Mass splitting ``alpha_m`` and load splitting
``alpha_l``, ``alpha_p`` decide who applies what: the five cases of the seed's
proof-of-concept are ``--set alpha_m=… --set alpha_l=… --set alpha_p=…`` with
(0.77, 0, 0), (0, 0.5, 0.5), (0, 1, 1), (0, 0, 0), (0, 1, 0).

Storey and hardware parameters are a documented *(choice)* at pilot scale:

* every storey 50 kg, 5·10⁴ N/m, 350 N·s/m (modes 2.24, 6.28, 9.07 Hz with
  4.9, 13.8, 19.9 % damping: all three inside the seed's 1–10 Hz plot; the
  seed's peak amplitude ≈ 8 suggests a model at least this damped — with
  ζ₁ ≈ 2 % every 0.1 ms of loading-system timing error costs several % of
  response);
* a 100 kg platform on a 25 kN table actuator (1.2·10⁻³ m², 21 MPa, ±0.15 m,
  oil column 2.7·10⁷ N/m) in displacement control: P on the LVDT, velocity
  and spool-lag (``τ_v ẍ``) feed-forward of the reference, ΔP stabilisation;
* a 3.15 kN actuator (1.5·10⁻⁴ m², ±0.15 m, oil column 2.5·10⁶ N/m) on a
  reaction frame, its 2 kg ram pushing on the specimen's floor through a
  2·10⁴ N/m series spring (dynamic force control, the default) or a
  5·10⁷ N/m load cell (force and effective-force control);
* the reduced-mass specimen carries ``specimen.mass_fraction`` of the floor
  mass (default ``1 − alpha_m``: 11.5 kg in case 1); the storey's columns
  are instrumented for shear (the restoring force the base needs).

The test's ground motion is the record high-passed at ``table.highpass_hz``
(the part a table of finite stroke can reproduce, :func:`test_motion`); the
base substructure, the table's displacement reference and the reference
simulation all use it, ``reference_target`` keeps the raw record.

Computational side: base storey and top substructure (``structure.top_storeys``
storeys; ``structure.top_model`` = full, guyan or modal with
``structure.top_reduced_dofs`` retained DOFs) integrated explicitly at the
loop rate, the top driven by the experimental floor's displacement and
velocity (``unified.top_coupling``). Compensation (seed 000):
``actuator.control`` = ``series-spring`` (displacement control through a
series spring with displacement feedback), ``effective-force`` (force loop
with natural-velocity-feedback compensation) or ``force`` (the same loop
without it); ``--compensator`` = ``none`` (default), ``smith`` (Smith
predictor), ``cross`` (cross-compensation of the table's and the actuator's
delays, ``cross.mode``) or any of the library's, given the loop models and
the delays identified on the virtual set-up before the test
(:func:`identify_channels`).
"""

from __future__ import annotations

import functools
import math
from typing import Mapping, Optional, Sequence

import mujoco
import numpy as np

from vlab import mjcf
from vlab.errors import InputError
from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.cross_compensation import CrossCompensation
from vlab.controllers.effective_force import EffectiveForceControl
from vlab.controllers.series_spring import SeriesSpringForceControl
from vlab.controllers.smith import SmithPredictor
from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure
from vlab.hybrid.unified import (LoadSplit, ThreeWayPartition, UnifiedPartition,
                                 partition_shear_building, reduce_top)
from vlab.loading.hydraulics import (HydraulicActuatorSpec, ServoValve,
                                     add_ram_through_load_cell)
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import Sensor, SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab.loading.table import displacement_reference
from vlab import params
from vlab.params import Param, ParamSet
from vlab.specimen import Specimen
from vlab.record import WritesColumns

G = 9.80665

PARAMS = (
    Param("alpha_m", 0.0, "-", "mass splitting: virtual share of the experimental mass, its "
          "inertia applied by the actuator", minimum=0.0, maximum=0.95),
    Param("alpha_l", 0.5, "-", "load splitting: share of the base-acceleration load applied by "
          "the table (the rest by the actuator)", minimum=0.0, maximum=1.0),
    Param("alpha_p", 0.5, "-", "load splitting: share of the top force applied by the table as an "
          "equivalent base acceleration (the rest by the actuator)", minimum=0.0, maximum=1.0),
    Param("specimen.mass_fraction", 0.0, "-", "share of the floor mass physically built; "
          "0: 1 − alpha_m, as the formulation assumes", minimum=0.0, maximum=1.0),
    Param("structure.storey_mass", 50.0, "kg", "mass of every floor", minimum=0.1),
    Param("structure.storey_stiffness", 5.0e4, "N/m", "stiffness of every storey", minimum=1.0),
    Param("structure.storey_damping", 350.0, "N·s/m", "storey dashpot of every storey",
          minimum=0.0),
    Param("structure.top_storeys", 1, "-", "storeys of the top computational substructure "
          "(1: the 3-storey model)", minimum=1, maximum=40),
    Param("structure.top_model", "full", "-", "model of the top substructure integrated in the "
          "loop", choices=("full", "guyan", "modal")),
    Param("structure.top_reduced_dofs", 2, "-", "retained DOFs of a guyan (master floors) or "
          "modal (modes) top model", minimum=1, maximum=40),
    Param("unified.force_extrapolation", 2, "-", "order of the extrapolation of the measured "
          "shear and drift to the end of the step", minimum=0, maximum=2),
    Param("unified.history_window", 6, "-", "samples of the least-squares fit that "
          "extrapolates the measured shear and drift (order + 1: Lagrange)", minimum=1, maximum=16),
    Param("unified.virtual_inertia", "equilibrium", "-", "estimate of the floor acceleration of "
          "the virtual mass", choices=("equilibrium", "measured")),
    Param("unified.top_coupling", "displacement", "-", "the top substructure is driven by the "
          "experimental floor's displacement and velocity (the seed's) or by its acceleration",
          choices=("displacement", "acceleration")),
    Param("loop.rate_hz", 1000.0, "Hz", "control (loop) rate; 1000, 1024, 2048, 4096 …",
          minimum=100.0, maximum=20000.0),
    Param("loop.dt_physics_s", 0.0, "s",
          "MuJoCo physics step; must divide the control step (0: control step / 5)", minimum=0.0),
    Param("substructure.integrator", "central-difference", "-",
          "integrator of the computed substructures",
          choices=("central-difference", "cr", "kr-alpha", "exact", "rk4")),
    Param("table.platform_mass", 100.0, "kg", "shake-table platform and ram mass", minimum=1.0),
    Param("table.kp", 1500.0, "V/m", "table servo-controller proportional gain", minimum=0.0),
    Param("table.ki", 0.0, "V/(m·s)", "table servo-controller integral gain", minimum=0.0),
    Param("table.kd", 0.0, "V·s/m", "table servo-controller derivative gain", minimum=0.0),
    Param("table.dp_gain", 9.0e-5, "V/N", "differential-pressure feedback gain", minimum=0.0),
    Param("table.dp_highpass_hz", 0.5, "Hz", "high-pass on the differential-pressure feedback",
          minimum=0.0),
    Param("table.velocity_feedforward", 1.0, "-", "total fraction of the reference velocity "
          "fed forward to the table valve, the P term's one-step lead kp·g_v·Δt included "
          "(1: no lag)", minimum=0.0, maximum=1.5),
    Param("table.valve_lead", True, "-", "feed the reference acceleration forward too (times "
          "the spool time constant): a flat displacement response"),
    Param("table.highpass_hz", 0.25, "Hz", "high-pass of the record (zero phase, offline): the "
          "test's ground motion and the table's displacement", minimum=0.01, maximum=2.0),
    Param("table.stroke", 0.15, "m", "table actuator stroke (±)", minimum=1e-3),
    Param("table.piston_area", 1.2e-3, "m²", "table actuator piston area", minimum=1e-6),
    Param("table.rated_flow", 1.0e-3, "m³/s", "table servo-valve rated flow", minimum=1e-7),
    Param("actuator.control", "series-spring", "-", "inner loop of the actuator",
          choices=("effective-force", "force", "series-spring")),
    Param("actuator.piston_area", 1.5e-4, "m²", "actuator piston area", minimum=1e-6),
    Param("actuator.oil_volume", 5.0e-5, "m³", "actuator chamber volume", minimum=1e-7),
    Param("actuator.rated_flow", 1.5e-4, "m³/s", "actuator servo-valve rated flow", minimum=1e-7),
    Param("actuator.stroke", 0.15, "m", "actuator stroke (±)", minimum=1e-3),
    Param("actuator.ram_mass", 2.0, "kg", "actuator ram mass", minimum=0.01),
    Param("actuator.load_cell_stiffness", 5.0e7, "N/m", "load cell stiffness (force and "
          "effective-force control)", minimum=1e3),
    Param("actuator.series_stiffness", 2.0e4, "N/m", "series spring (series-spring control)",
          minimum=1e2),
    Param("actuator.force_bandwidth_hz", 30.0, "Hz", "force loop corner ω_f/2π", minimum=0.5),
    Param("actuator.velocity_compensation", 1.0, "-", "share of the natural velocity feedback "
          "cancelled by effective-force control", minimum=0.0, maximum=1.5),
    Param("actuator.valve_lead", True, "-", "compensate the spool lag with the measured "
          "acceleration (velocity compensation, or the piston loop's feed-forward)"),
    Param("actuator.displacement_bandwidth_hz", 15.0, "Hz", "piston loop bandwidth "
          "(series-spring control)", minimum=0.5),
    Param("actuator.velocity_feedforward", 1.0, "-", "total velocity feed-forward of the piston "
          "loop, the P term's one-step lead included (series-spring control)", minimum=0.0,
          maximum=1.5),
    Param("actuator.dp_gain", 0.0, "V/N", "differential-pressure feedback of the piston loop "
          "(series-spring control; too slow at 1 kHz for the ram's oil-column mode)",
          minimum=0.0),
    Param("actuator.dp_highpass_hz", 30.0, "Hz", "high-pass on the actuator's differential-"
          "pressure feedback", minimum=0.1),
    Param("hydraulics.supply_pressure", 21.0e6, "Pa", "supply pressure of both actuators",
          minimum=1e5),
    Param("hydraulics.bulk_modulus", 1.4e9, "Pa", "effective bulk modulus of the oil", minimum=1e7),
    Param("hydraulics.valve_time_constant", 0.002, "s", "servo-valve time constant",
          minimum=1e-5),
    Param("cross.mode", "lead", "-", "cross-compensation: lead both channels, or delay the faster",
          choices=("lead", "align")),
    Param("sensors.acc_noise", 0.02, "m/s²", "accelerometer noise RMS", minimum=0.0),
    Param("sensors.force_noise", 0.5, "N", "load-cell and shear noise RMS", minimum=0.0),
    Param("sensors.lvdt_noise", 2.0e-6, "m", "LVDT noise RMS", minimum=0.0),
    Param("sensors.velocity_noise", 1.0e-4, "m/s", "velocity transducer noise RMS", minimum=0.0),
    Param("sensors.adc_bits", 16, "bit", "A/D resolution over each sensor's range",
          minimum=8, maximum=32),
    Param("specimen.file", "", "-", "MJCF of the physical half (empty: vlab/assets/ub-3story.xml); "
          "what it says is the specimen"),
)
#: the shipped specimen file (vlab/assets/)
SPECIMEN_FILE = "ub-3story.xml"

ACTUATORS = ("table", "actuator")
N_BASE = 1
#: broadband excitation of the seed's frequency-response comparison
FRF_MOTION = "synthetic:white-noise?duration=120&f_low=0.3&f_high=20&rms_g=0.03&seed=7"


def n_floors(p: ParamSet) -> int:
    """Floors of the whole structure: base, experimental, top."""
    return N_BASE + 1 + int(p["structure.top_storeys"])


def outputs_for(p: ParamSet) -> tuple[str, ...]:
    """Named outputs: displacement and absolute acceleration of every floor."""
    out = []
    for i in range(1, n_floors(p) + 1):
        out += [f"floor{i}.disp", f"floor{i}.abs_acc"]
    return tuple(out)


OUTPUTS = outputs_for(ParamSet(PARAMS))


def split(p: ParamSet) -> LoadSplit:
    """The mass and load splitting of the run."""
    return LoadSplit(p["alpha_m"], p["alpha_l"], p["alpha_p"])


def three_way(p: ParamSet) -> ThreeWayPartition:
    """The whole structure split into base storey, experimental storey 2 and the top."""
    n = n_floors(p)
    return partition_shear_building([p["structure.storey_mass"]] * n,
                                    [p["structure.storey_stiffness"]] * n,
                                    [p["structure.storey_damping"]] * n, N_BASE + 1)


def experimental_storey(p: ParamSet) -> tuple[float, float]:
    """Stiffness (N/m) and damping (N·s/m) of the built storey, as the specimen file says.

    The storey's columns are the spring–dashpot actuator ``columns`` of the
    specimen (``biasprm = 0 −k −c``), read from the compiled model with the
    parameters' edits.

    Parameters
    ----------
    p : ParamSet
    """
    model = build_physical(p, ideal=True).compile()
    a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "columns")
    if a < 0:
        raise InputError("the ub-3story specimen file has no actuator 'columns' (the storey's "
                         "spring and dashpot)")
    bias = model.actuator_biasprm[a]
    return float(-bias[1]), float(-bias[2])


def whole_structure(p: ParamSet) -> LinearStructure:
    """The whole shear building (the reference), its storey 2 as built in the specimen file.

    Parameters
    ----------
    p : ParamSet
    """
    n = n_floors(p)
    k, c = [p["structure.storey_stiffness"]] * n, [p["structure.storey_damping"]] * n
    k[N_BASE], c[N_BASE] = experimental_storey(p)
    return partition_shear_building([p["structure.storey_mass"]] * n, k, c, N_BASE + 1).whole


def top_model(p: ParamSet):
    """The top substructure as integrated (:func:`vlab.hybrid.unified.reduce_top`)."""
    kind = p["structure.top_model"]
    top = three_way(p).top
    n_keep = None if kind == "full" else min(int(p["structure.top_reduced_dofs"]), top.n_dof)
    return reduce_top(top, kind, n_keep)


def built_mass(p: ParamSet) -> float:
    """Mass of the specimen's floor as built, kg."""
    frac = p["specimen.mass_fraction"] or (1.0 - p["alpha_m"])
    return frac * p["structure.storey_mass"]


def loop_steps(p: ParamSet) -> tuple[float, float]:
    """Control step and physics step (automatic: five substeps), s."""
    return params.loop_steps(p, 5)


def actuator_specs(p: ParamSet) -> tuple[HydraulicActuatorSpec, HydraulicActuatorSpec]:
    """Table and actuator hydraulics."""
    return (HydraulicActuatorSpec.from_params(p, "table", 2e-12, oil_volume_m3=3e-4),
            HydraulicActuatorSpec.from_params(p, "actuator", 1e-12))


def coupling_stiffness(p: ParamSet) -> float:
    """Stiffness between the ram and the floor: load cell, or the series spring, N/m."""
    if p["actuator.control"] == "series-spring":
        return p["actuator.series_stiffness"]
    return p["actuator.load_cell_stiffness"]


def build_physical(p: ParamSet, ideal: bool = False) -> mujoco.MjSpec:
    """The MuJoCo model of the physical half: the specimen file, edited by ``--set``.

    Realistic: the file (``specimen.file``, default ``vlab/assets/ub-3story.xml``)
    with what the parameters change written into it; ideal: the storey alone
    with the file's values of its elements (:func:`vlab.mjcf.specimen_model`).

    Parameters
    ----------
    p : ParamSet
    ideal : bool
        The ideal loading system's model.
    """
    p0 = ParamSet(PARAMS)
    return mjcf.specimen_model(design_physical, p, p0, mjcf.specimen_file(p, SPECIMEN_FILE),
                               variant=(ideal,), shipped_variant=(False,),
                               option=(loop_steps(p)[1], "implicitfast"),
                               default_option=(loop_steps(p0)[1], "implicitfast"))


def design_physical(p: ParamSet, ideal: bool = False) -> mujoco.MjSpec:
    """The design of the physical half, built with MjSpec from the parameters.

    ``vlab/assets/ub-3story.xml`` was generated from it at the defaults.

    Realistic: table platform (slide joint, rollers' viscous friction), the
    specimen's floor on its storey (slide joint relative to the platform; the
    columns are a spring-dashpot "actuator" whose force is the measured shear),
    the actuator's ram on the load-cell (or series-spring) joint on the floor,
    and the two oil columns. Ideal: the storey alone, in the table's frame.

    Parameters
    ----------
    p : ParamSet
    ideal : bool
        The storey alone.
    """
    spec = mujoco.MjSpec()
    spec.modelname = "ub-3story" + ("-ideal" if ideal else "")
    slide, box = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtGeom.mjGEOM_BOX
    S, OBJ = mujoco.mjtSensor, mujoco.mjtObj
    k, c = p["structure.storey_stiffness"], p["structure.storey_damping"]
    world = spec.worldbody
    world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1], rgba=[0.85, 0.85, 0.85, 1],
                   contype=0, conaffinity=0)
    if ideal:
        base = world
    else:
        base = world.add_body(name="table", pos=[0, 0, 0.06])
        base.add_joint(name="table", type=slide, axis=[1, 0, 0], damping=100.0)
        base.add_geom(name="platform", type=box, size=[0.4, 0.3, 0.05],
                      mass=p["table.platform_mass"], rgba=[0.3, 0.35, 0.45, 1], contype=0,
                      conaffinity=0)
        base.add_site(name="table_acc")
        frame = world.add_body(name="reaction_frame", pos=[0.85, 0, 0.5])
        frame.add_geom(type=box, size=[0.05, 0.3, 0.5], rgba=[0.4, 0.4, 0.4, 1], contype=0,
                       conaffinity=0, mass=1.0)
    floor = base.add_body(name="floor2", pos=[0, 0, 0.55])
    floor.add_joint(name="storey2", type=slide, axis=[1, 0, 0])
    floor.add_geom(name="floor2_slab", type=box, size=[0.25, 0.25, 0.03], mass=built_mass(p),
                   rgba=[0.75, 0.55, 0.3, 1], contype=0, conaffinity=0)
    for sx in (-0.22, 0.22):
        for sy in (-0.22, 0.22):
            floor.add_geom(type=box, size=[0.01, 0.01, 0.25], pos=[sx, sy, -0.27], mass=0.0,
                           rgba=[0.2, 0.2, 0.2, 1], contype=0, conaffinity=0)
    floor.add_site(name="floor2_acc")
    # The columns: spring and dashpot as an actuator whose force is the storey shear.
    col = spec.add_actuator(name="columns", target="storey2", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    col.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    col.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    col.gainprm = [0.0] * 10
    bias = [0.0] * 10
    bias[1], bias[2] = -k, -c
    col.biasprm = bias
    col.ctrllimited = False
    spec.add_sensor(name="floor2_acc", type=S.mjSENS_ACCELEROMETER, objtype=OBJ.mjOBJ_SITE,
                    objname="floor2_acc")
    spec.add_sensor(name="storey2_lvdt", type=S.mjSENS_JOINTPOS, objtype=OBJ.mjOBJ_JOINT,
                    objname="storey2")
    spec.add_sensor(name="storey2_shear", type=S.mjSENS_ACTUATORFRC, objtype=OBJ.mjOBJ_ACTUATOR,
                    objname="columns")
    if ideal:
        return spec
    table_act, act = actuator_specs(p)
    table_act.add_to_spec(spec, "table", "table", on_tendon=False)
    add_ram_through_load_cell(spec, floor, act, "actuator", ("table", "storey2"),
                              coupling_stiffness(p), p["actuator.ram_mass"],
                              x=0.27, length=0.52, radius=0.02)
    for name, typ, ot, on in (("table_lvdt", S.mjSENS_JOINTPOS, OBJ.mjOBJ_JOINT, "table"),
                              ("table_acc", S.mjSENS_ACCELEROMETER, OBJ.mjOBJ_SITE, "table_acc"),
                              ("table_dp", S.mjSENS_ACTUATORFRC, OBJ.mjOBJ_ACTUATOR, "table"),
                              ("load_cell", S.mjSENS_JOINTPOS, OBJ.mjOBJ_JOINT, "load_cell"),
                              ("actuator_lvdt", S.mjSENS_TENDONPOS, OBJ.mjOBJ_TENDON,
                               "actuator_piston"),
                              ("actuator_vel", S.mjSENS_TENDONVEL, OBJ.mjOBJ_TENDON,
                               "actuator_piston"),
                              ("actuator_dp", S.mjSENS_ACTUATORFRC, OBJ.mjOBJ_ACTUATOR,
                               "actuator")):
        spec.add_sensor(name=name, type=typ, objtype=ot, objname=on)
    return spec


def sensors(p: ParamSet, ideal: bool) -> list[Sensor]:
    """DAQ channels: floor accelerometer, storey LVDT and shear; table and actuator channels."""
    q = 2.0 ** -(p["sensors.adc_bits"] - 1)
    acc_range, force_range, lvdt_range, vel_range = 5 * G, 5000.0, 0.1, 1.0
    an, fn, xn = p["sensors.acc_noise"], p["sensors.force_noise"], p["sensors.lvdt_noise"]
    out = [Sensor("floor2.acc", "floor2_acc", 0, 1.0, "m/s²", an, acc_range * q),
           Sensor("storey2.lvdt", "storey2_lvdt", 0, 1.0, "m", xn, lvdt_range * q),
           Sensor("storey2.shear", "storey2_shear", 0, -1.0, "N", fn, force_range * q)]
    if not ideal:
        table, _ = actuator_specs(p)
        out += [Sensor("table.lvdt", "table_lvdt", 0, 1.0, "m", xn, lvdt_range * q),
                Sensor("table.acc", "table_acc", 0, 1.0, "m/s²", an, acc_range * q),
                Sensor("table.dp_force", "table_dp", 0, 1.0, "N", fn * 10,
                       table.force_capacity_n * q),
                Sensor("actuator.load_cell", "load_cell", 0, coupling_stiffness(p), "N", fn,
                       force_range * q),
                Sensor("actuator.lvdt", "actuator_lvdt", 0, 1.0, "m", xn, lvdt_range * q),
                Sensor("actuator.velocity", "actuator_vel", 0, 1.0, "m/s",
                       p["sensors.velocity_noise"], vel_range * q),
                Sensor("actuator.dp_force", "actuator_dp", 0, 1.0, "N", fn * 10,
                       actuator_specs(p)[1].force_capacity_n * q)]
    return out


def table_servo_settings(p: ParamSet) -> TableServoSettings:
    """The table servo-controller's gains.

    The P term acts on ``x_ref(n+1) − x(n)``: a reference one step ahead of the
    measurement feeds forward ``kp·g_v·Δt`` of the velocity by itself, which
    is taken off the explicit feed-forward so that the total is
    ``table.velocity_feedforward``.
    """
    from vlab.controllers.effective_force import valve_velocity_gain
    table, _ = actuator_specs(p)
    lead = p["table.kp"] * valve_velocity_gain(table) * loop_steps(p)[0]
    return TableServoSettings(kp=p["table.kp"], ki=p["table.ki"], kd=p["table.kd"],
                              velocity_feedforward=p["table.velocity_feedforward"] - lead,
                              dp_gain=p["table.dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"])


def inner_controller(p: ParamSet):
    """The actuator's inner loop from ``actuator.control``."""
    _, act = actuator_specs(p)
    dt, _ = loop_steps(p)
    ctl = p["actuator.control"]
    if ctl == "series-spring":
        return SeriesSpringForceControl(act, dt, p["actuator.series_stiffness"],
                                        p["actuator.displacement_bandwidth_hz"],
                                        p["actuator.velocity_feedforward"],
                                        valve_lead=p["actuator.valve_lead"],
                                        dp_gain=p["actuator.dp_gain"],
                                        dp_highpass_hz=p["actuator.dp_highpass_hz"])
    kappa = p["actuator.velocity_compensation"] if ctl == "effective-force" else 0.0
    return EffectiveForceControl(act, dt, p["actuator.force_bandwidth_hz"], kappa,
                                 valve_lead=p["actuator.valve_lead"] and ctl == "effective-force")


class TableFeedforward:
    """Velocity (plus spool-lead acceleration) feed-forward of a table reference.

    Backward differences of the displacement reference, which is computed
    (noise-free): ``v(n+1) = (x(n+1) − x(n))/Δt`` (the mean velocity over the
    step, what an integrating valve needs) and ``v + τ_lead (v(n+1) − v(n))/Δt``.

    Parameters
    ----------
    dt : float
        Loop step, s.
    lead_s : float
        ``τ_lead``, s (the spool time constant, or 0).
    """

    def __init__(self, dt: float, lead_s: float):
        self.dt = float(dt)
        self.lead = float(lead_s)
        self._x = None
        self._v = 0.0

    def __call__(self, x_ref: float) -> float:
        """The velocity to feed forward for this step's reference, m/s."""
        if self._x is None:
            self._x = x_ref
        v = (x_ref - self._x) / self.dt
        a = (v - self._v) / self.dt
        self._x, self._v = x_ref, v
        return v + self.lead * a


def table_feedforward(p: ParamSet) -> TableFeedforward:
    """The table's feed-forward from the parameters."""
    table, _ = actuator_specs(p)
    return TableFeedforward(loop_steps(p)[0],
                            table.valve_time_constant_s if p["table.valve_lead"] else 0.0)


def table_closed_loop_tf(p: ParamSet):
    """Model of the table's displacement loop ``x/x_ref`` (kinematic piston, spool lag).

    ``(κ (1 + τ_lead s) s + ω_t)/(τ_v s² + s + ω_t)`` with ``ω_t = kp·g_v``.
    """
    import control as ct
    from vlab.controllers.effective_force import valve_velocity_gain
    table, _ = actuator_specs(p)
    gv = valve_velocity_gain(table)
    w = gv * p["table.kp"]
    kff = p["table.velocity_feedforward"]
    lead = table.valve_time_constant_s if p["table.valve_lead"] else 0.0
    return ct.tf([kff * lead, kff, w], [table.valve_time_constant_s, 1.0, w])


def model_delays(p: ParamSet) -> tuple[float, float]:
    """Equivalent delays (phase slope, 0.5–10 Hz) of the table and actuator loop models, s."""
    from vlab.identification import equivalent_delay
    return (equivalent_delay(table_closed_loop_tf(p), 0.5, 10.0),
            equivalent_delay(inner_controller(p).closed_loop_tf(), 0.5, 10.0))


IDENTIFICATION_S = 8.0


def _identification_run(p: ParamSet, duration_s: float, seed: int = 2024):
    """Commissioning: band-limited noise on both channels' references, specimen in place.

    The table follows a random displacement reference (0.3–12 Hz, 1 mm RMS)
    and the actuator a random force reference (0.3–12 Hz, 20 N RMS) through
    its inner loop, at the same time and independently; sensors with noise.

    Returns
    -------
    (x_ref, x_meas, f_ref, f_meas, dt) : tuple
    """
    from scipy import signal
    dt, dtp = loop_steps(p)
    n = int(round(duration_s / dt))
    rng = np.random.default_rng(seed)
    sos = signal.butter(4, [0.3, 12.0], btype="bandpass", fs=1.0 / dt, output="sos")
    r = signal.sosfiltfilt(sos, rng.standard_normal((n + 1, 2)), axis=0)
    r /= np.std(r, axis=0)
    ramp = np.minimum(1.0, np.arange(n + 1) * dt / 0.5)[:, None]
    r *= ramp * np.array([1e-3, 20.0])
    sp = Specimen(build_physical(p), dt, dtp)
    arr = SensorArray(sensors(p, False), sp, n, rng)
    i = {nm: arr.index(nm) for nm in arr.names}
    table_spec, act_spec = actuator_specs(p)
    valves = (ServoValve(table_spec, dt), ServoValve(act_spec, dt))
    servo = TableServo(table_servo_settings(p), table_spec, dt)
    feed = table_feedforward(p)
    inner = inner_controller(p)
    series = isinstance(inner, SeriesSpringForceControl)
    ctrl, af = sp.ctrl, sp.actuator_force
    it, ja = sp.actuator_index("table"), sp.actuator_index("actuator")
    v = np.zeros(len(arr.names))
    xm, fm = np.zeros(n), np.zeros(n)
    for k in range(n):
        u_t = servo.step(r[k + 1, 0], feed(r[k + 1, 0]), v[i["table.lvdt"]],
                         v[i["table.dp_force"]])
        if series:
            u_a = inner.step(r[k + 1, 1], v[i["table.lvdt"]] + v[i["storey2.lvdt"]],
                             v[i["actuator.lvdt"]], v[i["floor2.acc"]], v[i["actuator.dp_force"]])
        else:
            u_a = inner.step(r[k + 1, 1], v[i["actuator.load_cell"]], v[i["actuator.velocity"]],
                             v[i["floor2.acc"]])
        ctrl[it] = valves[0].flow_rate(u_t, af[it])
        ctrl[ja] = valves[1].flow_rate(u_a, af[ja])
        sp.advance()
        sp.sense()
        v = arr.read(k + 1).copy()
        xm[k], fm[k] = v[i["table.lvdt"]], v[i["actuator.load_cell"]]
    return r[1:, 0], xm, r[1:, 1], fm, dt


@functools.lru_cache(maxsize=16)
def _identified(items: tuple) -> dict:
    from vlab.identification import equivalent_delay, h1_frf
    p = ParamSet(PARAMS, dict(items))
    xr, xm, fr, fm, dt = _identification_run(p, IDENTIFICATION_S)
    nper = int(round(2.048 / dt))
    out = {}
    for name, u, y in (("table", xr, xm), ("actuator", fr, fm)):
        frf = h1_frf(u, y, dt, nperseg=nper, fmax=20.0)
        sel = (frf.freq_hz >= 0.5) & (frf.freq_hz <= 10.0)
        out[name] = {"delay_s": float(equivalent_delay(frf, 0.5, 10.0)),
                     "gain": float(np.mean(np.abs(frf.H[sel])))}
    return out


def identify_channels(p: ParamSet) -> dict:
    """Identified delay (phase slope 0.5–10 Hz, s) and mean gain of each channel (cached).

    From a commissioning run on the virtual set-up (:func:`_identification_run`):
    ``{"table": {"delay_s", "gain"}, "actuator": {"delay_s", "gain"}}``. Only
    the parameters of the hardware and its control matter; the splitting
    coefficients are dropped from the cache key.
    """
    keep = {k: v for k, v in p.values.items() if not k.startswith(("alpha_", "unified.", "cross."))
            and k not in ("structure.top_storeys", "structure.top_model",
                          "structure.top_reduced_dofs", "substructure.integrator")}
    if p["specimen.mass_fraction"] == 0.0:
        keep["specimen.mass_fraction"] = 1.0 - p["alpha_m"]
    return _identified(tuple(sorted(keep.items())))


def channel_delays(p: ParamSet) -> tuple[float, float]:
    """Identified delays of the table and the actuator, s (≥ 0)."""
    ident = identify_channels(p)
    return max(0.0, ident["table"]["delay_s"]), max(0.0, ident["actuator"]["delay_s"])


def actuator_plant(p: ParamSet) -> PlantModel:
    """What the actuator channel's compensator is given: its loop model and identified delay."""
    dt, _ = loop_steps(p)
    _, tau_a = channel_delays(p)
    return PlantModel(dt=dt, tf=inner_controller(p).closed_loop_tf(), delay_s=tau_a)


class TableActuatorLoading(WritesColumns):
    """The realistic loading system: table in displacement control, actuator in force control.

    Parameters
    ----------
    p : ParamSet
    partition : UnifiedPartition
        Source of the table's displacement reference (read after ``propose``).
    ground_disp : ndarray
        The drift-free ground displacement the partition uses, m.
    compensator : Compensator
        On the actuator's command path; a :class:`CrossCompensation` also
        leads the table.
    n_steps : int
    rng : numpy.random.Generator
    """

    def __init__(self, p: ParamSet, partition: UnifiedPartition, ground_disp: np.ndarray,
                 compensator: Compensator, n_steps: int, rng: np.random.Generator):
        dt, dtp = loop_steps(p)
        self.dt = dt
        self.partition = partition
        self.specimen = Specimen(build_physical(p, ideal=False), dt, dtp)
        self.table_spec, self.act_spec = actuator_specs(p)
        self.valves = (ServoValve(self.table_spec, dt), ServoValve(self.act_spec, dt))
        self.sensors = SensorArray(sensors(p, False), self.specimen, n_steps, rng)
        s = self.sensors
        self._i = {name: s.index(name) for name in s.names}
        self.servo = TableServo(table_servo_settings(p), self.table_spec, dt)
        self.feed = table_feedforward(p)
        self.inner = inner_controller(p)
        self.series = isinstance(self.inner, SeriesSpringForceControl)
        self.compensator = compensator
        self.cross = compensator if isinstance(compensator, CrossCompensation) else None
        self.ground_disp = ground_disp
        lead = self.cross.table_lead_s / dt if self.cross is not None else 0.0
        self._lead_i, self._lead_f = int(math.floor(lead)), lead - math.floor(lead)
        self.interlocks = ActuatorInterlocks(self.specimen, ACTUATORS,
                                             (self.table_spec, self.act_spec))
        self.i_table = self.specimen.actuator_index("table")
        self.i_act = self.specimen.actuator_index("actuator")
        self.interface = np.zeros(3)
        self.vals = s.values
        self.x_ref = 0.0
        self.f_command = 0.0
        self.u = [0.0, 0.0]
        self._targets = np.zeros(2)
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "table.disp_measured",
                "table.acc_true", "actuator.target", "actuator.command", "actuator.measured",
                "table.valve_v", "actuator.valve_v", "floor2.acc_measured",
                "storey2.drift_measured", "storey2.shear_measured",
                "table.stroke", "table.velocity", "table.force",
                "actuator.stroke", "actuator.velocity", "actuator.force"]

    def _ground_ahead(self, n: int) -> float:
        g = self.ground_disp
        j = min(n + 1 + self._lead_i, len(g) - 1)
        j2 = min(j + 1, len(g) - 1)
        return (1.0 - self._lead_f) * g[j] + self._lead_f * g[j2]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Table: servo on the displacement reference; actuator: compensator, then inner loop."""
        part, v, i = self.partition, self.vals, self._i
        if self.cross is not None:
            x_ref = (part.table_ground_weight * self._ground_ahead(n)
                     + self.cross.table_step(part.table_disp_state))
        else:
            x_ref = part.table_disp
        self.x_ref = x_ref
        u_t = self.servo.step(x_ref, self.feed(x_ref), v[i["table.lvdt"]],
                              v[i["table.dp_force"]])
        f_meas = v[i["actuator.load_cell"]]
        f_c = self.compensator.step(t, targets[1], f_meas)
        self.f_command = f_c
        if self.series:
            x_floor = v[i["table.lvdt"]] + v[i["storey2.lvdt"]]
            u_a = self.inner.step(f_c, x_floor, v[i["actuator.lvdt"]], v[i["floor2.acc"]],
                                  v[i["actuator.dp_force"]])
        else:
            u_a = self.inner.step(f_c, f_meas, v[i["actuator.velocity"]], v[i["floor2.acc"]])
        self.u[0], self.u[1] = u_t, u_a
        ctrl, af = self.specimen.ctrl, self.specimen.actuator_force
        ctrl[self.i_table] = self.valves[0].flow_rate(u_t, af[self.i_table])
        ctrl[self.i_act] = self.valves[1].flow_rate(u_a, af[self.i_act])
        self._targets[0], self._targets[1] = targets[0], targets[1]

    def measure(self, n: int) -> np.ndarray:
        """Read the DAQ; interface: ``[floor acceleration, shear, drift]``."""
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        i = self._i
        self.interface[0] = v[i["floor2.acc"]]
        self.interface[1] = v[i["storey2.shear"]]
        self.interface[2] = v[i["storey2.lvdt"]]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and actuator states of step ``n``."""
        c, v, tv, i = self._cols, self.vals, self.sensors.true_values, self._i
        d = self.specimen.data
        it, ja = self.i_table, self.i_act
        vals = (self._targets[0], self.x_ref, v[i["table.acc"]], v[i["table.lvdt"]],
                tv[i["table.acc"]], self._targets[1], self.f_command, v[i["actuator.load_cell"]],
                self.u[0], self.u[1], v[i["floor2.acc"]], v[i["storey2.lvdt"]],
                v[i["storey2.shear"]], d.actuator_length[it], d.actuator_velocity[it],
                d.actuator_force[it], d.actuator_length[ja], d.actuator_velocity[ja],
                d.actuator_force[ja])
        for j, x in zip(c, vals):
            row[j] = x

    def check(self, t: float):
        """Stroke, velocity and force capacities."""
        return self.interlocks.check(t)


class IdealTableActuatorLoading(WritesColumns):
    """The ideal loading system: table and actuator impose their targets exactly.

    The built storey is simulated in the table's frame: the table acceleration
    acts as the inertial load ``−m^p ü_T`` and the actuator force is applied
    exactly, both as their mean over the step (trapezoidal hold) while the
    physics advances, and at their end-of-step values when the sensors are
    read. Sensors are exact and undelayed.
    """

    def __init__(self, p: ParamSet, n_steps: int):
        dt, dtp = loop_steps(p)
        self.specimen = Specimen(build_physical(p, ideal=True), dt, dtp, integrator="rk4")
        self.sensors = SensorArray(sensors(p, True), self.specimen, n_steps,
                                   np.random.default_rng(0), ideal=True)
        self.m_built = built_mass(p)
        self.qfrc = self.specimen.data.qfrc_applied
        self.interface = np.zeros(3)
        self._acc = 0.0
        self._force = 0.0
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "actuator.target",
                "actuator.command", "actuator.measured", "floor2.acc_measured",
                "storey2.drift_measured", "storey2.shear_measured"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Apply ``f_a − m^p ü_T`` (means over the step) to the storey."""
        a_prev, f_prev = self._acc, self._force
        self._acc, self._force = targets[0], targets[1]
        self.qfrc[0] = 0.5 * (f_prev + self._force) - self.m_built * 0.5 * (a_prev + self._acc)
        
    def measure(self, n: int) -> np.ndarray:
        """Exact absolute floor acceleration, shear and drift at the end of the step."""
        self.qfrc[0] = self._force - self.m_built * self._acc
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        self.interface[0], self.interface[1], self.interface[2] = v[0] + self._acc, v[2], v[1]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets equal commands equal measurements."""
        a, f = self._acc, self._force
        v = self.sensors.values
        vals = (a, a, a, f, f, f, v[0] + a, v[1], v[2])
        for j, x in zip(self._cols, vals):
            row[j] = x

    def check(self, t: float):
        """An ideal loading system has no limits."""
        return None


def test_motion(p: ParamSet, ground_acc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ground motion of the test: the record as a table of finite stroke can reproduce it.

    The record high-passed (zero phase) at ``table.highpass_hz``, with its
    drift-free displacement and velocity
    (:func:`vlab.loading.table.displacement_reference`). The computed base
    and the reference both use this acceleration; ``reference_target`` keeps
    the raw record, so the report shows what the high-pass changes.

    Returns
    -------
    (disp, vel, acc) : tuple of ndarray
        m, m/s, m/s² at the loop steps.
    """
    dt, _ = loop_steps(p)
    return displacement_reference(np.asarray(ground_acc, float), dt, p["table.highpass_hz"])


def assemble(p: ParamSet, ground_acc: np.ndarray, compensator: Compensator, ideal: bool,
             rng: np.random.Generator):
    """Partition, loading system and design figures of one run.

    Parameters
    ----------
    p : ParamSet
    ground_acc : ndarray
        Ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
    compensator : Compensator
        Actuator-channel compensator (ignored with ``ideal``).
    ideal : bool
    rng : numpy.random.Generator

    Returns
    -------
    (partition, loading, info) : tuple
    """
    dt, _ = loop_steps(p)
    n_steps = len(ground_acc) - 1
    parts = three_way(p)
    top = top_model(p)
    sp = split(p)
    integ = p["substructure.integrator"]
    top_int = make_integrator(integ, top.structure.M, top.structure.C, top.structure.K, dt)
    base_int = make_integrator(integ, parts.base.M, parts.base.C, parts.base.K, dt)
    u_g, _, a_g = test_motion(p, ground_acc)
    partition = UnifiedPartition(sp, parts.mass, top, top_int, a_g, base=parts.base,
                                 base_integrator=base_int, ground_disp=u_g,
                                 force_extrapolation=int(p["unified.force_extrapolation"]),
                                 virtual_inertia=p["unified.virtual_inertia"],
                                 top_coupling=p["unified.top_coupling"],
                                 history_window=int(p["unified.history_window"]))
    m_p, m_v = sp.masses(parts.mass)
    info = {"unified": {"alpha_m": sp.alpha_m, "alpha_l": sp.alpha_l, "alpha_p": sp.alpha_p,
                        "kind": sp.kind, "physical_mass_kg": round(m_p, 4),
                        "built_mass_kg": round(built_mass(p), 4),
                        "virtual_mass_kg": round(partition.m_v, 4),
                        "top_model": top.kind, "top_missing_mass_kg": round(top.missing_mass, 4)}}
    if ideal:
        loading = IdealTableActuatorLoading(p, n_steps)
        return partition, loading, info
    tau_t, tau_a = channel_delays(p)
    model_t, model_a = model_delays(p)
    plant = actuator_plant(p)
    if isinstance(compensator, CrossCompensation):
        compensator.mode = p["cross.mode"]
        compensator.table_delay_s = tau_t
    compensator.reset(plant)
    loading = TableActuatorLoading(p, partition, u_g, compensator, n_steps, rng)
    info["loading"] = {"control": p["actuator.control"],
                       "table_delay_ms": round(tau_t * 1e3, 3),
                       "actuator_delay_ms": round(tau_a * 1e3, 3),
                       "table_model_delay_ms": round(model_t * 1e3, 3),
                       "actuator_model_delay_ms": round(model_a * 1e3, 3)}
    if not loading.series:
        info["loading"]["natural_velocity_damping_ns_m"] = round(
            loading.inner.natural_velocity_damping, 2)
    return partition, loading, info


def outputs(p: ParamSet, record, ground_acc: np.ndarray) -> None:
    """Add the named outputs: hybrid floors and the whole structure's reference.

    Hybrid: floor 1 computed (base), floor 2 from the computed floor 1 and the
    measured drift and relative acceleration, the top floors computed on top
    of them. Displacements relative to the ground, absolute accelerations.
    ``reference``: the whole structure under the test's motion
    (:func:`test_motion`; the table is a loading device here, not the
    ground); ``reference_target``: under the raw record.
    """
    d1 = record["base.floor1.disp"]
    d2 = d1 + record["interface.drift"]
    a2 = record["interface.floor_acc"]
    record.add("hybrid.floor1.disp", d1)
    record.add("hybrid.floor1.abs_acc", record["base.floor1.abs_acc"])
    record.add("hybrid.floor2.disp", d2)
    record.add("hybrid.floor2.abs_acc", a2)
    for f in range(3, n_floors(p) + 1):
        record.add(f"hybrid.floor{f}.disp", d2 + record[f"top.floor{f}.rel_disp"])
        record.add(f"hybrid.floor{f}.abs_acc", a2 + record[f"top.floor{f}.rel_acc"])
    dt, _ = loop_steps(p)
    whole = whole_structure(p)
    _, _, a_g = test_motion(p, ground_acc)
    for prefix, acc in (("reference", a_g), ("reference_target", ground_acc)):
        x, _v, a_abs = simulate_linear(whole, acc, dt)
        for i in range(n_floors(p)):
            record.add(f"{prefix}.floor{i + 1}.disp", x[1:, i])
            record.add(f"{prefix}.floor{i + 1}.abs_acc", a_abs[1:, i])


def _peak(record, col) -> float:
    return float(np.max(np.abs(record[col]))) if col in record and record.n else 0.0


def extra_report(p: ParamSet, record, ideal: bool) -> dict:
    """Table and actuator demands (peak force, stroke) of the run.

    Ideal runs report the targets (table: acceleration, displacement reference;
    actuator: force; its stroke = table displacement + drift + force/coupling
    stiffness); realistic runs the MuJoCo actuator states.
    """
    if ideal:
        stroke = np.abs(record["unified.table_disp"] + record["interface.drift"])
        table_force = np.abs(p["table.platform_mass"] * record["table.target"]
                             - record["interface.shear"])
        dem = {"table": {"peak_acc_m_s2": _peak(record, "table.target"),
                         "peak_stroke_m": _peak(record, "unified.table_disp"),
                         "peak_force_n": float(np.max(table_force)) if record.n else 0.0},
               "actuator": {"peak_force_n": _peak(record, "actuator.target"),
                            "peak_stroke_m": float(np.max(stroke)) if record.n else 0.0}}
    else:
        dem = {"table": {"peak_acc_m_s2": _peak(record, "table.measured"),
                         "peak_stroke_m": _peak(record, "table.stroke"),
                         "peak_force_n": _peak(record, "table.force")},
               "actuator": {"peak_force_n": _peak(record, "actuator.force"),
                            "peak_stroke_m": _peak(record, "actuator.stroke")}}
    return {"demands": dem}


# --------------------------------------------------------------------------------------------
# The seed's comparison: absolute-acceleration frequency responses of the five cases
# --------------------------------------------------------------------------------------------
def whole_structure_frf(p: ParamSet, freq_hz: np.ndarray) -> np.ndarray:
    """Absolute-acceleration transmissibility ``ü_i/ü_g`` of the whole structure.

    ``H(ω) = ι + ω² (K − ω² M + jω C)⁻¹ M ι`` (from ``M ẍ + C ẋ + K x = −M ι ü_g``
    with ``ẍ = −ω² x`` and ``ü = ẍ + ι ü_g``).

    Parameters
    ----------
    p : ParamSet
    freq_hz : ndarray
        Frequencies, Hz.

    Returns
    -------
    ndarray, shape (nf, n_floors), complex
    """
    s = whole_structure(p)
    out = np.zeros((len(freq_hz), s.n_dof), complex)
    Mi = s.M @ s.iota
    for j, f in enumerate(np.asarray(freq_hz, float)):
        w = 2 * np.pi * f
        out[j] = s.iota + w * w * np.linalg.solve(s.K - w * w * s.M + 1j * w * s.C, Mi)
    return out


def acceleration_frf(record, dt: float, floor: int, nperseg: Optional[int] = None,
                     prefix: str = "hybrid"):
    """H1 estimate of ``ü_floor/ü_g`` from a run's histories.

    Parameters
    ----------
    record : vlab.record.Record
        The run's record (``ground_acc``, the test's motion, and
        ``{prefix}.floor{floor}.abs_acc``).
    dt : float
        Loop step, s.
    floor : int
        1-based floor.
    nperseg : int, optional
        Welch segment length (default ``round(16.384/dt)`` samples, 0.061 Hz,
        at most the record).
    prefix : str
        ``hybrid`` or ``reference`` (the whole structure, exact, same record).

    Returns
    -------
    vlab.identification.FrequencyResponse
    """
    from vlab.identification import h1_frf
    if nperseg is None:
        nperseg = int(round(16.384 / dt))
    return h1_frf(record["ground_acc"], record[f"{prefix}.floor{floor}.abs_acc"], dt,
                  nperseg=min(nperseg, record.n), fmax=20.0)


def frequency_response_figures(runs: Mapping[str, object], p: ParamSet, floor: int,
                               fmin: float = 1.0, fmax: float = 10.0,
                               grid_hz: Sequence[float] = tuple(range(1, 11)),
                               nperseg: Optional[int] = None) -> dict:
    """Figures of the seed's comparison: each run's acceleration FRF against the whole structure.

    Every run's FRF is estimated (H1, Welch) from its histories; the whole
    structure enters twice: exactly (closed form, :func:`whole_structure_frf`)
    and through the *same* estimator applied to its exact simulation on the
    same record (``reference`` columns), which carries the same resolution
    bias at the lightly damped peaks. ``rms_error_pct`` compares with the
    latter, ``rms_error_vs_exact_pct`` with the former.

    Parameters
    ----------
    runs : mapping
        ``{label: Result}`` (:class:`vlab.rehearsal.Result` of a ub-3story run).
    p : ParamSet
        Parameters of the whole structure (all runs must share it).
    floor : int
        1-based floor whose absolute acceleration is compared.
    fmin, fmax : float
        Band of the comparison, Hz.
    grid_hz : sequence of float
        Frequencies at which the amplitudes are tabulated, Hz.
    nperseg : int, optional
        Welch segment length (see :func:`acceleration_frf`).

    Returns
    -------
    dict
        ``{"floor", "band_hz", "grid_hz", "whole": {...}, "whole (simulated)": {...},
        label: {...}}``; each entry has ``freq_hz``, ``amplitude`` (``|H|``,
        dimensionless), ``grid`` (amplitudes at ``grid_hz``) and ``peaks``
        (``[(f_Hz, |H|), …]``, the maxima near the whole structure's modes in
        the band); runs also ``rms_error_pct``, ``rms_error_vs_exact_pct`` (RMS
        deviation of ``|H|`` over the band, % of the whole's RMS ``|H|``) and
        ``coherence_min``.
    """
    from vlab.hybrid.structure import damped_modes
    grid = np.asarray(grid_hz, float)
    s = whole_structure(p)
    f_modes, _ = damped_modes(s.M, s.C, s.K)
    modes = [float(f) for f in f_modes if fmin <= f <= fmax]
    fine = np.linspace(fmin, fmax, 901)
    whole_fine = np.abs(whole_structure_frf(p, fine)[:, floor - 1])

    def peaks(freq, amp):
        out = []
        for fm in modes:
            sel = (freq >= 0.85 * fm) & (freq <= 1.15 * fm)
            if np.any(sel):
                k = int(np.argmax(np.where(sel, amp, -np.inf)))
                out.append((round(float(freq[k]), 3), round(float(amp[k]), 3)))
        return out

    def rms_dev(a, b):
        return round(float(100 * np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2))), 3)

    figs = {"floor": floor, "band_hz": [fmin, fmax], "grid_hz": grid.tolist(),
            "whole": {"freq_hz": fine, "amplitude": whole_fine,
                      "grid": [round(float(v), 3) for v in np.abs(
                          whole_structure_frf(p, grid)[:, floor - 1])],
                      "peaks": peaks(fine, whole_fine)}}
    for label, res in runs.items():
        dt = res.report["timing"]["dt_control_s"]
        frf = acceleration_frf(res.record, dt, floor, nperseg)
        ref = acceleration_frf(res.record, dt, floor, nperseg, prefix="reference")
        sel = (frf.freq_hz >= fmin) & (frf.freq_hz <= fmax)
        f, amp, amp_ref = frf.freq_hz[sel], np.abs(frf.H[sel]), np.abs(ref.H[sel])
        exact = np.abs(whole_structure_frf(p, f)[:, floor - 1])
        if "whole (simulated)" not in figs:
            figs["whole (simulated)"] = {"freq_hz": f, "amplitude": amp_ref,
                                         "grid": [round(float(v), 3) for v in
                                                  np.interp(grid, f, amp_ref)],
                                         "peaks": peaks(f, amp_ref),
                                         "rms_error_vs_exact_pct": rms_dev(amp_ref, exact)}
        figs[label] = {"freq_hz": f, "amplitude": amp,
                       "grid": [round(float(v), 3) for v in np.interp(grid, f, amp)],
                       "peaks": peaks(f, amp),
                       "rms_error_pct": rms_dev(amp, amp_ref),
                       "rms_error_vs_exact_pct": rms_dev(amp, exact),
                       "coherence_min": round(float(np.min(frf.coherence[sel])), 4)}
    return figs


_FIG_KEYS = ("whole", "whole (simulated)", "floor", "band_hz", "grid_hz")


def plot_frequency_responses(figs: dict, path, title: str = "") -> None:
    """Plot :func:`frequency_response_figures` as the seed's figure (PNG).

    Parameters
    ----------
    figs : dict
        From :func:`frequency_response_figures`.
    path : str or Path
        Output file.
    title : str
        Figure title.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    ax.plot(figs["whole"]["freq_hz"], figs["whole"]["amplitude"], "k-", lw=2.4,
            label="whole structure (exact)")
    if "whole (simulated)" in figs:
        w = figs["whole (simulated)"]
        ax.plot(w["freq_hz"], w["amplitude"], "k--", lw=1.4,
                label="whole structure (simulated, same estimator)")
    for label, v in figs.items():
        if label in _FIG_KEYS:
            continue
        ax.plot(v["freq_hz"], v["amplitude"], lw=1.0, label=label)
    ax.set_xlim(*figs["band_hz"])
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(f"|ü{figs['floor']} / ü_g|")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or f"ub-3story: absolute acceleration of floor {figs['floor']}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def seed_comparison(ideal: bool = False, motion: str = FRF_MOTION, duration: Optional[float] = None,
                    floor: int = 3, seed: int = 1, overrides: Optional[Mapping] = None,
                    compensator=None, png=None, nperseg: Optional[int] = None
                    ) -> tuple[dict, dict]:
    """Run the seed's five cases and compare their acceleration FRFs with the whole structure.

    Parameters
    ----------
    ideal : bool
        Ideal or realistic loading system.
    motion : str
        Broadband excitation (default :data:`FRF_MOTION`: band-limited white
        noise, 120 s, 0.03 g RMS).
    duration : float, optional
        Cut the motion, s.
    floor : int
        Floor compared (default the roof).
    seed : int
        Seed of the noise.
    overrides : mapping, optional
        Further ``--set`` values shared by the five runs.
    compensator : str, optional
        Actuator compensator.
    png : str or Path, optional
        Write the figure there.
    nperseg : int, optional
        Welch segment length (see :func:`acceleration_frf`).

    Returns
    -------
    (figures, results) : tuple of dict
        :func:`frequency_response_figures` of the runs labelled ``case 1`` …
        ``case 5``, and the :class:`vlab.rehearsal.Result` of each.
    """
    from vlab.hybrid.unified import SEED_CASES
    from vlab.rehearsal import rehearse
    results = {}
    for case, s in SEED_CASES.items():
        ov = dict(overrides or {})
        ov.update({"alpha_m": s.alpha_m, "alpha_l": s.alpha_l, "alpha_p": s.alpha_p})
        results[f"case {case}"] = rehearse("ub-3story", motion=motion, duration=duration,
                                           overrides=ov, ideal=ideal, seed=seed,
                                           compensator=compensator)
    p = ParamSet(PARAMS, overrides)
    figs = frequency_response_figures(results, p, floor, nperseg=nperseg)
    if png is not None:
        plot_frequency_responses(figs, png, "ub-3story: the seed's five cases, "
                                 + ("ideal" if ideal else "realistic") + " loading")
    return figs, results


# --------------------------------------------------------------------------------------------
# Checks of the loading hardware against closed forms
# --------------------------------------------------------------------------------------------
def velocity_feedback_test(p: ParamSet, freq_hz: float = 2.0, amplitude_m: float = 0.005,
                           duration_s: float = 3.0) -> dict:
    """Move the table sinusoidally with a zero force target; measure the actuator's reaction.

    The specimen rides on the table (storey locked by its own stiffness); the
    actuator, pushing on the moving floor with a zero force target, resists
    the motion through its natural velocity feedback: ``f ≈ −c_a ẋ_p``.

    Parameters
    ----------
    p : ParamSet
    freq_hz, amplitude_m : float
        Table motion.
    duration_s : float
        Length; the last two periods are evaluated.

    Returns
    -------
    dict
        ``damping_n_s_m``: the in-phase force per piston velocity (least
        squares on ``f = −c ẋ_p − m ẍ_p``), ``mass_kg``: the in-quadrature part
        as a mass, ``predicted_n_s_m``: the controller's closed form.
    """
    dt, _ = loop_steps(p)
    n = int(round(duration_s / dt))
    t = dt * np.arange(n + 1)
    w = 2 * np.pi * freq_hz
    ramp = np.minimum(1.0, t / 0.5)
    x_ref = amplitude_m * ramp * np.sin(w * t)
    sp = Specimen(build_physical(p), dt, loop_steps(p)[1])
    arr = SensorArray(sensors(p, False), sp, n, np.random.default_rng(0), ideal=True)
    i = {nm: arr.index(nm) for nm in arr.names}
    table_spec, act_spec = actuator_specs(p)
    valves = (ServoValve(table_spec, dt), ServoValve(act_spec, dt))
    servo = TableServo(table_servo_settings(p), table_spec, dt)
    feed = table_feedforward(p)
    inner = inner_controller(p)
    ctrl, af = sp.ctrl, sp.actuator_force
    it, ja = sp.actuator_index("table"), sp.actuator_index("actuator")
    v = np.zeros(len(arr.names))
    f = np.zeros(n)
    xv = np.zeros(n)
    xa = np.zeros(n)
    for k in range(n):
        u_t = servo.step(x_ref[k + 1], feed(x_ref[k + 1]), v[i["table.lvdt"]],
                         v[i["table.dp_force"]])
        if isinstance(inner, SeriesSpringForceControl):
            u_a = inner.step(0.0, v[i["table.lvdt"]] + v[i["storey2.lvdt"]], v[i["actuator.lvdt"]],
                             v[i["floor2.acc"]], v[i["actuator.dp_force"]])
        else:
            u_a = inner.step(0.0, v[i["actuator.load_cell"]], v[i["actuator.velocity"]],
                             v[i["floor2.acc"]])
        ctrl[it] = valves[0].flow_rate(u_t, af[it])
        ctrl[ja] = valves[1].flow_rate(u_a, af[ja])
        sp.advance()
        sp.sense()
        v = arr.read(k + 1).copy()
        f[k], xv[k], xa[k] = v[i["actuator.load_cell"]], v[i["actuator.velocity"]], v[i["floor2.acc"]]
    sel = slice(n - int(round(2 / freq_hz / dt)), n)
    A = np.column_stack([-xv[sel], -xa[sel]])
    coef = np.linalg.lstsq(A, f[sel], rcond=None)[0]
    pred = inner.natural_velocity_damping if hasattr(inner, "natural_velocity_damping") else 0.0
    return {"damping_n_s_m": float(coef[0]), "mass_kg": float(coef[1]), "predicted_n_s_m": pred,
            "peak_force_n": float(np.max(np.abs(f[sel])))}


def preset():
    """The ub-3story :class:`~vlab.labs.Preset`."""
    import sys

    from vlab.labs import Preset, compensators_with
    m = sys.modules[__name__]
    return Preset(
        id="ub-3story",
        title="middle storey of a 3-storey model on a shake table with an actuator; unified "
              "force-based partition with mass and load splitting",
        partition="unified",
        source="seed 000: Shao & Reinhorn, unified force-based real-time dynamic hybrid "
               "simulation (UB)",
        params=m.PARAMS,
        actuators=m.ACTUATORS,
        sensors=tuple(s.name for s in sensors(ParamSet(m.PARAMS), False)),
        outputs=m.OUTPUTS,
        compensators=compensators_with(CrossCompensation, UnifiedSmith),
        default_compensator="none",
        default_motion="synthetic:clough-penzien?duration=20&seed=1",
        default_pga_g=0.1,
        module=m,
    )


class UnifiedSmith(SmithPredictor):
    """The Smith predictor with defaults for this lab's actuator loop.

    The loop model's poles are its delay-free part ``G0`` (``split_hz`` above
    them); a model with zeros (the series-spring loop's feed-forward zero
    cancels most of its lag) is replaced by the identified delay alone
    (``G0 = 1/(1 + T s)`` with ``T`` half of it).
    """

    name = "smith"
    summary = ("Smith predictor around the actuator's loop (delay-free model G0 = the loop's "
               "lag, PI at 60 Hz)")

    def __init__(self, bandwidth_hz: float = 60.0, kp=None, ki=None, delay_s=None, lag_s=None,
                 split_hz: float = 200.0) -> None:
        super().__init__(bandwidth_hz, kp, ki, delay_s, lag_s, split_hz)

    def reset(self, plant: PlantModel) -> None:
        """Design from ``plant`` (its tf only when it has no zeros)."""
        tf = plant.tf
        if tf is not None and np.atleast_1d(tf.zeros()).size:
            plant = PlantModel(dt=plant.dt, tf=None, delay_s=plant.delay_s,
                               simulate=plant.simulate)
        super().reset(plant)
