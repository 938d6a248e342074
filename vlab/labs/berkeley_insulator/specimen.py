"""The physical half of berkeley-insulator.

The insulator on the 1.22 m table and on its conventional-test support (MJCF), and the
sensors.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco

from vlab.errors import InputError
from vlab.hybrid.structure import LinearStructure
from vlab.loading.sensors import Sensor
from vlab import mjcf
from vlab.params import ParamSet

from .parameters import (G, PARAMS, PLATFORM_HALF, RIG_FILE, SPECIMEN_FILE, SUPPORT_HEIGHT,
                         actuator_specs, loop_steps)
from .insulator import (InsulatorDesign, _add_insulator, _base_spec, _fixed_base_spec,
                        insulator_design)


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
    specimen, shipped = mjcf.specimen_file(p, SPECIMEN_FILE), mjcf.asset_path(SPECIMEN_FILE)
    if Path(specimen).resolve() == Path(shipped).resolve():
        return rig                          # the shipped insulator: nothing to carry over
    changes = mjcf.edits(mjcf.load_spec(shipped), mjcf.load_spec(specimen))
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


def _cst_sensors(p: ParamSet) -> list[Sensor]:
    q = 2.0 ** -(p["sensors.adc_bits"] - 1)
    return [Sensor("support.lvdt", "support_lvdt", 0, 1.0, "m", p["sensors.lvdt_noise"], 0.2 * q),
            Sensor("support.acc", "support_acc", 0, 1.0, "m/s²", p["sensors.acc_noise"], 5 * G * q),
            *sensors(p, True)]
