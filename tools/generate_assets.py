"""Write the first version of ``vlab/assets/*.xml`` from the labs' design functions.

``python tools/generate_assets.py [--check]`` — the specimen files were
generated once with this tool from the MjSpec design at the default
parameters, with full double precision (``MjSpec.to_xml`` prints six digits;
the numbers are restored from the exact values of the design) and with the
lab's own physics step in ``<option>``. From then on the files are the
specimens; the tool stays as the record of how they were made, and
``--check`` reports whether a file still compiles to its design's model.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from vlab import mjcf  # noqa: E402
from vlab.params import ParamSet  # noqa: E402

_COMMON = ["Opens in MuJoCo's viewer as it is: python -m mujoco.viewer, option mjcf=FILE (the",
           "option's two leading dashes cannot be written inside an XML comment), or",
           "python -c \"import mujoco.viewer; mujoco.viewer.launch_from_path('FILE')\".",
           "The oil columns are integrator actuators (ctrl = piston-rate command, m/s, set by",
           "vlab's servo-valve model); joint positions are relative to the parent body.",
           "Units SI. What this file says is the specimen: the parameters of vlab's set option",
           "(set KEY=VALUE) edit it through MjSpec, attribute by attribute, and nothing else",
           "overrides it."]


def jhu_design() -> mujoco.MjSpec:
    """jhu-4story's physical half at the preset's values (seed 001), built with MjSpec.

    The record of how ``vlab/assets/jhu-4story.xml`` was made: since the preset
    is a lab file of the shake-table kind, the file is the specimen and vlab has
    no builder of it. Table platform (slide joint, rollers' viscous friction),
    storey 1 (slide joint relative to the platform with the storey spring and
    dashpot: 70 kg, 5e4 N/m, 187 N.s/m), the force actuator's 3 kg ram on a
    5e7 N/m load-cell joint on floor 1, the two oil columns (table: A = 1.2e-3 m²,
    V = 0.3 l; force: A = 2.5e-4 m², V = 0.05 l) and the sensors.
    """
    from vlab.loading.hydraulics import HydraulicActuatorSpec, add_ram_through_load_cell
    spec = mujoco.MjSpec()
    spec.modelname = "jhu-4story"
    slide, box = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtGeom.mjGEOM_BOX
    S, OBJ = mujoco.mjtSensor, mujoco.mjtObj
    m, k, c = 70.0, 5.0e4, 187.0
    world = spec.worldbody
    world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1], rgba=[0.85, 0.85, 0.85, 1],
                   contype=0, conaffinity=0)
    base = world.add_body(name="table", pos=[0, 0, 0.06])
    base.add_joint(name="table", type=slide, axis=[1, 0, 0], damping=200.0)
    base.add_geom(name="platform", type=box, size=[0.45, 0.35, 0.05], mass=150.0,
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
    hyd = dict(bulk_modulus_pa=1.4e9, supply_pressure_pa=21.0e6, valve_time_constant_s=0.002)
    table_act = HydraulicActuatorSpec(piston_area_m2=1.2e-3, oil_volume_m3=3e-4,
                                      rated_flow_m3_s=1.0e-3, leakage_m3_s_pa=2e-12, stroke_m=0.1,
                                      **hyd)
    force_act = HydraulicActuatorSpec(piston_area_m2=2.5e-4, oil_volume_m3=5.0e-5,
                                      rated_flow_m3_s=2.5e-4, leakage_m3_s_pa=1e-12, stroke_m=0.1,
                                      **hyd)
    table_act.add_to_spec(spec, "table", "table", on_tendon=False)
    add_ram_through_load_cell(spec, floor, force_act, "force", ("table", "storey1"), 5.0e7, 3.0,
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


def vrths_design() -> mujoco.MjSpec:
    """vrths-benchmark's specimen at the benchmark's nominal values (LABS.md), built with MjSpec.

    The record of how ``vlab/assets/vrths-benchmark.xml`` was made: since the
    preset is a lab file of the displacement kind, the file is the specimen and
    vlab has no builder of it. A reaction wall, the actuator's cylinder, the
    specimen (one body on a slide joint with the spring ``k_e`` and dashpot
    ``c_e``, mass ``m_e``, the rod fixed to it), the oil column as an
    integrator actuator on the joint (``k_h = a2``), ``lvdt`` and ``load_cell``.
    """
    import math

    from vlab.loading.hydraulics import HydraulicActuatorSpec
    m_e, k_e = 29.13, 1190e3
    c_e = 2 * 0.0097 * math.sqrt(k_e * m_e)
    spec = mujoco.MjSpec()
    spec.modelname = "vrths-benchmark"
    box, cyl = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER
    S, OBJ = mujoco.mjtSensor, mujoco.mjtObj
    world = spec.worldbody
    world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.5, 1.0, 0.1],
                   rgba=[0.85, 0.85, 0.85, 1], contype=0, conaffinity=0)
    world.add_geom(name="reaction_wall", type=box, size=[0.05, 0.3, 0.35], pos=[-0.75, 0, 0.35],
                   rgba=[0.4, 0.4, 0.4, 1], contype=0, conaffinity=0)
    world.add_geom(name="specimen_support", type=box, size=[0.05, 0.3, 0.35], pos=[0.55, 0, 0.35],
                   rgba=[0.4, 0.4, 0.4, 1], contype=0, conaffinity=0)
    world.add_geom(name="cylinder", type=cyl, size=[0.06, 0, 0], fromto=[-0.7, 0, 0.3, -0.3, 0, 0.3],
                   rgba=[0.25, 0.35, 0.55, 1], contype=0, conaffinity=0)
    body = world.add_body(name="specimen", pos=[0.0, 0, 0.3])
    body.add_joint(name="specimen", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0],
                   stiffness=k_e, damping=c_e)
    body.add_geom(name="specimen_block", type=box, size=[0.08, 0.08, 0.08], mass=m_e,
                  rgba=[0.75, 0.55, 0.3, 1], contype=0, conaffinity=0)
    body.add_geom(name="rod", type=cyl, size=[0.015, 0, 0], fromto=[-0.4, 0, 0, -0.08, 0, 0],
                  mass=0.0, rgba=[0.7, 0.7, 0.75, 1], contype=0, conaffinity=0)
    body.add_geom(name="spring", type=cyl, size=[0.02, 0, 0], fromto=[0.08, 0, 0, 0.5, 0, 0],
                  mass=0.0, rgba=[0.2, 0.6, 0.3, 1], contype=0, conaffinity=0)
    spec.add_sensor(name="lvdt", type=S.mjSENS_JOINTPOS, objtype=OBJ.mjOBJ_JOINT,
                    objname="specimen")
    area = 8900.0 / 20.7e6                  # A = F_max/P_s; V_t = 4β_eA²/a2
    HydraulicActuatorSpec(piston_area_m2=area, oil_volume_m3=4.0 * 1.4e9 * area * area / 4.2297e6,
                          bulk_modulus_pa=1.4e9, supply_pressure_pa=20.7e6,
                          rated_flow_m3_s=0.5 * area, valve_time_constant_s=425.0 / 9.9976e4,
                          leakage_m3_s_pa=3.3 * area * area / 4.2297e6, stroke_m=0.05,
                          voltage_limit_v=3.8).add_to_spec(spec, "actuator", "specimen",
                                                          on_tendon=False)
    spec.add_sensor(name="load_cell", type=S.mjSENS_ACTUATORFRC, objtype=OBJ.mjOBJ_ACTUATOR,
                    objname="actuator")
    return spec


def ub_design() -> mujoco.MjSpec:
    """ub-3story's physical half at the preset's values (seed 000), built with MjSpec.

    The record of how ``vlab/assets/ub-3story.xml`` was made: since the preset
    is a lab file of the shake-table kind (partition ``unified``), the file is
    the specimen and vlab has no builder of it. Table platform (100 kg, slide
    joint, rollers' viscous friction), the specimen's floor on storey 2 (slide
    joint relative to the platform, 50 kg slab; the columns are the
    spring-dashpot actuator 'columns', 5e4 N/m and 350 N.s/m, whose force is the
    measured storey shear), the actuator's 2 kg ram on the 2e4 N/m series-spring
    joint on the floor, the two oil columns (table: A = 1.2e-3 m², V = 0.3 l;
    actuator: A = 1.5e-4 m², V = 0.05 l) and the sensors.
    """
    from vlab.loading.hydraulics import HydraulicActuatorSpec, add_ram_through_load_cell
    spec = mujoco.MjSpec()
    spec.modelname = "ub-3story"
    slide, box = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtGeom.mjGEOM_BOX
    S, OBJ = mujoco.mjtSensor, mujoco.mjtObj
    k, c = 5.0e4, 350.0
    world = spec.worldbody
    world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1], rgba=[0.85, 0.85, 0.85, 1],
                   contype=0, conaffinity=0)
    base = world.add_body(name="table", pos=[0, 0, 0.06])
    base.add_joint(name="table", type=slide, axis=[1, 0, 0], damping=100.0)
    base.add_geom(name="platform", type=box, size=[0.4, 0.3, 0.05], mass=100.0,
                  rgba=[0.3, 0.35, 0.45, 1], contype=0, conaffinity=0)
    base.add_site(name="table_acc")
    frame = world.add_body(name="reaction_frame", pos=[0.85, 0, 0.5])
    frame.add_geom(type=box, size=[0.05, 0.3, 0.5], rgba=[0.4, 0.4, 0.4, 1], contype=0,
                   conaffinity=0, mass=1.0)
    floor = base.add_body(name="floor2", pos=[0, 0, 0.55])
    floor.add_joint(name="storey2", type=slide, axis=[1, 0, 0])
    floor.add_geom(name="floor2_slab", type=box, size=[0.25, 0.25, 0.03], mass=50.0,
                   rgba=[0.75, 0.55, 0.3, 1], contype=0, conaffinity=0)
    for sx in (-0.22, 0.22):
        for sy in (-0.22, 0.22):
            floor.add_geom(type=box, size=[0.01, 0.01, 0.25], pos=[sx, sy, -0.27], mass=0.0,
                           rgba=[0.2, 0.2, 0.2, 1], contype=0, conaffinity=0)
    floor.add_site(name="floor2_acc")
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
    hyd = dict(bulk_modulus_pa=1.4e9, supply_pressure_pa=21.0e6, valve_time_constant_s=0.002)
    HydraulicActuatorSpec(piston_area_m2=1.2e-3, oil_volume_m3=3e-4, rated_flow_m3_s=1.0e-3,
                          leakage_m3_s_pa=2e-12, stroke_m=0.15, **hyd).add_to_spec(
        spec, "table", "table", on_tendon=False)
    act = HydraulicActuatorSpec(piston_area_m2=1.5e-4, oil_volume_m3=5.0e-5,
                                rated_flow_m3_s=1.5e-4, leakage_m3_s_pa=1e-12, stroke_m=0.15, **hyd)
    add_ram_through_load_cell(spec, floor, act, "actuator", ("table", "storey2"), 2.0e4, 2.0,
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


def asset_designs() -> dict:
    """``{file name: (design(), (dt_physics, integrator), comment lines)}`` of every asset."""
    from vlab.labs import berkeley_insulator as bi
    from vlab.labs.lehigh import LEHIGH_3STORY, LEHIGH_9STORY
    pb = ParamSet(bi.PARAMS)
    out = {
        "jhu-4story.xml": (jhu_design, (2e-4, "implicitfast"), [
            "jhu-4story (seed 001): storey 1 of a 4-storey shear building on a uniaxial",
            "shake table, with a force actuator on a reaction frame pushing on floor 1",
            "through a load cell. Storey: joint 'storey1' (stiffness N/m, damping N.s/m),",
            "slab 'floor1_slab' (mass kg). Table: joint 'table', platform mass; actuators",
            "'table' (joint) and 'force' (tendon 'force_piston' = table + storey + load cell).",
            "Physics step: the lab's 1 kHz loop with five substeps."]),
        "ub-3story.xml": (ub_design, (2e-4, "implicitfast"), [
            "ub-3story (seed 004): storey 2 of a 3-storey frame on a shake table, an actuator",
            "on a reaction frame at floor 2 through a load cell (or series spring). The",
            "columns are the spring-dashpot actuator 'columns' (biasprm = 0 -k -c), whose",
            "force is the measured storey shear; slab 'floor2_slab'."]),
        "vrths-benchmark.xml": (vrths_design, (1 / 4096 / 4, "implicitfast"), [
            "vrths-benchmark (seed 003): the benchmark's physical specimen — mass, spring",
            "and dashpot on joint 'specimen' — driven by the servo-hydraulic actuator",
            "'actuator' from a reaction wall; sensors 'lvdt' and 'load_cell'."]),
        "berkeley-insulator.xml": (lambda: bi.design_physical(pb),
                                   (bi.loop_steps(pb)[1], "implicitfast"), [
            "berkeley-insulator (seed 005): the porcelain post insulator on the 1.22 m",
            "shake table: platform on joint 'table' (roller damping, friction), its actuator",
            "'table', the load cell, flange and the insulator's chain of hinged segments."]),
        "berkeley-insulator-cst.xml": (lambda: bi.design_conventional(pb),
                                       lambda: (bi.rk4_physics_step(pb), "rk4"), [
            "berkeley-insulator, conventional-test rig: the same insulator on a physical",
            "single-degree-of-freedom support (joint 'support'), in the frame of an ideal",
            "table (the ground acceleration acts through the apparent gravity)."]),
    }
    for lab in (LEHIGH_3STORY, LEHIGH_9STORY):
        p = ParamSet(lab.PARAMS)
        out[f"{lab.case.id}.xml"] = (
            (lambda lab=lab, p=p: lab.design_physical(p)), (lab.loop_steps(p)[1], "euler"), [
                f"{lab.case.id} (seed 002): the Lehigh damped braced frame — three floors",
                "(joints 'floorN'), the frame's condensed stiffness and the DBF damping as",
                "fixed tendons along their eigenvectors, the bracings (joints 'braceN',",
                "tendons 'braceN_spring'), two MR dampers (stroke tendons 'damperN_stroke';",
                "their forces are applied by vlab's damper model) and three actuators",
                "'act1'..'act3' on the floors from the reaction wall."])
    return out

_NUMBER = re.compile(r"-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _exact_values(spec: mujoco.MjSpec, model: mujoco.MjModel) -> dict[str, float]:
    """``{6-digit text: exact value}`` of every number in the spec and its compiled model."""
    values: set[float] = set()
    for el in mjcf.element_map(spec).values():
        for v in mjcf._attributes(el).values():
            if isinstance(v, np.ndarray) and v.dtype.kind == "f":
                values.update(float(x) for x in v.ravel())
            elif isinstance(v, float):
                values.add(v)
    values.add(float(spec.option.timestep))
    for name in dir(model):
        arr = getattr(model, name, None)
        if isinstance(arr, np.ndarray) and arr.dtype.kind == "f" and arr.size < 100000:
            values.update(float(x) for x in arr.ravel())
    table: dict[str, float] = {}
    clash: set[str] = set()
    for v in values:
        if not np.isfinite(v):
            continue
        for text, exact in ((f"{v:g}", v), (f"{-v:g}", -v)):
            if text in table and table[text] != exact:
                clash.add(text)
            table[text] = exact
    for text in clash:
        del table[text]
    return table


def full_precision_xml(spec: mujoco.MjSpec) -> str:
    """``spec.to_xml()`` with every six-digit number replaced by its exact value."""
    model = spec.compile()
    xml = spec.to_xml()
    table = _exact_values(spec, model)

    def exact(match: re.Match) -> str:
        text = match.group(0)
        v = table.get(text)
        return text if v is None or float(text) == v else repr(v)

    def attrs(match: re.Match) -> str:
        if match.group(1).strip() == 'rgba="':  # colours are single precision: keep them short
            return match.group(0)
        return match.group(1) + _NUMBER.sub(exact, match.group(2)) + '"'

    return re.sub(r'(\s[a-z_]+=")([-0-9.eE+ ]+)"', attrs, xml)


def header(lines: list[str]) -> str:
    """An XML comment block (ValueError on a line that XML forbids in a comment: ``--``)."""
    for ln in lines:
        if "--" in ln:
            raise ValueError(f"'--' is not allowed in an XML comment: {ln!r}")
    body = "\n".join(f"  {ln}" if ln else "" for ln in lines)
    return f"<!--\n{body}\n-->\n"


def main() -> int:
    """Write (or ``--check``) every asset."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--check", action="store_true", help="compare instead of writing")
    args = ap.parse_args()
    bad = 0
    mjcf.ASSET_DIR.mkdir(exist_ok=True)
    for name, (design, option, comment) in asset_designs().items():
        spec = design()
        path = mjcf.asset_path(name)
        if callable(option):  # derived from the file's own model (the rig's RK4 step)
            if not path.exists():
                path.write_text(full_precision_xml(spec))
            option = option()
        mjcf.set_option(spec, *option)
        if args.check:
            same = models_equal(spec.compile(), mjcf.load_spec(path).compile())
            print(f"{name}: {'same as its design' if same else 'DIFFERS from its design'}")
            bad += not same
            continue
        xml = full_precision_xml(spec)
        first, rest = xml.split("\n", 1)
        path.write_text(first + "\n" + header(comment + [""] + _COMMON) + rest)
        print(f"wrote {path}")
    return 1 if bad else 0


def models_equal(a: mujoco.MjModel, b: mujoco.MjModel, rtol: float = 1e-12,
                 atol: float = 1e-15) -> bool:
    """Whether two compiled models have the same numbers (every float and int array)."""
    for name in dir(a):
        x = getattr(a, name, None)
        if not isinstance(x, np.ndarray) or name.startswith("name") or name in ("names", "text_data"):
            continue
        y = getattr(b, name)
        if x.shape != y.shape:
            return False
        if x.dtype.kind == "f":
            if not np.allclose(x, y, rtol=rtol, atol=atol, equal_nan=True):
                return False
        elif x.dtype.kind in "iu" and not np.array_equal(x, y):
            return False
    return True


if __name__ == "__main__":
    sys.exit(main())
