"""``partition.type = "unified"`` of the shake-table kind (ub-3story's family, seed 000).

One storey of a shear building is built on the table with a force actuator at
its floor; the storeys below it (the base) and above it (the top) are computed
(:class:`~vlab.hybrid.unified.UnifiedPartition`). Mass splitting ``α_m`` (the
share of the floor mass that is virtual, its inertia applied by the actuator)
and load splitting ``α_l`` (the table's share of the base-acceleration load),
``α_p`` (the table's share of the top force, as an equivalent base
acceleration) decide who applies what; ``α_l = 1, α_p = 0`` is the dynamic
substructure test, ``α_l = α_p = 0`` an effective-force test with the table at
rest.

What the lab file says (``docs/LAB_GUIDE.md``, Route 3):

* ``[specimen] joints`` — exactly one slide joint, the built storey (on the
  table); ``accelerometers`` — its floor's; ``drift`` — the storey drift's
  sensor (``jointpos`` of the joint); ``shear`` — the storey shear's sensor
  (the restoring force ``k x + c ẋ`` of the columns; ``shear_scale`` N per
  unit: ``−1`` for the ``actuatorfrc`` of a spring-dashpot ``columns``
  actuator, whose force is ``−(k x + c ẋ)``);
* ``[[channel]]`` — the actuator at the floor, on a tendon over the table and
  storey joints (and the joint of its series spring or load cell):
  ``load_cell`` (``load_cell_scale``: for a series spring, the jointpos of its
  joint times its stiffness), ``velocity``, ``lvdt`` (the piston's position),
  ``dp`` (its oil-column force), ``control`` = ``series-spring`` (displacement
  control through the series spring), ``effective-force`` or ``force``;
* ``[substructure]`` — the computed storeys bottom up (masses, stiffnesses,
  dampings), of which ``[partition] base_storeys`` stand below the specimen;
* ``[partition]`` — ``alpha_m``, ``alpha_l``, ``alpha_p``, ``base_storeys``
  and the formulation's options (``virtual_inertia``, ``top_coupling``,
  ``force_extrapolation``, ``history_window``, ``top_model``,
  ``top_reduced_dofs``), all ``partition.*`` parameters but ``base_storeys``.

The MJCF's floor is the **built** mass ``m^p``; the whole structure's floor is
``m^p/(1 − α_m)``. The storey's ``k`` and ``c`` are the file's: its joint's
springs and dampers (:func:`vlab.linearisation.linearise`) plus any
spring-dashpot actuator on the joint (``gainprm 0``, ``biastype affine``,
``biasprm 0 −k −c``). The whole structure (the reference) is the shear
building of base, that storey and top.

The loading systems are :mod:`vlab.loading.table_actuator` (ub-3story's):
realistic — the table under its controller on the partition's displacement
reference, the actuator under its inner loop; ideal — the storey alone in the
table's frame (:func:`ideal_spec`), the table's acceleration and the force
imposed exactly; pure-delay (``table.model = CHANNEL.model = pure-delay``) —
the same, ``table.delay_ms`` and ``CHANNEL.delay_ms`` late.
"""

from __future__ import annotations

import numpy as np
import mujoco

from vlab.controllers.base import Compensator, PlantModel
from vlab.controllers.effective_force import EffectiveForceControl
from vlab.controllers.series_spring import SeriesSpringForceControl
from vlab.errors import InputError
from vlab.hybrid.integrators import make_integrator
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure
from vlab.hybrid.unified import (LoadSplit, ThreeWayPartition, UnifiedPartition,
                                 partition_shear_building, reduce_top)
from vlab.linearisation import linearise
from vlab.loading.sensors import Sensor
from vlab.loading.table import displacement_reference
from vlab.loading.table_actuator import (IdealTableActuatorLoading, PureDelayLoading,
                                         TableActuatorLoading, TableFeedforward)
from vlab.loading.tvc import TableController
from vlab.params import Param, ParamSet
from vlab.specimen import Specimen

__all__ = ["PARTITION_KEYS", "SPECIMEN_KEYS", "CHANNEL_NAMES", "CHANNEL_SETTINGS", "read_config",
           "params", "check_specimen", "ideal_spec", "storey", "three_way", "whole_structure",
           "sensors", "inner_controller", "actuator_plant", "assemble", "add_outputs"]

#: ``[partition]`` keys of the unified partition (each the parameter ``partition.KEY`` but
#: ``base_storeys``)
PARTITION_KEYS = ("alpha_m", "alpha_l", "alpha_p", "base_storeys", "virtual_inertia",
                  "top_coupling", "force_extrapolation", "history_window", "top_model",
                  "top_reduced_dofs")
#: ``[specimen]`` keys of the unified partition, with their defaults
SPECIMEN_KEYS = {"drift": "", "shear": "", "shear_scale": 1.0}
#: ``[[channel]]`` MJCF names of the unified partition, their defaults from the actuator's name
CHANNEL_NAMES = {"lvdt": "{}_lvdt", "dp": "{}_dp"}
#: numeric settings of the unified partition's actuator: ``[[channel]] KEY`` → ``CHANNEL.KEY``
CHANNEL_SETTINGS = ("control", "displacement_bandwidth_hz", "velocity_feedforward", "dp_gain",
                    "dp_highpass_hz")


def read_config(path, spec_t: dict, part: dict, channel_t: dict, channel: dict, joints: tuple,
                sub_t: dict, sub, values: dict) -> dict:
    """Check what a ``type = "unified"`` file adds; fill ``values``; return the partition's names.

    Parameters
    ----------
    path : Path
        The lab file.
    spec_t, part, channel_t : dict
        The ``[specimen]``, ``[partition]`` and ``[[channel]]`` tables.
    channel : dict or None
        The channel's names as read so far (completed here).
    joints : tuple of str
    sub_t : dict
        The ``[substructure]`` table.
    sub : LinearStructure or None
    values : dict
        ``{parameter key: (table, key, raw)}`` (completed here).

    Returns
    -------
    dict
        ``drift``, ``shear``, ``shear_scale``, ``base_storeys``.
    """
    from vlab.labfile import _fail, _string
    fail = lambda what: _fail(path, what)  # noqa: E731
    if len(joints) != 1:
        raise fail(f"[specimen] joints = {list(joints)!r}: partition type 'unified' builds one "
                   f"storey (one slide joint on the table)")
    if channel is None:
        raise fail("[[channel]] is missing: partition type 'unified' needs the actuator at the "
                   "specimen's floor")
    if sub is None or "masses" not in sub_t:
        raise fail("[substructure]: partition type 'unified' computes the storeys below and above "
                   "the specimen (masses, stiffnesses, dampings of a shear building, bottom up)")
    out = {}
    for key in ("drift", "shear"):
        if key not in spec_t:
            raise fail(f"[specimen] {key} is missing: partition type 'unified' measures the "
                       f"storey's {'drift (a jointpos sensor)' if key == 'drift' else 'shear'}")
        out[key] = _string(path, "specimen", key, spec_t[key])
    scale = spec_t.get("shear_scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or scale == 0:
        raise fail(f"[specimen] shear_scale = {scale!r}: expected a non-zero number (N per unit "
                   f"of the MJCF sensor; -1 for the actuatorfrc of a spring-dashpot actuator)")
    out["shear_scale"] = float(scale)
    n = sub.n_dof
    nb = part.get("base_storeys", 0)
    if isinstance(nb, bool) or not isinstance(nb, int) or not 0 <= nb < n:
        raise fail(f"[partition] base_storeys = {nb!r}: expected a whole number 0..{n - 1} (of "
                   f"the {n} [substructure] storeys, those below the specimen; one at least "
                   f"above it)")
    out["base_storeys"] = nb
    name = channel["actuator"]
    for k, v in CHANNEL_NAMES.items():
        channel[k] = _string(path, "[channel]", k, channel_t.get(k, v.format(name)))
    for key in CHANNEL_SETTINGS:
        if key in channel_t:
            values[f"{name}.{key}"] = ("[channel]", key, channel_t[key])
    for key in PARTITION_KEYS:
        if key in part and key != "base_storeys":
            values[f"partition.{key}"] = ("partition", key, part[key])
    return out


def reject_keys(fail, spec_t: dict, part: dict, channel_t: dict) -> None:
    """Raise for keys of the unified partition in a file of another partition type."""
    for table, t, keys in (("specimen", spec_t, SPECIMEN_KEYS), ("partition", part, PARTITION_KEYS),
                           ("[channel]", channel_t,
                            tuple(CHANNEL_NAMES) + CHANNEL_SETTINGS)):
        for key in keys:
            if key in t:
                raise fail(f"[{table.strip('[]')}] {key}: only for partition type 'unified'")


def params(channel: str) -> tuple[Param, ...]:
    """The unified partition's parameters and its actuator's inner loop (``CHANNEL.*``).

    Parameters
    ----------
    channel : str
        The actuator's name.
    """
    c = channel
    return (
        Param("partition.alpha_m", 0.0, "-", "mass splitting: virtual share of the storey's floor "
              "mass (the specimen file's floor is the built 1 − alpha_m), its inertia applied by "
              "the actuator", minimum=0.0, maximum=0.95),
        Param("partition.alpha_l", 1.0, "-", "load splitting: share of the base-acceleration load "
              "applied by the table (the rest by the actuator)", minimum=0.0, maximum=1.0),
        Param("partition.alpha_p", 0.0, "-", "load splitting: share of the top force applied by "
              "the table as an equivalent base acceleration (the rest by the actuator)",
              minimum=0.0, maximum=1.0),
        Param("partition.force_extrapolation", 2, "-", "order of the extrapolation of the "
              "measured shear and drift to the end of the step", minimum=0, maximum=2),
        Param("partition.history_window", 6, "-", "samples of the least-squares fit that "
              "extrapolates the measured shear and drift (order + 1: Lagrange)", minimum=1,
              maximum=16),
        Param("partition.virtual_inertia", "equilibrium", "-", "estimate of the floor "
              "acceleration of the virtual mass", choices=("equilibrium", "measured")),
        Param("partition.top_coupling", "displacement", "-", "the top substructure is driven by "
              "the specimen floor's displacement and velocity (the seed's) or by its "
              "acceleration", choices=("displacement", "acceleration")),
        Param("partition.top_model", "full", "-", "model of the top substructure integrated in "
              "the loop: full, Guyan-condensed onto master floors, or its first modes "
              "(vlab.hybrid.unified.reduce_top)", choices=("full", "guyan", "modal")),
        Param("partition.top_reduced_dofs", 2, "-", "retained DOFs of a guyan (master floors, "
              "the interface floor always one) or modal (modes) top model", minimum=1,
              maximum=200),
        Param("sensors.lvdt_range_m", 0.0, "m", "range (±) of the LVDTs (table, storey drift, "
              "piston) for the A/D quantisation (0: each actuator's stroke)", minimum=0.0),
        Param("sensors.force_range_n", 0.0, "N", "range (±) of the storey shear and the load "
              "cell for the A/D quantisation (0: the actuator's force capacity)", minimum=0.0),
        Param("table.valve_lead", True, "-", "feed the table reference's acceleration forward "
              "too (times the spool time constant)"),
        Param(f"{c}.control", "series-spring", "-", "the actuator's inner loop: displacement "
              "control through the series spring, or a force loop on the load cell with (or "
              "without) the natural-velocity-feedback compensation",
              choices=("series-spring", "effective-force", "force")),
        Param(f"{c}.displacement_bandwidth_hz", 15.0, "Hz", "piston loop bandwidth "
              "(series-spring)", minimum=0.1),
        Param(f"{c}.velocity_feedforward", 1.0, "-", "total velocity feed-forward of the piston "
              "loop, the P term's one-step lead included (series-spring)", minimum=0.0,
              maximum=1.5),
        Param(f"{c}.dp_gain", 0.0, "V/N", "differential-pressure feedback of the piston loop "
              "(series-spring)", minimum=0.0),
        Param(f"{c}.dp_highpass_hz", 30.0, "Hz", "high-pass on the actuator's "
              "differential-pressure feedback (series-spring)", minimum=0.0),
    )


def _src(cfg) -> str:
    return f"specimen file {str(cfg.specimen_path)!r}"


def check_specimen(cfg, model: mujoco.MjModel) -> None:
    """Raise InputError unless the file has the unified partition's sensors.

    Parameters
    ----------
    cfg : ShakeTableConfig
    model : mujoco.MjModel
        The compiled specimen file.
    """
    S = mujoco.mjtSensor
    u, ch = cfg.unified, cfg.channel
    for name, kinds, what in ((u["drift"], (S.mjSENS_JOINTPOS,), "[specimen] drift"),
                              (u["shear"], (S.mjSENS_ACTUATORFRC, S.mjSENS_JOINTACTFRC,
                                            S.mjSENS_FORCE), "[specimen] shear"),
                              (ch["lvdt"], (S.mjSENS_TENDONPOS, S.mjSENS_ACTUATORPOS,
                                            S.mjSENS_JOINTPOS), "[[channel]] lvdt"),
                              (ch["dp"], (S.mjSENS_ACTUATORFRC,), "[[channel]] dp")):
        s = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
        if s < 0:
            raise InputError(f"{_src(cfg)}: no sensor named {name!r} ({what})")
        if int(model.sensor_type[s]) not in [int(k) for k in kinds]:
            raise InputError(f"{_src(cfg)}: sensor {name!r} is a "
                             f"{mujoco.mjtSensor(model.sensor_type[s]).name}; {what} must be one "
                             f"of {', '.join(k.name for k in kinds)}")


def ideal_spec(lab, p: ParamSet) -> mujoco.MjSpec:
    """The storey alone in the table's frame: what the ideal loading system runs.

    The file without the table's joint, the table's and the channel's
    actuators, the tendons over the table's joint, the bodies on the other
    joints of the channel's tendon (its series spring or load cell, the ram)
    and the sensors of what is gone. What stays: the storey's joint (DOF 0),
    its columns (springs, dashpots, spring-dashpot actuators) and sensors.

    Parameters
    ----------
    lab : ShakeTableLab
        Its physical model (:meth:`~vlab.labs.shake_table.ShakeTableLab.build_physical`:
        the file, or a seed analysis's edit of it).
    p : ParamSet
    """
    cfg = lab.cfg
    spec = lab.build_physical(p)
    model = spec.compile()
    table_j, ch = cfg.table["joint"], cfg.channel["actuator"]
    keep = {table_j} | set(cfg.joints)
    jt = model.joint(table_j).id
    gone = {table_j, "table", ch}
    ram_bodies = []
    for t in range(model.ntendon):
        adr, num = model.tendon_adr[t], model.tendon_num[t]
        wraps = [int(model.wrap_objid[w]) for w in range(adr, adr + num)
                 if int(model.wrap_type[w]) == int(mujoco.mjtWrap.mjWRAP_JOINT)]
        if jt in wraps:
            gone.add(model.tendon(t).name)
            for j in wraps:
                name = model.joint(j).name
                if name not in keep:
                    gone.add(name)
                    ram_bodies.append(model.body(int(model.jnt_bodyid[j])).name)
    for b in ram_bodies:
        bid = model.body(b).id
        for s in range(model.nsite):
            if int(model.site_bodyid[s]) == bid:
                gone.add(model.site(s).name)
        for j in range(model.njnt):
            if int(model.jnt_bodyid[j]) == bid:
                gone.add(model.joint(j).name)
    for s in list(spec.sensors):
        if s.objname in gone:
            spec.delete(s)
    for a in list(spec.actuators):
        if a.name in gone:
            spec.delete(a)
    for t in list(spec.tendons):
        if t.name in gone:
            spec.delete(t)
    for b in ram_bodies:
        spec.delete(spec.body(b))
    spec.delete(spec.joint(table_j))
    return spec


def storey(lab, p: ParamSet) -> tuple[float, float, float]:
    """The built storey's floor mass ``m^p`` (kg), dashpot ``c`` (N·s/m) and spring ``k`` (N/m).

    From :func:`ideal_spec`: the joint-space mass and passive springs and
    dampers (:func:`vlab.linearisation.linearise`), plus the spring-dashpot
    actuators on the joint (``gainprm 0``, ``biastype affine``: ``k = −biasprm[1]``,
    ``c = −biasprm[2]``).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    cfg = lab.cfg
    model = ideal_spec(lab, p).compile()
    M, C, K = linearise(model, list(cfg.joints))
    m, c, k = float(M[0, 0]), float(C[0, 0]), float(K[0, 0])
    j = model.joint(cfg.joints[0]).id
    for a in range(model.nu):
        if (int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
                and int(model.actuator_trnid[a, 0]) == j and model.actuator_gainprm[a, 0] == 0
                and int(model.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_AFFINE)):
            g = float(model.actuator_gear[a, 0])
            k -= model.actuator_biasprm[a, 1] * g * g
            c -= model.actuator_biasprm[a, 2] * g * g
    return m, c, k


def split(p: ParamSet) -> LoadSplit:
    """The run's mass and load splitting."""
    return LoadSplit(p["partition.alpha_m"], p["partition.alpha_l"], p["partition.alpha_p"])


def three_way(lab, p: ParamSet) -> ThreeWayPartition:
    """The whole shear building split at the built storey (floor ``m^p/(1 − α_m)``).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    cfg = lab.cfg
    m_p, c, k = storey(lab, p)
    sub, nb = cfg.substructure, cfg.unified["base_storeys"]
    ms, ks, cs = np.diag(sub.M), cfg.storey_k, cfg.storey_c
    masses = list(ms[:nb]) + [m_p / (1.0 - p["partition.alpha_m"])] + list(ms[nb:])
    stiff = list(ks[:nb]) + [k] + list(ks[nb:])
    damp = list(cs[:nb]) + [c] + list(cs[nb:])
    return partition_shear_building(masses, stiff, damp, nb + 1)


def whole_structure(lab, p: ParamSet) -> LinearStructure:
    """The whole shear building, floors bottom up, relative to the ground.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    return three_way(lab, p).whole


def labels(cfg) -> tuple[str, str, str]:
    """The actuator's, the specimen floor's and storey's names in the DAQ and the record."""
    e = cfg.unified["base_storeys"] + 1
    return cfg.channel["actuator"], f"floor{e}", f"storey{e}"


def sensors(cfg, p: ParamSet, ideal: bool) -> list[Sensor]:
    """The DAQ: floor accelerometer, storey drift and shear; table's and actuator's channels.

    Noise RMS and A/D steps from ``sensors.*`` over each channel's range (the
    accelerometers' ``sensors.acc_range_g``; the LVDTs ``sensors.lvdt_range_m``,
    by default the table's stroke for its LVDT and the actuator's for the
    drift and the piston; the shear and the load cell ``sensors.force_range_n``,
    by default the actuator's force capacity; the oil-column forces their
    capacities; the piston's velocity its rated velocity).

    Parameters
    ----------
    cfg : ShakeTableConfig
    p : ParamSet
    ideal : bool
        The first three only (what the storey alone has).
    """
    from .specimen import G, actuator_specs
    q = 2.0 ** -(p["sensors.adc_bits"] - 1)
    table, act = actuator_specs(cfg, p)
    acc_r, an, fn = p["sensors.acc_range_g"] * G, p["sensors.acc_noise"], p["sensors.force_noise"]
    xn = p["sensors.lvdt_noise"]
    lvdt, force = p["sensors.lvdt_range_m"], p["sensors.force_range_n"]
    a, f, s = labels(cfg)
    u, ch, t = cfg.unified, cfg.channel, cfg.table
    out = [Sensor(f"{f}.acc", cfg.accelerometers[0], 0, 1.0, "m/s²", an, acc_r * q),
           Sensor(f"{s}.drift", u["drift"], 0, 1.0, "m", xn, (lvdt or act.stroke_m) * q),
           Sensor(f"{s}.shear", u["shear"], 0, u["shear_scale"], "N", fn,
                  (force or act.force_capacity_n) * q)]
    if ideal:
        return out
    out += [Sensor("table.lvdt", t["lvdt"], 0, 1.0, "m", xn, (lvdt or table.stroke_m) * q),
            Sensor("table.acc", t["accelerometer"], 0, 1.0, "m/s²", an, acc_r * q),
            Sensor("table.dp_force", t["dp"], 0, 1.0, "N", 10 * fn, table.force_capacity_n * q),
            Sensor(f"{a}.load_cell", ch["load_cell"], 0, ch["load_cell_scale"], "N", fn,
                   (force or act.force_capacity_n) * q),
            Sensor(f"{a}.lvdt", ch["lvdt"], 0, 1.0, "m", xn, (lvdt or act.stroke_m) * q),
            Sensor(f"{a}.velocity", ch["velocity"], 0, 1.0, "m/s", p["sensors.velocity_noise"],
                   act.velocity_capacity_m_s * q),
            Sensor(f"{a}.dp_force", ch["dp"], 0, 1.0, "N", 10 * fn, act.force_capacity_n * q)]
    return out


def channels(cfg) -> tuple[str, ...]:
    """The DAQ names of the roles of :data:`vlab.loading.table_actuator.CHANNELS`."""
    a, f, s = labels(cfg)
    return ("table.lvdt", "table.dp_force", "table.acc", f"{a}.load_cell", f"{a}.lvdt",
            f"{a}.dp_force", f"{f}.acc", f"{s}.drift", f"{s}.shear", f"{a}.velocity")


def inner_controller(lab, p: ParamSet):
    """The actuator's inner loop from ``CHANNEL.control``.

    ``series-spring``: :class:`~vlab.controllers.series_spring.SeriesSpringForceControl`
    with the spring's stiffness ``load_cell_scale`` (the load cell is the
    spring's deflection times it); ``effective-force`` / ``force``:
    :class:`~vlab.controllers.effective_force.EffectiveForceControl` with
    (without) the velocity compensation ``CHANNEL.velocity_compensation``.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    from .specimen import actuator_specs
    c = lab.force_channel
    act = actuator_specs(lab.cfg, p)[1]
    dt = lab.loop_steps(p)[0]
    ctl = p[f"{c}.control"]
    if ctl == "series-spring":
        return SeriesSpringForceControl(act, dt, abs(lab.cfg.channel["load_cell_scale"]),
                                        p[f"{c}.displacement_bandwidth_hz"],
                                        p[f"{c}.velocity_feedforward"],
                                        valve_lead=p[f"{c}.valve_lead"],
                                        dp_gain=p[f"{c}.dp_gain"],
                                        dp_highpass_hz=p[f"{c}.dp_highpass_hz"])
    kappa = p[f"{c}.velocity_compensation"] if ctl == "effective-force" else 0.0
    return EffectiveForceControl(act, dt, p[f"{c}.bandwidth_hz"], kappa,
                                 valve_lead=p[f"{c}.valve_lead"] and ctl == "effective-force")


def actuator_plant(lab, p: ParamSet) -> PlantModel:
    """The actuator channel's model for its compensator: the inner loop's, still specimen.

    Its delay: the closed loop's phase lag at 1 Hz over ω (at least one step).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    tf = inner_controller(lab, p).closed_loop_tf()
    dt = lab.loop_steps(p)[0]
    w = 2 * np.pi
    g = complex(tf(1j * w))
    return PlantModel(dt=dt, tf=tf, delay_s=max(-np.angle(g) / w, dt))


def _table_controller(lab, p: ParamSet):
    from .commissioning import table_control
    from .loading import table_servo_settings
    from .specimen import actuator_specs
    tvc, entry = table_control(lab, p)
    return TableController(p["table.control"], table_servo_settings(p), tvc,
                           actuator_specs(lab.cfg, p)[0], lab.loop_steps(p)[0]), entry


def assemble(lab, p: ParamSet, ground_acc: np.ndarray, compensator, ideal: bool,
             rng: np.random.Generator):
    """Partition, loading system and report entries of one run (:class:`~vlab.labs.kind.LabKind`).

    The test's ground motion is the record high-passed at ``table.highpass_hz``
    with its drift-free displacement (:func:`vlab.loading.table.displacement_reference`):
    the base substructure, the table's reference and ``reference`` use it,
    ``reference_target`` the raw record.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    ground_acc : ndarray
        Ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
    compensator : Compensator or dict
        The actuator channel's, or ``{channel: compensator}``.
    ideal : bool
    rng : numpy.random.Generator
    """
    from .pure_delay import pure_delay
    from .specimen import actuator_specs, integrator_name
    cfg = lab.cfg
    dt, dtp = lab.loop_steps(p)
    n_steps = len(ground_acc) - 1
    delayed = not ideal and pure_delay(lab, p)
    c = lab.force_channel
    if delayed and p[f"{c}.model"] != "pure-delay":
        raise InputError(f"table.model=pure-delay with {c}.model={p[f'{c}.model']}: the unified "
                         f"partition's pure-delay loading system delays both channels; set "
                         f"{c}.model=pure-delay too (and {c}.delay_ms)")
    parts = three_way(lab, p)
    kind = p["partition.top_model"]
    top = reduce_top(parts.top, kind, None if kind == "full"
                     else min(int(p["partition.top_reduced_dofs"]), parts.top.n_dof))
    sp = split(p)
    integ = p["partition.integrator"]
    top_int = make_integrator(integ, top.structure.M, top.structure.C, top.structure.K, dt)
    base_int = (make_integrator(integ, parts.base.M, parts.base.C, parts.base.K, dt)
                if parts.base is not None else None)
    u_g, _, a_g = displacement_reference(np.asarray(ground_acc, float), dt, p["table.highpass_hz"])
    partition = UnifiedPartition(sp, parts.mass, top, top_int, a_g, base=parts.base,
                                 base_integrator=base_int, ground_disp=u_g,
                                 force_extrapolation=int(p["partition.force_extrapolation"]),
                                 virtual_inertia=p["partition.virtual_inertia"],
                                 top_coupling=p["partition.top_coupling"],
                                 history_window=int(p["partition.history_window"]))
    partition.channels = lab.ACTUATORS
    m_p, m_v = sp.masses(parts.mass)
    info = {**lab.analysis.run_report(lab, p, ideal),   # by default the structure entry
            # ub-3story's entry, key for key
            "unified": {"alpha_m": sp.alpha_m, "alpha_l": sp.alpha_l, "alpha_p": sp.alpha_p,
                        "kind": sp.kind, "physical_mass_kg": round(m_p, 4),
                        "built_mass_kg": round(m_p, 4),
                        "virtual_mass_kg": round(partition.m_v, 4),
                        "top_model": top.kind, "top_missing_mass_kg": round(top.missing_mass, 4)}}
    lab_labels = labels(cfg)
    if ideal:
        spec = ideal_spec(lab, p)
        specimen = Specimen(spec, dt, dtp, integrator="rk4")
        if specimen.model.nv != 1:
            raise InputError(f"{_src(cfg)}: with the table welded and the actuator removed the "
                             f"model has {specimen.model.nv} DOFs; partition type 'unified' "
                             f"needs the storey alone (one joint)")
        daq = lab.analysis.sensors(lab, p, True)
        return partition, IdealTableActuatorLoading(specimen, daq, m_p,
                                                    n_steps, lab_labels), info
    if delayed:
        from .specimen import rigid_masses
        specimen = Specimen(ideal_spec(lab, p), dt, dtp, integrator="rk4")
        tau_t, tau_a = 1e-3 * p["table.delay_ms"], 1e-3 * p[f"{c}.delay_ms"]
        info["loading_model"] = {"kind": "pure-delay", "table_delay_ms": p["table.delay_ms"],
                                 f"{c}_delay_ms": p[f"{c}.delay_ms"]}
        daq = lab.analysis.sensors(lab, p, True)
        return partition, PureDelayLoading(specimen, daq, m_p, n_steps,
                                           partition, dt, rigid_masses(cfg, p)[0], tau_t, tau_a,
                                           lab_labels), info
    comps = compensator if isinstance(compensator, dict) else {lab.force_channel: compensator}
    if comps.get("table") is not None:
        raise InputError("a table compensator: the unified partition's table follows the "
                         "partition's displacement reference (compensate the actuator channel, "
                         f"{lab.force_channel!r})")
    comp = comps.get(lab.force_channel) or Compensator()
    comp.reset(lab.analysis.force_plant(lab, p, comp))
    spec = lab.build_physical(p)
    specimen = Specimen(spec, dt, dtp, integrator=integrator_name(cfg, spec))
    specs = actuator_specs(cfg, p)
    servo, entry = _table_controller(lab, p)
    feed = TableFeedforward(dt, specs[0].valve_time_constant_s if p["table.valve_lead"] else 0.0)
    inner = inner_controller(lab, p)
    daq = lab.analysis.sensors(lab, p, False)
    loading = TableActuatorLoading(specimen, daq, specs, servo, feed, inner,
                                   partition, u_g, comp, n_steps, rng, channels(cfg),
                                   ("table", lab.force_channel), lab_labels)
    info["loading"] = {"control": p[f"{lab.force_channel}.control"],
                       "actuator_model_delay_ms": round(1e3 * actuator_plant(lab, p).delay_s, 3)}
    info["table_control"] = entry
    return partition, loading, lab.analysis.realistic_report(lab, p, info, comp)


def structure_info(lab, p: ParamSet) -> dict:
    """The report's ``structure`` entry: the whole structure's modes, the built storey's figures.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    """
    parts = three_way(lab, p)
    m_p, _ = split(p).masses(parts.mass)
    w = parts.whole
    modes = np.sqrt(np.maximum(np.linalg.eigvals(np.linalg.solve(w.M, w.K)).real, 0.0))
    return {"modes_hz": [round(float(f), 6) for f in np.sort(modes) / (2 * np.pi)],
            "partition": "unified",
            "specimen": {"floor_mass_kg": round(m_p, 6),
                         "stiffness_n_m": round(parts.stiffness, 6),
                         "damping_n_s_m": round(parts.damping, 6)},
            "base_storeys": lab.cfg.unified["base_storeys"],
            "top_storeys": parts.top.n_dof}


def add_outputs(lab, p: ParamSet, record, ground_acc: np.ndarray, dt: float) -> None:
    """``hybrid.floorI.*``, ``reference.floorI.*`` and ``reference_target.floorI.*``.

    Hybrid: the base floors computed; the specimen's floor from the base's top
    floor and the measured drift, its absolute acceleration measured (moved
    to the base's frame, :class:`~vlab.hybrid.unified.UnifiedPartition`); the
    top floors computed on top of it. Displacements relative to the ground.
    ``reference``: the whole structure on the test's (high-passed) motion;
    ``reference_target``: on the raw record.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    record : Record
    ground_acc : ndarray
        Target ground acceleration, samples at t = 0 … the last step.
    dt : float
        Loop step, s.
    """
    nb = lab.cfg.unified["base_storeys"]
    whole = whole_structure(lab, p)
    d_below = record[f"base.floor{nb}.disp"] if nb else 0.0 * record["interface.drift"]
    for f in range(1, nb + 1):
        record.add(f"hybrid.floor{f}.disp", record[f"base.floor{f}.disp"])
        record.add(f"hybrid.floor{f}.abs_acc", record[f"base.floor{f}.abs_acc"])
    e = nb + 1
    d_e = d_below + record["interface.drift"]
    a_e = record["interface.floor_acc"]
    record.add(f"hybrid.floor{e}.disp", d_e)
    record.add(f"hybrid.floor{e}.abs_acc", a_e)
    for f in range(e + 1, whole.n_dof + 1):
        record.add(f"hybrid.floor{f}.disp", d_e + record[f"top.floor{f}.rel_disp"])
        record.add(f"hybrid.floor{f}.abs_acc", a_e + record[f"top.floor{f}.rel_acc"])
    _, _, a_g = displacement_reference(np.asarray(ground_acc, float), dt, p["table.highpass_hz"])
    for prefix, acc in (("reference", a_g), ("reference_target", ground_acc)):
        x, _v, a_abs = simulate_linear(whole, acc, dt)
        for i in range(whole.n_dof):
            record.add(f"{prefix}.floor{i + 1}.disp", x[1:, i])
            record.add(f"{prefix}.floor{i + 1}.abs_acc", a_abs[1:, i])


def plan_demands(lab, p: ParamSet, ground: np.ndarray, dt: float):
    """Demand histories of the table and the actuator for ``vlab plan`` (ideal loading).

    From the exact whole-structure response on the test's motion (the record
    high-passed, ``u_g`` its drift-free displacement): the table's absolute
    displacement integrates the load split in closed form,
    ``u_T = α_l u_1 + (α_p/m^p) Σ_top m_i u_i`` (absolute floor displacements;
    ``u_1 = u_g`` without a base), since ``−f_t = Σ_top m_i ü_i``; its force is
    the rigid mass on it times ``ü_T``, the rollers' damping times ``u̇_T``,
    minus the storey's shear ``f21`` on it. The actuator's force is
    ``−(1 − α_l) m^p ü_1 − m^v ü_2 + (1 − α_p) f_t`` and its piston follows the
    built floor, ``u_T + x21``. Stroke, velocity, force and oil flow:
    :func:`vlab.demand_plan.actuator_demands`.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    ground : ndarray
        The applied ground acceleration at the loop rate, m/s².
    dt : float
        Control step, s.
    """
    from vlab.demand_plan import actuator_demands
    from .specimen import actuator_specs, rigid_masses
    cfg = lab.cfg
    parts = three_way(lab, p)
    sp = split(p)
    m_p, m_v = sp.masses(parts.mass)
    xg, vg, ag = displacement_reference(np.asarray(ground, float), dt, p["table.highpass_hz"])
    x, v, a_abs = simulate_linear(parts.whole, ag, dt)
    nb = parts.n_base
    m_top = np.diag(parts.top.M)
    u, du = x + xg[:, None], v + vg[:, None]
    u1, du1 = (u[:, nb - 1], du[:, nb - 1]) if nb else (xg, vg)
    a1 = a_abs[:, nb - 1] if nb else ag
    x21 = x[:, nb] - (x[:, nb - 1] if nb else 0.0)
    v21 = v[:, nb] - (v[:, nb - 1] if nb else 0.0)
    f21 = parts.stiffness * x21 + parts.damping * v21
    f_t = -(a_abs[:, nb + 1:] @ m_top)
    u_t = sp.alpha_l * u1 + sp.alpha_p / m_p * (u[:, nb + 1:] @ m_top)
    v_t = sp.alpha_l * du1 + sp.alpha_p / m_p * (du[:, nb + 1:] @ m_top)
    a_t = sp.alpha_l * a1 - sp.alpha_p * f_t / m_p
    f_a = -(1.0 - sp.alpha_l) * m_p * a1 - m_v * a_abs[:, nb] + (1.0 - sp.alpha_p) * f_t
    on_table, _ = rigid_masses(cfg, p)
    model = lab.build_physical(p).compile()
    c_roll = float(model.dof_damping[model.joint(cfg.table["joint"]).dofadr[0]])
    f_table = on_table * a_t + c_roll * v_t - f21
    specs = actuator_specs(cfg, p)

    def demands(scale: float):
        return (actuator_demands("table", specs[0], scale * u_t, scale * v_t, scale * f_table)
                + actuator_demands(lab.force_channel, specs[1], scale * (u_t + x21),
                                   scale * (v_t + v21), scale * f_a))
    return demands, False
