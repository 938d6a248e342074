"""The physical half of jhu-4story.

The storey on its shake table (MJCF), the rig and its sensors.
"""

from __future__ import annotations


import mujoco

from vlab.linearisation import linearise
from vlab.loading.hydraulics import add_ram_through_load_cell
from vlab.loading.sensors import Sensor
from vlab.loading.servo import TableServoSettings
from vlab import mjcf
from vlab.params import ParamSet

from .parameters import G, PARAMS, SPECIMEN_FILE, actuator_specs, loop_steps


def physical_storey(p: ParamSet) -> tuple[float, float, float]:
    """Mass (kg), stiffness (N/m) and damping (N·s/m) of storey 1, read from the specimen.

    From the compiled model of the storey (the specimen file with the
    parameters' edits, :func:`build_physical`): the joint-space mass, stiffness
    and damping of the ``storey1`` DOF (:func:`vlab.linearisation.linearise`).

    Parameters
    ----------
    p : ParamSet
    """
    m, c, k = linearise(build_physical(p, ideal=True).compile(), ["storey1"])
    return float(m[0, 0]), float(k[0, 0]), float(c[0, 0])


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
