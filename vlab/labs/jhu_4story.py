"""jhu-4story: substructure shake-table test with a force-controlled actuator (seed 001).

The whole structure is a 4-storey linear shear building (every storey 70 kg,
5·10⁴ N/m, 187 N·s/m: first mode 1.48 Hz, 1.75 %). Storey 1 is physical, on a
small uniaxial shake table; storeys 2–4 are computed. A hydraulic actuator on a
reaction frame pushes on floor 1 through a load cell with the restoring force
of the first computational storey; the computed storeys are driven at their
base by the accelerometer on floor 1.

Hardware is a documented *(choice)* after "realistic values compatible with
the Johns Hopkins shake table" (LABS.md): a 150 kg platform on a 25 kN table
actuator (±0.1 m), and a 5 kN force actuator (±0.1 m) whose ram (3 kg) reaches
the floor through a 5·10⁷ N/m load cell. The oil column of each actuator is
the stiffness ``4β_eA²/V_t`` in MuJoCo; valves are stepped in Python
(:mod:`vlab.loading.hydraulics`).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import mujoco
import numpy as np

from vlab.cache import cached_design
from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.force_control import (DecouplingController, ForceControlDesign,
                                            design_force_control, table_flow_model)
from vlab.controllers.linear import DigitalFilter
from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.partition import ForceBasedPartition
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure, shear_building
from vlab.loading.hydraulics import (HydraulicActuatorSpec, ServoValve,
                                     add_ram_through_load_cell)
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import Sensor, SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab.loading.table import displacement_reference
from vlab import identification, mjcf, params
from vlab.params import Param, ParamSet
from vlab.specimen import Specimen
from vlab.record import WritesColumns

G = 9.80665

PARAMS = (
    Param("structure.storey_mass", 70.0, "kg", "mass of every floor", minimum=1e-3),
    Param("structure.storey_stiffness", 5.0e4, "N/m", "stiffness of every storey", minimum=1.0),
    Param("structure.storey_damping", 187.0, "N·s/m", "storey dashpot of every storey", minimum=0.0),
    Param("loop.rate_hz", 1000.0, "Hz", "control (loop) rate; 1000, 1024, 2048, 4096 …",
          minimum=100.0, maximum=20000.0),
    Param("loop.dt_physics_s", 0.0, "s",
          "MuJoCo physics step; must divide the control step (0: automatic — control step / 5, "
          "or one RK4 step per control step for the ideal loading system)", minimum=0.0),
    Param("substructure.integrator", "central-difference", "-",
          "integrator of the computed storeys",
          choices=("central-difference", "cr", "kr-alpha", "exact", "rk4")),
    Param("table.platform_mass", 150.0, "kg", "shake-table platform and ram mass", minimum=1.0),
    Param("table.kp", 1500.0, "V/m", "table servo-controller proportional gain", minimum=0.0),
    Param("table.ki", 0.0, "V/(m·s)", "table servo-controller integral gain", minimum=0.0),
    Param("table.kd", 0.0, "V·s/m", "table servo-controller derivative gain", minimum=0.0),
    Param("table.dp_gain", 9.0e-5, "V/N", "differential-pressure (oil-column force) feedback "
          "that damps the oil-column resonance", minimum=0.0),
    Param("table.dp_highpass_hz", 0.5, "Hz", "high-pass on the differential-pressure feedback",
          minimum=0.0),
    Param("table.velocity_feedforward", 0.0, "-",
          "fraction of the reference velocity fed forward to the table valve (0: PID only)",
          minimum=0.0, maximum=1.5),
    Param("table.highpass_hz", 0.5, "Hz", "high-pass of the acceleration-to-displacement "
          "conversion of the table reference", minimum=0.01, maximum=2.0),
    Param("table.stroke", 0.1, "m", "table actuator stroke (±)", minimum=1e-3),
    Param("table.piston_area", 1.2e-3, "m²", "table actuator piston area", minimum=1e-6),
    Param("table.rated_flow", 1.0e-3, "m³/s", "table servo-valve rated flow", minimum=1e-7),
    Param("force.piston_area", 2.5e-4, "m²", "force actuator piston area", minimum=1e-6),
    Param("force.oil_volume", 5.0e-5, "m³", "force actuator chamber volume", minimum=1e-7),
    Param("force.rated_flow", 2.5e-4, "m³/s", "force actuator servo-valve rated flow", minimum=1e-7),
    Param("force.stroke", 0.1, "m", "force actuator stroke (±)", minimum=1e-3),
    Param("force.ram_mass", 3.0, "kg", "force actuator ram mass", minimum=0.01),
    Param("force.load_cell_stiffness", 5.0e7, "N/m", "load cell stiffness", minimum=1e4),
    Param("force.crossover_hz", 30.0, "Hz", "wanted gain crossover of the force loop "
          "(lowered if the margins require it)", minimum=0.5),
    Param("force.gain_margin_db", 8.0, "dB", "required gain margin of the force loop", minimum=1.0),
    Param("force.phase_margin_deg", 50.0, "deg", "required phase margin of the force loop",
          minimum=10.0, maximum=89.0),
    Param("force.decoupling", True, "-", "use the decoupling controller C_D"),
    Param("hydraulics.supply_pressure", 21.0e6, "Pa", "supply pressure of both actuators",
          minimum=1e5),
    Param("hydraulics.bulk_modulus", 1.4e9, "Pa", "effective bulk modulus of the oil", minimum=1e7),
    Param("hydraulics.valve_time_constant", 0.002, "s", "servo-valve time constant",
          minimum=1e-5),
    Param("sensors.acc_noise", 0.02, "m/s²", "accelerometer noise RMS", minimum=0.0),
    Param("sensors.force_noise", 0.5, "N", "load-cell noise RMS", minimum=0.0),
    Param("sensors.lvdt_noise", 2.0e-6, "m", "LVDT noise RMS", minimum=0.0),
    Param("sensors.adc_bits", 16, "bit", "A/D resolution over each sensor's range",
          minimum=8, maximum=32),
    Param("specimen.file", "", "-", "MJCF of the physical half (empty: vlab/assets/"
          "jhu-4story.xml); what it says is the specimen"),
)
#: the shipped specimen file (vlab/assets/)
SPECIMEN_FILE = "jhu-4story.xml"

OUTPUTS = ("floor1.disp", "floor1.abs_acc", "floor2.disp", "floor2.abs_acc", "floor3.disp",
           "floor3.abs_acc", "floor4.disp", "floor4.abs_acc")
ACTUATORS = ("table", "force")
N_STOREYS = 4
#: identification: one excitation period, s, and the periods averaged after a transient one
IDENTIFICATION_PERIOD_S = 8.192
IDENTIFICATION_PERIODS = 10
#: the commissioning experiments: (valve excited — 0 table, 1 force —, excitation RMS, V).
#: The force loop is designed on the first and the last; the decoupler on the first two:
#: the force stays near zero in the second, as it does where the decoupler works (at 0.2 V
#: the force valve's square-root law biases Ĥ_fe,uf by several per cent, which C_f
#: tolerates and C_D does not; at 0.01 V the anti-resonance is lost in the load-cell noise)
IDENTIFICATION_EXPERIMENTS = ((0, 0.3), (1, 0.01), (1, 0.2))
#: table P gain during identification, V/m: a low commissioning gain leaves the excitation
#: its low-frequency power (a stiff loop suppresses it and ill-conditions the MIMO estimate)
IDENTIFICATION_TABLE_KP = 300.0


def physical_storey(p: ParamSet) -> tuple[float, float, float]:
    """Mass (kg), stiffness (N/m) and damping (N·s/m) of storey 1, read from the specimen.

    From the compiled model of the storey (the specimen file with the
    parameters' edits, :func:`build_physical`): the joint-space mass of the
    ``storey1`` DOF (``mj_fullM``), its joint stiffness and its damping.

    Parameters
    ----------
    p : ParamSet
    """
    model = build_physical(p, ideal=True).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "storey1")
    dof = int(model.jnt_dofadr[j])
    return float(full[dof, dof]), float(model.jnt_stiffness[j]), float(model.dof_damping[dof])


def whole_structure(p: ParamSet) -> LinearStructure:
    """The 4-storey shear building of the whole structure.

    Storey 1 as the specimen file says (:func:`physical_storey`), storeys 2–4
    from the parameters (the computed substructure).

    Parameters
    ----------
    p : ParamSet
    """
    n = N_STOREYS
    m1, k1, c1 = physical_storey(p)
    m, k, c = p["structure.storey_mass"], p["structure.storey_stiffness"], p["structure.storey_damping"]
    return shear_building([m1] + [m] * (n - 1), [k1] + [k] * (n - 1), [c1] + [c] * (n - 1))


def loop_steps(p: ParamSet) -> tuple[float, float]:
    """Control step and physics step (automatic: five substeps), s."""
    return params.loop_steps(p, 5)


def actuator_specs(p: ParamSet) -> tuple[HydraulicActuatorSpec, HydraulicActuatorSpec]:
    """Table and force actuators."""
    return (HydraulicActuatorSpec.from_params(p, "table", 2e-12, oil_volume_m3=3e-4),
            HydraulicActuatorSpec.from_params(p, "force", 1e-12))


def build_physical(p: ParamSet, ideal: bool = False) -> mujoco.MjSpec:
    """The MuJoCo model of the physical half: the specimen file, edited by ``--set``.

    The realistic model is the file (``specimen.file``, default
    ``vlab/assets/jhu-4story.xml``) with what the parameters change written
    into it; the ideal one is storey 1 alone in the table's frame, with the
    file's values of its elements (:func:`vlab.mjcf.specimen_model`).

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

    How the parameters map to the model (``vlab/assets/jhu-4story.xml`` was
    generated from it at the defaults; :func:`build_physical` applies the
    parameters' changes to the file).

    Realistic: table platform (slide joint, rollers' viscous friction), storey 1
    (slide joint relative to the platform with the storey spring and dashpot),
    the force actuator's ram on a stiff load-cell joint on floor 1, and the two
    oil columns. Ideal: storey 1 alone, in the table's frame (the ideal table
    imposes the ground acceleration exactly, the ideal actuator the force).

    Parameters
    ----------
    p : ParamSet
    ideal : bool
        The ideal loading system's model.
    """
    spec = mujoco.MjSpec()
    spec.modelname = "jhu-4story" + ("-ideal" if ideal else "")
    slide, box = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtGeom.mjGEOM_BOX
    S, OBJ = mujoco.mjtSensor, mujoco.mjtObj
    m, k, c = p["structure.storey_mass"], p["structure.storey_stiffness"], p["structure.storey_damping"]
    world = spec.worldbody
    world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1], rgba=[0.85, 0.85, 0.85, 1],
                   contype=0, conaffinity=0)
    if ideal:
        base = world
    else:
        base = world.add_body(name="table", pos=[0, 0, 0.06])
        base.add_joint(name="table", type=slide, axis=[1, 0, 0], damping=200.0)
        base.add_geom(name="platform", type=box, size=[0.45, 0.35, 0.05], mass=p["table.platform_mass"],
                      rgba=[0.3, 0.35, 0.45, 1], contype=0, conaffinity=0)
        base.add_site(name="table_acc")
        frame = world.add_body(name="reaction_frame", pos=[0.95, 0, 0.55])
        frame.add_geom(type=box, size=[0.05, 0.3, 0.55], rgba=[0.4, 0.4, 0.4, 1], contype=0,
                       conaffinity=0, mass=1.0)
    floor = base.add_body(name="floor1", pos=[0, 0, 0.6])
    floor.add_joint(name="storey1", type=slide, axis=[1, 0, 0], stiffness=k, damping=c)
    floor.add_geom(name="floor1_slab", type=box, size=[0.3, 0.3, 0.03], mass=m,
                   rgba=[0.75, 0.55, 0.3, 1], contype=0, conaffinity=0)
    for sx in (-0.27, 0.27):
        for sy in (-0.27, 0.27):
            floor.add_geom(type=box, size=[0.01, 0.01, 0.27], pos=[sx, sy, -0.3], mass=0.0,
                           rgba=[0.2, 0.2, 0.2, 1], contype=0, conaffinity=0)
    floor.add_site(name="floor1_acc")
    spec.add_sensor(name="floor1_acc", type=S.mjSENS_ACCELEROMETER, objtype=OBJ.mjOBJ_SITE,
                    objname="floor1_acc")
    spec.add_sensor(name="floor1_lvdt", type=S.mjSENS_JOINTPOS, objtype=OBJ.mjOBJ_JOINT,
                    objname="storey1")
    if ideal:
        return spec
    table_act, force_act = actuator_specs(p)
    table_act.add_to_spec(spec, "table", "table", on_tendon=False)
    add_ram_through_load_cell(spec, floor, force_act, "force", ("table", "storey1"),
                              p["force.load_cell_stiffness"], p["force.ram_mass"],
                              x=0.32, length=0.58, radius=0.025)
    spec.add_sensor(name="table_lvdt", type=S.mjSENS_JOINTPOS, objtype=OBJ.mjOBJ_JOINT,
                    objname="table")
    spec.add_sensor(name="table_acc", type=S.mjSENS_ACCELEROMETER, objtype=OBJ.mjOBJ_SITE,
                    objname="table_acc")
    spec.add_sensor(name="table_dp", type=S.mjSENS_ACTUATORFRC, objtype=OBJ.mjOBJ_ACTUATOR,
                    objname="table")
    spec.add_sensor(name="load_cell", type=S.mjSENS_JOINTPOS, objtype=OBJ.mjOBJ_JOINT,
                    objname="load_cell")
    spec.add_sensor(name="force_lvdt", type=S.mjSENS_TENDONPOS, objtype=OBJ.mjOBJ_TENDON,
                    objname="force_piston")
    return spec


def table_force_range(p: ParamSet) -> float:
    """Range of the table's differential-pressure transducer, as force (N)."""
    return p["table.piston_area"] * p["hydraulics.supply_pressure"]


def table_servo_settings(p: ParamSet) -> TableServoSettings:
    """The table servo-controller's gains from the preset parameters."""
    return TableServoSettings(kp=p["table.kp"], ki=p["table.ki"], kd=p["table.kd"],
                              velocity_feedforward=p["table.velocity_feedforward"],
                              dp_gain=p["table.dp_gain"], dp_highpass_hz=p["table.dp_highpass_hz"])


def sensors(p: ParamSet, ideal: bool) -> list[Sensor]:
    """The DAQ channels: floor accelerometer and LVDT, table LVDT and accelerometer, load cell."""
    q = 2.0 ** -(p["sensors.adc_bits"] - 1)
    acc_range, force_range, lvdt_range = 5 * G, 5000.0, 0.1
    out = [Sensor("floor1.acc", "floor1_acc", 0, 1.0, "m/s²", p["sensors.acc_noise"], acc_range * q),
           Sensor("floor1.lvdt", "floor1_lvdt", 0, 1.0, "m", p["sensors.lvdt_noise"], lvdt_range * q)]
    if not ideal:
        out += [Sensor("table.lvdt", "table_lvdt", 0, 1.0, "m", p["sensors.lvdt_noise"], lvdt_range * q),
                Sensor("table.acc", "table_acc", 0, 1.0, "m/s²", p["sensors.acc_noise"], acc_range * q),
                Sensor("table.dp_force", "table_dp", 0, 1.0, "N", p["sensors.force_noise"] * 10,
                       table_force_range(p) * q),
                Sensor("force.load_cell", "load_cell", 0, p["force.load_cell_stiffness"], "N",
                       p["sensors.force_noise"], force_range * q)]
    return out


class TableForceLoading(WritesColumns):
    """The realistic loading system: table under PID, force actuator under C_f + C_D.

    Parameters
    ----------
    p : ParamSet
    ground_acc : ndarray
        Target ground acceleration per loop step, m/s² (n_steps + 1 samples).
    compensator : Compensator
        On the force channel's command path (target force → force reference).
    design : ForceControlDesign
    table_compensator : Compensator or None
        On the table's command path (displacement reference → command), if any.
    n_steps : int
    rng : numpy.random.Generator
        Sensor noise.
    """

    def __init__(self, p: ParamSet, ground_acc: np.ndarray, compensator: Compensator,
                 design: ForceControlDesign, n_steps: int, rng: np.random.Generator,
                 table_compensator: Compensator | None = None):
        dt, dtp = loop_steps(p)
        self.dt = dt
        self.specimen = Specimen(build_physical(p, ideal=False), dt, dtp)
        self.table_spec, self.force_spec = actuator_specs(p)
        self.valves = (ServoValve(self.table_spec, dt), ServoValve(self.force_spec, dt))
        self.sensors = SensorArray(sensors(p, False), self.specimen, n_steps, rng)
        s = self.sensors
        self._i_floor_acc, self._i_floor_lvdt = s.index("floor1.acc"), s.index("floor1.lvdt")
        self._i_table_lvdt, self._i_table_acc = s.index("table.lvdt"), s.index("table.acc")
        self._i_force = s.index("force.load_cell")
        self.ground_acc = ground_acc
        self.disp_ref, self.vel_ref, _ = displacement_reference(ground_acc, dt, p["table.highpass_hz"])
        self.servo = TableServo(table_servo_settings(p), self.table_spec, dt)
        self._i_dp = s.index("table.dp_force")
        self.dp_meas = 0.0
        self.cf = DigitalFilter.from_tf(design.cf, dt)
        self.cd = (DecouplingController(design.decoupling, self.table_spec, dt)
                   if p["force.decoupling"] else None)
        self.compensator = compensator
        self.table_compensator = table_compensator
        self.x_command = 0.0
        self.interlocks = ActuatorInterlocks(self.specimen, ACTUATORS, (self.table_spec, self.force_spec))
        self.i_table = self.specimen.actuator_index("table")
        self.i_force = self.specimen.actuator_index("force")
        self.interface = np.zeros(1)
        self.f_meas = 0.0
        self.x_meas = 0.0
        self.u = [0.0, 0.0]
        self.f_command = 0.0
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "table.disp_measured",
                "table.acc_true", "force.target", "force.command", "force.measured",
                "table.valve_v", "force.valve_v", "floor1.acc_measured", "floor1.disp_measured",
                "table.stroke", "table.velocity", "table.force",
                "force.stroke", "force.velocity", "force.force"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Table: PID on the displacement reference; force: compensator, then C_f + C_D."""
        x_ref = self.disp_ref[n + 1]
        if self.table_compensator is not None:
            x_ref = self.table_compensator.step(t, x_ref, self.x_meas)
        self.x_command = x_ref
        u_d = self.servo.step(x_ref, self.vel_ref[n + 1], self.x_meas, self.dp_meas)
        f_c = self.compensator.step(t, targets[1], self.f_meas)
        self.f_command = f_c
        u_f = self.cf.step(f_c - self.f_meas)
        if self.cd is not None:
            u_f += self.cd.step(u_d, self.dp_meas)
        self.u[0], self.u[1] = u_d, u_f
        ctrl, af = self.specimen.ctrl, self.specimen.actuator_force
        ctrl[self.i_table] = self.valves[0].flow_rate(u_d, af[self.i_table])
        ctrl[self.i_force] = self.valves[1].flow_rate(u_f, af[self.i_force])
        self._targets = targets

    def measure(self, n: int) -> np.ndarray:
        """Read the DAQ; the interface measurement is floor 1's absolute acceleration."""
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        self.f_meas = v[self._i_force]
        self.x_meas = v[self._i_table_lvdt]
        self.dp_meas = v[self._i_dp]
        self.interface[0] = v[self._i_floor_acc]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets, commands, measurements and actuator states of step ``n``."""
        c, v, tv = self._cols, self.sensors.values, self.sensors.true_values
        d = self.specimen.data
        it, jf = self.i_table, self.i_force
        row[c[0]] = self.ground_acc[n + 1]
        row[c[1]] = self.x_command
        row[c[2]] = v[self._i_table_acc]
        row[c[3]] = v[self._i_table_lvdt]
        row[c[4]] = tv[self._i_table_acc]
        row[c[5]] = self._targets[1]
        row[c[6]] = self.f_command
        row[c[7]] = self.f_meas
        row[c[8]] = self.u[0]
        row[c[9]] = self.u[1]
        row[c[10]] = v[self._i_floor_acc]
        row[c[11]] = v[self._i_floor_lvdt]
        length, velocity, force = d.actuator_length, d.actuator_velocity, d.actuator_force
        row[c[12]] = length[it]
        row[c[13]] = velocity[it]
        row[c[14]] = force[it]
        row[c[15]] = length[jf]
        row[c[16]] = velocity[jf]
        row[c[17]] = force[jf]

    def check(self, t: float):
        """Stroke, velocity and force capacities."""
        return self.interlocks.check(t)


class IdealTableForceLoading(WritesColumns):
    """The ideal loading system: the table imposes ``ü_g`` exactly, the actuator the force.

    The physical storey is simulated in the table's frame: the ground motion acts
    as the inertial load ``−m·ü_g`` and the interface force is applied exactly,
    both as their mean over the step (trapezoidal hold: second-order accurate)
    while the physics advances, and at their end-of-step values when the
    sensors are read. Sensors are exact and undelayed.
    """

    def __init__(self, p: ParamSet, ground_acc: np.ndarray, n_steps: int):
        dt, dtp = loop_steps(p)
        if not p["loop.dt_physics_s"]:
            dtp = dt  # automatic: one RK4 step per control step (the storey alone: ω·Δt ≈ 0.03)
        self.specimen = Specimen(build_physical(p, ideal=True), dt, dtp, integrator="rk4")
        self.sensors = SensorArray(sensors(p, True), self.specimen, n_steps,
                                   np.random.default_rng(0), ideal=True)
        self.mass = physical_storey(p)[0]
        self.ground_acc = ground_acc
        self.qfrc = self.specimen.data.qfrc_applied
        self.interface = np.zeros(1)
        self._force = 0.0
        self._cols: list[int] = []

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["table.target", "table.command", "table.measured", "table.acc_true",
                "force.target", "force.command", "force.measured",
                "floor1.acc_measured", "floor1.disp_measured"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Apply ``−m·ü_g`` and the target force (means over the step) to the storey."""
        ag = 0.5 * (self.ground_acc[n] + self.ground_acc[n + 1])
        f_prev, self._force = self._force, targets[1]
        self.qfrc[0] = -self.mass * ag + 0.5 * (f_prev + self._force)

    def measure(self, n: int) -> np.ndarray:
        """Exact absolute acceleration of floor 1 at the end of the step."""
        self.qfrc[0] = -self.mass * self.ground_acc[n + 1] + self._force
        self.specimen.sense()
        v = self.sensors.read(n + 1)
        self.interface[0] = v[0] + self.ground_acc[n + 1]
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets equal commands equal measurements."""
        ag = self.ground_acc[n + 1]
        vals = (ag, ag, ag, ag, self._force, self._force, self._force, self.interface[0],
                self.sensors.values[1])
        for j, x in zip(self._cols, vals):
            row[j] = x

    def check(self, t: float):
        """An ideal loading system has no limits."""
        return None


def _identification_experiment(p: ParamSet, excited: int, rms_v: float, period: int,
                                seed: int) -> tuple[np.ndarray, np.ndarray]:
    """One commissioning experiment: a periodic excitation on one valve; return the records.

    As in a lab's commissioning: the table under its servo-controller with a
    low proportional gain (``IDENTIFICATION_TABLE_KP``), the force actuator
    under a low proportional force gain, a flat-spectrum periodic excitation
    (``IDENTIFICATION_PERIODS`` + 1 periods) added to the valve signal
    ``excited`` (0: table, 1: force) with the RMS ``rms_v`` (V); sensors with
    their noise. The plant's open-loop responses do not depend on these
    gains; their estimate's conditioning does.

    Returns
    -------
    inputs : ndarray, shape (n, 3)
        Table valve signal u_d (V), its modelled flow q̂ (m/s,
        :func:`~vlab.controllers.force_control.table_flow_model`), force valve
        signal u_f (V).
    outputs : ndarray, shape (n, 2)
        Table LVDT (m) and load cell (N).
    """
    dt, dtp = loop_steps(p)
    n = period * (IDENTIFICATION_PERIODS + 1)
    table_spec, force_spec = actuator_specs(p)
    sp = Specimen(build_physical(p), dt, dtp)
    arr = SensorArray(sensors(p, False), sp, n, np.random.default_rng(seed))
    i_x, i_f, i_dp = arr.index("table.lvdt"), arr.index("force.load_cell"), arr.index("table.dp_force")
    valves = (ServoValve(table_spec, dt), ServoValve(force_spec, dt))
    flow_model = table_flow_model(table_spec, dt)
    excitation = np.zeros((n, 2))
    excitation[:, excited] = np.tile(
        identification.band_limited_noise(period, dt, min(200.0, 0.4 / dt), rms_v, seed=seed),
        IDENTIFICATION_PERIODS + 1)
    servo = TableServo(dataclasses.replace(table_servo_settings(p), kp=IDENTIFICATION_TABLE_KP,
                                           ki=0.0, kd=0.0), table_spec, dt)
    kf = 0.2 / max(force_spec.force_capacity_n, 1.0)
    u = np.zeros((n, 3))
    y = np.zeros((n, 2))
    ctrl, af = sp.ctrl, sp.actuator_force
    it, jf = sp.actuator_index("table"), sp.actuator_index("force")
    x_m = f_m = dp = 0.0
    for k in range(n):
        u_d = servo.step(0.0, 0.0, x_m, dp) + excitation[k, 0]
        u_f = -kf * f_m + excitation[k, 1]
        u[k] = u_d, flow_model.flow_rate(u_d, dp), u_f
        ctrl[it] = valves[0].flow_rate(u_d, af[it])
        ctrl[jf] = valves[1].flow_rate(u_f, af[jf])
        sp.advance()
        sp.sense()
        vals = arr.read(k + 1)
        x_m, f_m, dp = vals[i_x], vals[i_f], vals[i_dp]
        y[k] = x_m, f_m
    return u, y


@functools.lru_cache(maxsize=8)
def _design_cached(items: tuple) -> tuple[ForceControlDesign, tuple]:
    p = ParamSet(PARAMS, dict(items))
    return cached_design("jhu-4story", items, lambda: _identify_and_design(p))


def _identify_and_design(p: ParamSet) -> tuple[ForceControlDesign, tuple]:
    dt, _ = loop_steps(p)
    period = int(round(IDENTIFICATION_PERIOD_S / dt))
    table, small, large = [_identification_experiment(p, excited, rms, period, seed=12345 + i)
                           for i, (excited, rms) in enumerate(IDENTIFICATION_EXPERIMENTS)]
    f, h_exp = identification.periodic_frf([table[0][:, [0, 2]], large[0][:, [0, 2]]],
                                           [table[1], large[1]], period, dt)
    _, h_flow = identification.periodic_frf([table[0][:, [1, 2]], small[0][:, [1, 2]]],
                                            [table[1][:, [1]], small[1][:, [1]]], period, dt)
    flow_ratio = h_flow[:, 0, 0] / h_flow[:, 0, 1]
    dsg = design_force_control(f, h_exp, flow_ratio, dt, fmax=min(200.0, 0.4 / dt),
                               gain_margin_db=p["force.gain_margin_db"],
                               phase_margin_deg=p["force.phase_margin_deg"],
                               crossover_hz=p["force.crossover_hz"])
    return dsg, (f, h_exp, flow_ratio)


def design(p: ParamSet) -> tuple[ForceControlDesign, tuple]:
    """Identify ``H_EXP`` on the virtual set-up and design C_f and C_D.

    Deterministic for given parameters (the identification's noise is seeded),
    so the result is cached in the process and on disk (:mod:`vlab.cache`).

    Returns
    -------
    design : ForceControlDesign
    identified : tuple
        ``(freq_hz, H_EXP (nf, 2, 2), Ĥ_fe,q/Ĥ_fe,uf (nf,))``.
    """
    return _design_cached(tuple(sorted(p.values.items())))


def force_plant_model(p: ParamSet, dsg: ForceControlDesign) -> PlantModel:
    """What the force channel's compensator is given: the predicted closed force loop."""
    dt, _ = loop_steps(p)
    from vlab.identification import equivalent_delay
    delay = equivalent_delay(dsg.closed_loop, 0.5, 10.0)
    return PlantModel(dt=dt, tf=dsg.closed_loop, delay_s=max(delay, 0.0))


def table_plant_model(p: ParamSet) -> PlantModel:
    """The table's displacement loop as its compensator sees it.

    Not identified: the first-order loop of a proportional servo on a valve of
    velocity gain ``K_v`` (crossover ``ω = k_p·K_v``, delay ``1/ω``).
    """
    import control as ct
    dt, _ = loop_steps(p)
    table, _ = actuator_specs(p)
    w = p["table.kp"] * table.velocity_capacity_m_s / table.voltage_limit_v
    return PlantModel(dt=dt, tf=ct.tf([w], [1.0, w]), delay_s=1.0 / w)


def assemble(p: ParamSet, ground_acc: np.ndarray, compensator, ideal: bool,
             rng: np.random.Generator):
    """Partition, loading system and integrator of one run.

    Parameters
    ----------
    p : ParamSet
    ground_acc : ndarray
        Target ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
    compensator : Compensator or dict
        Force-channel compensator, or ``{"force": …, "table": …}`` (ignored with
        ``ideal``).
    ideal : bool
    rng : numpy.random.Generator

    Returns
    -------
    (partition, loading, info) : tuple
        ``info`` holds the design figures for the report.
    """
    dt, _ = loop_steps(p)
    n_steps = len(ground_acc) - 1
    n_c = N_STOREYS - 1
    comp = shear_building([p["structure.storey_mass"]] * n_c, [p["structure.storey_stiffness"]] * n_c,
                          [p["structure.storey_damping"]] * n_c)
    integrator = make_integrator(p["substructure.integrator"], comp.M, comp.C, comp.K, dt)
    partition = ForceBasedPartition(comp, integrator, p["structure.storey_stiffness"],
                                    p["structure.storey_damping"], ground_acc)
    info: dict = {}
    if ideal:
        loading = IdealTableForceLoading(p, ground_acc, n_steps)
    else:
        comps = compensator if isinstance(compensator, dict) else {"force": compensator}
        force_comp = comps.get("force") or Compensator()
        table_comp = comps.get("table")
        dsg, _ = design(p)
        plant = force_plant_model(p, dsg)
        force_comp.reset(plant)
        if table_comp is not None:
            table_comp.reset(table_plant_model(p))
        loading = TableForceLoading(p, ground_acc, force_comp, dsg, n_steps, rng, table_comp)
        info = {"force_loop": {"gain_margin_db": round(dsg.gain_margin_db, 2),
                               "phase_margin_deg": round(dsg.phase_margin_deg, 1),
                               "crossover_hz": round(dsg.crossover_hz, 2),
                               "predicted_delay_ms": round(plant.delay_s * 1e3, 2),
                               "plant_fit_error_pct": round(dsg.plant_fit_error_pct, 1),
                               "decoupling_fit_error_pct": round(dsg.decoupling_fit_error_pct, 1)}}
    return partition, loading, info


def outputs(p: ParamSet, record, ground_acc: np.ndarray) -> None:
    """Add the named outputs: hybrid, reference and target-motion reference floors.

    Hybrid: floor 1 measured, floors 2–4 computed; displacements relative to the
    shake table (the structure's base), absolute accelerations measured (floor 1)
    or the computed relative acceleration plus the measured base acceleration.
    ``reference``: the whole structure driven by the acceleration the table
    actually produced (exact linear response); ``reference_target``: driven by
    the target motion ``ground_acc`` (samples at t = 0 … the last step).
    """
    d1 = record["floor1.disp_measured"]
    a_base = record["interface.base_acc"]
    record.add("hybrid.floor1.disp", d1)
    record.add("hybrid.floor1.abs_acc", record["floor1.acc_measured"])
    for f in range(2, N_STOREYS + 1):
        record.add(f"hybrid.floor{f}.disp", d1 + record[f"comp.floor{f}.rel_disp"])
        record.add(f"hybrid.floor{f}.abs_acc", a_base + record[f"comp.floor{f}.rel_acc"])
    whole = whole_structure(p)
    dt, _ = loop_steps(p)
    achieved = np.concatenate([[0.0], record["table.acc_true"]])  # the table starts at rest
    for prefix, acc in (("reference", achieved), ("reference_target", ground_acc)):
        x, _v, a_abs = simulate_linear(whole, acc, dt)
        for i in range(N_STOREYS):
            record.add(f"{prefix}.floor{i + 1}.disp", x[1:, i])
            record.add(f"{prefix}.floor{i + 1}.abs_acc", a_abs[1:, i])


class InteractionStep(NamedTuple):
    """Result of :func:`interaction_step_test` (forces after the step, N)."""

    peak_measured_n: float
    peak_physical_n: float
    measured_n: np.ndarray
    physical_n: np.ndarray


def interaction_step_test(p: ParamSet, decoupling: bool, step_m: float = 0.005,
                          duration_s: float = 1.0) -> InteractionStep:
    """Seed 001, Fig. 3: a table displacement step with a zero force reference.

    The force actuator should hold zero force while the table moves the
    specimen under it; the decoupling controller C_D removes most of the
    disturbance. The step is taken at t = 0.1 s.

    Parameters
    ----------
    p : ParamSet
    decoupling : bool
        With or without C_D.
    step_m : float
        Table displacement step, m.
    duration_s : float
        Length of the test, s.

    Returns
    -------
    InteractionStep
        The load-cell force as measured (with the sensor's noise: its peak
        has a floor of about three noise RMS) and the physical force in the
        load cell, from the step on, with their peaks.
    """
    dt, _ = loop_steps(p)
    n = int(round(duration_s / dt))
    q = ParamSet(PARAMS, {**p.values, "force.decoupling": decoupling})
    dsg, _ = design(p)
    comp = Compensator()
    comp.reset(PlantModel(dt=dt))
    loading = TableForceLoading(q, np.zeros(n + 1), comp, dsg, n, np.random.default_rng(0))
    start = int(round(0.1 / dt))
    loading.disp_ref = np.where(np.arange(n + 1) >= start, step_m, 0.0)
    loading.vel_ref = np.zeros(n + 1)
    targets = np.zeros(2)
    measured, physical = np.zeros(n), np.zeros(n)
    true_values, i_cell = loading.sensors.true_values, loading._i_force
    for k in range(n):
        loading.drive(k, (k + 1) * dt, targets)
        loading.specimen.advance()
        loading.measure(k)
        measured[k] = loading.f_meas
        physical[k] = true_values[i_cell]
    measured, physical = measured[start:], physical[start:]
    return InteractionStep(float(np.max(np.abs(measured))), float(np.max(np.abs(physical))),
                           measured, physical)


def preset():
    """The jhu-4story :class:`~vlab.labs.Preset`."""
    import sys

    from vlab.controllers.force_control import PseudoInverseFeedforward
    from vlab.labs import Preset, compensators_with
    m = sys.modules[__name__]
    return Preset(
        id="jhu-4story",
        title="first storey of a 4-storey shear building on a shake table, force-controlled "
              "actuator at its top",
        partition="force",
        source="seed 001: Stehman & Nakata, 10NCEE 2014",
        params=m.PARAMS,
        actuators=m.ACTUATORS,
        sensors=("floor1.acc", "floor1.lvdt", "table.lvdt", "table.acc", "force.load_cell"),
        outputs=m.OUTPUTS,
        compensators=compensators_with(PseudoInverseFeedforward),
        default_compensator="pseudo-inverse",
        default_motion="synthetic:clough-penzien?duration=20&seed=1",
        default_pga_g=0.2,
        module=m,
        compensated_channels=("force", "table"),
    )
