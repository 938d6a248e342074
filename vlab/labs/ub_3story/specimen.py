"""The physical half of ub-3story.

The middle storey on its shake table with the actuator (MJCF), and its sensors.
"""

from __future__ import annotations

import mujoco

from vlab import mjcf
from vlab.errors import InputError
from vlab.loading.hydraulics import add_ram_through_load_cell
from vlab.loading.sensors import Sensor
from vlab.params import ParamSet

from .parameters import G, PARAMS, SPECIMEN_FILE, actuator_specs, loop_steps


def built_mass(p: ParamSet) -> float:
    """Mass of the specimen's floor as built, kg."""
    frac = p["specimen.mass_fraction"] or (1.0 - p["alpha_m"])
    return frac * p["structure.storey_mass"]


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
