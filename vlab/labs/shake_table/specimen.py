"""The physical half of a shake-table lab: the MJCF file, checked, and what is read from it.

The file holds the table (a body on the slide joint ``[table] joint`` with
its oil column, the actuator ``table``), the specimen's storeys on chained
slide joints (``[specimen] joints``, each relative to the floor below, the
first relative to the table), the sensors and, for ``partition.type =
"force"``, the force actuator at the top floor. Everything the reference
simulation needs is read from the same file: the storeys' joint-space mass,
stiffness and damping (:func:`vlab.linearisation.linearise` over the storey
joints with the table held still, in floor displacements relative to the
table), the mass rigidly fixed on the table (platform, base plate) and the
oil columns' stiffness ``k_h``.

The ideal loading system runs the same file with the table welded to the
ground (its joint, the actuators and what refers to them removed): the table
motion is then imposed as an apparent gravity ``−a_table`` along x, so every
body, load cell and accelerometer of the specimen sees the table's
acceleration exactly (:mod:`.loading`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from vlab import mjcf
from vlab.errors import InputError
from vlab.linearisation import chain_transform, linearise
from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab.loading.sensors import Sensor
from vlab.params import ParamSet

from .schema import ShakeTableConfig

__all__ = ["G", "build_physical", "check_specimen", "linear_specimen", "rigid_masses",
           "actuator_specs", "sensors", "integrator_name", "oil_stiffness"]

G = 9.80665
_OBJ = mujoco.mjtObj
_INTEGRATOR_NAMES = {mujoco.mjtIntegrator.mjINT_EULER: "euler",
                     mujoco.mjtIntegrator.mjINT_IMPLICITFAST: "implicitfast",
                     mujoco.mjtIntegrator.mjINT_RK4: "rk4"}


def _src(cfg: ShakeTableConfig) -> str:
    return f"specimen file {str(cfg.specimen_path)!r}"


def integrator_name(cfg: ShakeTableConfig, spec: mujoco.MjSpec) -> str:
    """The file's ``<option integrator>`` as :class:`vlab.specimen.Specimen` names it.

    Parameters
    ----------
    cfg : ShakeTableConfig
    spec : mujoco.MjSpec
    """
    name = _INTEGRATOR_NAMES.get(spec.option.integrator)
    if name is None:
        raise InputError(f"{_src(cfg)}: <option integrator> {spec.option.integrator} is not "
                         f"supported; use Euler, implicitfast or RK4")
    return name


def build_physical(cfg: ShakeTableConfig, p: ParamSet, ideal: bool = False) -> mujoco.MjSpec:
    """The specimen file (its step and rollers as the parameters say, :mod:`.rig`); ideal: the table welded.

    Parameters
    ----------
    cfg : ShakeTableConfig
    p : ParamSet
    ideal : bool
        Remove the table joint, every actuator and the sensors and tendons that
        refer to them: the specimen in the table's frame; with ``[[channel]]
        ram_joint``, also that joint's body (the ram on its load cell) and
        what refers to it (the ideal actuator applies its force on the floor).
    """
    from .rig import apply_rollers, physics_step
    spec = mjcf.load_spec(mjcf.specimen_file(p, ""))
    spec.option.timestep = physics_step(p, spec.option.timestep)
    apply_rollers(cfg, p, spec)
    if not ideal:
        return spec
    model = spec.compile()
    table_j = cfg.table["joint"]
    ram_j = cfg.channel["ram_joint"] if cfg.channel else ""
    gone = {table_j} | {model.actuator(i).name for i in range(model.nu)}
    removed = [model.joint(table_j).id]
    if ram_j:
        ram_body = int(model.jnt_bodyid[model.joint(ram_j).id])
        for j in range(model.njnt):
            b = int(model.jnt_bodyid[j])
            while b > 0 and b != ram_body:
                b = int(model.body_parentid[b])
            if b == ram_body:
                gone.add(model.joint(j).name)
                removed.append(j)
    for t in range(model.ntendon):
        adr, num = model.tendon_adr[t], model.tendon_num[t]
        if any(int(model.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_JOINT)
               and int(model.wrap_objid[w]) in removed for w in range(adr, adr + num)):
            gone.add(model.tendon(t).name)
    for s in list(spec.sensors):
        if s.objname in gone:
            spec.delete(s)
    for a in list(spec.actuators):
        spec.delete(a)
    for t in list(spec.tendons):
        if t.name in gone:
            spec.delete(t)
    if ram_j:
        spec.delete(spec.body(model.body(ram_body).name))
    spec.delete(spec.joint(table_j))
    return spec


def _oil_column(cfg: ShakeTableConfig, model: mujoco.MjModel, name: str, what: str) -> int:
    a = mujoco.mj_name2id(model, _OBJ.mjOBJ_ACTUATOR, name)
    if a < 0:
        raise InputError(f"{_src(cfg)}: no actuator named {name!r} ({what})")
    if (int(model.actuator_dyntype[a]) != int(mujoco.mjtDyn.mjDYN_INTEGRATOR)
            or not model.actuator_gainprm[a, 0] > 0
            or model.actuator_biasprm[a, 1] != -model.actuator_gainprm[a, 0]):
        raise InputError(f"{_src(cfg)}: actuator {name!r} is not an oil column; expected "
                         f"dyntype=\"integrator\" gainprm=\"k_h\" biastype=\"affine\" "
                         f"biasprm=\"0 -k_h\" with k_h > 0 (N/m)")
    return a


def _sensor(cfg: ShakeTableConfig, model: mujoco.MjModel, name: str, kinds: tuple, what: str) -> None:
    s = mujoco.mj_name2id(model, _OBJ.mjOBJ_SENSOR, name)
    if s < 0:
        raise InputError(f"{_src(cfg)}: no sensor named {name!r} ({what})")
    if int(model.sensor_type[s]) not in [int(k) for k in kinds]:
        raise InputError(f"{_src(cfg)}: sensor {name!r} is a {mujoco.mjtSensor(model.sensor_type[s]).name}; "
                         f"{what} must be one of {', '.join(k.name for k in kinds)}")


def check_specimen(cfg: ShakeTableConfig, p: ParamSet) -> None:
    """Raise InputError unless the file has what the lab file names, in a usable shape.

    The table joint (slide) with its oil column ``table``; the storey joints
    (slide, chained on the table, bottom up); the sensors; the force
    actuator (an oil column pushing the top floor: moment arm 1 on the table
    joint and on every storey joint, i.e. the top floor's absolute position).

    Parameters
    ----------
    cfg : ShakeTableConfig
    p : ParamSet
    """
    model = build_physical(cfg, p).compile()
    src, slide = _src(cfg), int(mujoco.mjtJoint.mjJNT_SLIDE)
    S = mujoco.mjtSensor
    joints = (cfg.table["joint"],) + cfg.joints
    bodies = []
    for i, name in enumerate(joints):
        j = mujoco.mj_name2id(model, _OBJ.mjOBJ_JOINT, name)
        where = "[table] joint" if i == 0 else "[specimen] joints"
        if j < 0 or int(model.jnt_type[j]) != slide:
            raise InputError(f"{src}: no slide joint named {name!r} ({where})")
        if abs(model.jnt_axis[j][0]) < 1 - 1e-9:
            raise InputError(f"{src}: joint {name!r} slides along {list(model.jnt_axis[j])}; the "
                             f"table and the storeys must slide along x (axis=\"1 0 0\")")
        b = int(model.jnt_bodyid[j])
        if bodies:
            up, ok = b, False
            while up > 0:
                up = int(model.body_parentid[up])
                if up == bodies[-1]:
                    ok = True
                    break
            if not ok:
                raise InputError(f"{src}: joint {name!r} is not on a body above "
                                 f"{joints[i - 1]!r}'s; [specimen] joints must be chained, bottom "
                                 f"up, on the table")
        bodies.append(b)
    a = _oil_column(cfg, model, "table", "the table's oil column")
    if int(model.actuator_trnid[a, 0]) != model.joint(cfg.table["joint"]).id:
        raise InputError(f"{src}: actuator 'table' does not act on joint {cfg.table['joint']!r}")
    _sensor(cfg, model, cfg.table["lvdt"], (S.mjSENS_JOINTPOS,), "[table] lvdt")
    _sensor(cfg, model, cfg.table["accelerometer"], (S.mjSENS_ACCELEROMETER,),
            "[table] accelerometer")
    _sensor(cfg, model, cfg.table["dp"], (S.mjSENS_ACTUATORFRC,), "[table] dp")
    for name in cfg.accelerometers:
        _sensor(cfg, model, name, (S.mjSENS_ACCELEROMETER,), "[specimen] accelerometers")
    for name, joint in zip(cfg.lvdts, cfg.joints):
        _sensor(cfg, model, name, (S.mjSENS_JOINTPOS,), "[specimen] lvdts")
        if int(model.sensor_objid[model.sensor(name).id]) != model.joint(joint).id:
            raise InputError(f"{src}: sensor {name!r} ([specimen] lvdts) does not measure joint "
                             f"{joint!r}; give one jointpos per storey joint, in their order")
    if cfg.daq:
        have = [s.name for s in sensors(cfg, p, False, ordered=False)]
        if sorted(cfg.daq) != sorted(have):
            raise InputError(f"lab file {str(cfg.path)!r}: [specimen] daq = {list(cfg.daq)!r}: "
                             f"expected each of the lab's DAQ channels once: {', '.join(have)}")
    if cfg.partition == "table" and cfg.substructure is not None:
        _sensor(cfg, model, cfg.load_cell, (S.mjSENS_FORCE,), "[specimen] load_cell, the base "
                "force fed back to the computed support")
    ch = cfg.channel
    if ch is None:
        return
    a = _oil_column(cfg, model, ch["actuator"], "[[channel]] actuator")
    trn = ch["tendon"] or ch["joint"]
    if trn:
        kind = _OBJ.mjOBJ_TENDON if ch["tendon"] else _OBJ.mjOBJ_JOINT
        if int(model.actuator_trnid[a, 0]) != mujoco.mj_name2id(model, kind, trn):
            raise InputError(f"{src}: actuator {ch['actuator']!r} does not act on "
                             f"{'tendon' if ch['tendon'] else 'joint'} {trn!r}")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rest = float(data.actuator_length[a])
    moment = np.zeros(model.nv)
    for name in joints:     # the moment arm on each chain joint: d(length)/dq, by a 1 mm step
        jid = model.joint(name).id
        mujoco.mj_resetData(model, data)
        data.qpos[model.jnt_qposadr[jid]] = 1e-3
        mujoco.mj_forward(model, data)
        moment[model.jnt_dofadr[jid]] = (data.actuator_length[a] - rest) / 1e-3
    want = np.zeros(model.nv)
    for name in joints:
        want[model.jnt_dofadr[model.joint(name).id]] = 1.0
    if not np.allclose(moment, want, atol=1e-9):
        raise InputError(f"{src}: actuator {ch['actuator']!r} must push the top floor: a fixed "
                         f"tendon over joints {', '.join(joints)} with coef 1 each (the floor's "
                         f"position relative to the reaction frame)")
    _sensor(cfg, model, ch["load_cell"], (S.mjSENS_ACTUATORFRC, S.mjSENS_FORCE, S.mjSENS_JOINTPOS,
                                          S.mjSENS_TENDONPOS), "[[channel]] load_cell")
    if ch["velocity"]:
        _sensor(cfg, model, ch["velocity"], (S.mjSENS_ACTUATORVEL, S.mjSENS_TENDONVEL,
                                             S.mjSENS_JOINTVEL), "[[channel]] velocity")
    elif p[f"{ch['actuator']}.controller"] != "loop-shaping":
        raise InputError(f"lab file {str(cfg.path)!r}: [[channel]] velocity = '': the "
                         f"effective-force loop needs the piston velocity sensor; name it, or "
                         f"set controller = \"loop-shaping\"")
    if ch["ram_joint"]:
        j = mujoco.mj_name2id(model, _OBJ.mjOBJ_JOINT, ch["ram_joint"])
        if j < 0 or ch["ram_joint"] in joints:
            raise InputError(f"{src}: no joint named {ch['ram_joint']!r} ([[channel]] ram_joint: "
                             f"the load-cell joint carrying the ram, not a storey's)")
    if cfg.partition == "unified":
        from .unified import check_specimen as check_unified
        check_unified(cfg, model)


def linear_specimen(cfg: ShakeTableConfig, p: ParamSet) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The storeys' M (kg), C (N·s/m), K (N/m) in floor displacements relative to the table.

    From the file with the table welded (:func:`build_physical` ``ideal``):
    joint-space mass, joint springs and dampers (:func:`vlab.linearisation.linearise`)
    over the storey joints, mapped to floor displacements by the chain transform.

    Parameters
    ----------
    cfg : ShakeTableConfig
    p : ParamSet
    """
    model = build_physical(cfg, p, ideal=True).compile()
    return linearise(model, list(cfg.joints), chain_transform(len(cfg.joints)))


def rigid_masses(cfg: ShakeTableConfig, p: ParamSet) -> tuple[float, float]:
    """Masses that move with the table, kg: everything rigid on it, and under the load cell.

    ``(on_table, base)``: the table body's subtree less the storeys' (platform,
    base plate, fittings), and the part of it above the load cell (the base
    plate, whose inertia the load cell measures with the storeys').

    Parameters
    ----------
    cfg : ShakeTableConfig
    p : ParamSet
    """
    model = build_physical(cfg, p).compile()
    storeys = model.body_subtreemass[model.jnt_bodyid[model.joint(cfg.joints[0]).id]]
    table = model.body_subtreemass[model.jnt_bodyid[model.joint(cfg.table["joint"]).id]]
    base = 0.0
    s = mujoco.mj_name2id(model, _OBJ.mjOBJ_SENSOR, cfg.load_cell)
    if s >= 0 and int(model.sensor_type[s]) == int(mujoco.mjtSensor.mjSENS_FORCE):
        base = model.body_subtreemass[model.site_bodyid[model.sensor_objid[s]]] - storeys
    return float(table - storeys), float(base)


def oil_stiffness(cfg: ShakeTableConfig, p: ParamSet, actuator: str) -> float:
    """The file's oil-column stiffness ``k_h`` (gainprm) of an actuator, N/m.

    Parameters
    ----------
    cfg : ShakeTableConfig
    p : ParamSet
    actuator : str
    """
    model = build_physical(cfg, p).compile()
    return float(model.actuator_gainprm[model.actuator(actuator).id, 0])


def actuator_specs(cfg: ShakeTableConfig, p: ParamSet) -> tuple[HydraulicActuatorSpec, ...]:
    """The table's (and the force channel's) hydraulics; chamber volumes from the file's ``k_h``.

    Parameters
    ----------
    cfg : ShakeTableConfig
    p : ParamSet
    """
    beta = p["hydraulics.bulk_modulus"]
    out = []
    for name, prefix in (("table", "table"),) + (((cfg.channel["actuator"],) * 2,)
                                                 if cfg.channel else ()):
        area = p[f"{prefix}.piston_area"]
        k_h = oil_stiffness(cfg, p, name)
        out.append(HydraulicActuatorSpec(
            piston_area_m2=area, oil_volume_m3=4 * beta * area ** 2 / k_h, bulk_modulus_pa=beta,
            supply_pressure_pa=p["hydraulics.supply_pressure"],
            rated_flow_m3_s=p[f"{prefix}.rated_flow"],
            valve_time_constant_s=p["hydraulics.valve_time_constant"],
            leakage_m3_s_pa=p[f"{prefix}.leakage"], stroke_m=p[f"{prefix}.stroke"]))
    return tuple(out)


def sensors(cfg: ShakeTableConfig, p: ParamSet, ideal: bool, ordered: bool = True) -> list[Sensor]:
    """The DAQ channels, in one :class:`~vlab.loading.sensors.SensorArray`.

    ``table.acc``, ``floorI.acc`` (one per physical floor), ``floorI.lvdt``
    (with ``[specimen] lvdts``), ``specimen.load_cell`` (table partition with a
    substructure); realistic also ``table.lvdt``, ``table.dp_force`` and the
    force channel's ``CH.load_cell``, ``CH.velocity`` (unless ``velocity = ""``).
    The unified partition's: :func:`.unified.sensors`.
    Noise RMS and A/D steps from ``sensors.*`` over each channel's range
    (stroke — the table's for every LVDT —, ``sensors.acc_range_g``, force
    capacity or ``load_cell_range``, rated velocity). In the order of
    ``[specimen] daq`` when given (``ordered``), of the ones the model has.

    Parameters
    ----------
    cfg : ShakeTableConfig
    p : ParamSet
    ideal : bool
        Only what the welded-table model has.
    """
    if cfg.partition == "unified":
        from .unified import sensors as unified_sensors
        return unified_sensors(cfg, p, ideal)
    q = 2.0 ** -(p["sensors.adc_bits"] - 1)
    specs = actuator_specs(cfg, p)
    acc_r, an = p["sensors.acc_range_g"] * G, p["sensors.acc_noise"]
    fn = p["sensors.force_noise"]
    t = cfg.table
    out = [Sensor("table.acc", t["accelerometer"], 0, 1.0, "m/s²", an, acc_r * q)]
    out += [Sensor(f"floor{i + 1}.acc", name, 0, 1.0, "m/s²", an, acc_r * q)
            for i, name in enumerate(cfg.accelerometers)]
    out += [Sensor(f"floor{i + 1}.lvdt", name, 0, 1.0, "m", p["sensors.lvdt_noise"],
                   specs[0].stroke_m * q) for i, name in enumerate(cfg.lvdts)]
    if cfg.partition == "table" and cfg.substructure is not None:
        out.append(Sensor("specimen.load_cell", cfg.load_cell, 0, 1.0, "N", fn,
                          specs[0].force_capacity_n * q))
    if not ideal:
        out += _rig_sensors(cfg, p, specs, q)
    if ordered and cfg.daq:
        rank = {name: i for i, name in enumerate(cfg.daq)}
        out.sort(key=lambda s: rank.get(s.name, len(rank)))
    return out


def _rig_sensors(cfg: ShakeTableConfig, p: ParamSet, specs, q: float) -> list[Sensor]:
    fn, t, out = p["sensors.force_noise"], cfg.table, []
    out += [Sensor("table.lvdt", t["lvdt"], 0, 1.0, "m", p["sensors.lvdt_noise"],
                   specs[0].stroke_m * q),
            Sensor("table.dp_force", t["dp"], 0, 1.0, "N", 10 * fn, specs[0].force_capacity_n * q)]
    if cfg.channel:
        ch, spec = cfg.channel, specs[1]
        name = ch["actuator"]
        out.append(Sensor(f"{name}.load_cell", ch["load_cell"], 0, ch["load_cell_scale"], "N", fn,
                          (ch["load_cell_range"] or spec.force_capacity_n) * q))
        if ch["velocity"]:
            out.append(Sensor(f"{name}.velocity", ch["velocity"], 0, 1.0, "m/s",
                              p["sensors.velocity_noise"], spec.velocity_capacity_m_s * q))
    return out


def highest_mode_rad_s(cfg: ShakeTableConfig, p: ParamSet) -> float:
    """Highest natural frequency of the storeys on a fixed table, rad/s (for the ideal's step).

    Parameters
    ----------
    cfg : ShakeTableConfig
    p : ParamSet
    """
    from scipy import linalg
    M, _C, K = linear_specimen(cfg, p)
    return float(math.sqrt(max(linalg.eigvalsh(K, M).max(), 0.0)))
