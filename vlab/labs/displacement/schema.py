"""The lab file of a ``kind = "displacement"`` lab: its tables, keys, channels and parameters.

A displacement lab file holds

* ``[lab]`` — ``kind``, ``name``, ``title``, ``source``;
* ``[specimen]`` — ``file`` (the MJCF, relative to the lab file);
* one ``[[channel]]`` table per actuator: ``name`` (default ``act1``, ``act2`` …),
  ``joint`` (a slide or hinge joint of the MJCF) **or** ``tendon`` (a fixed
  tendon: its length, e.g. the sum of nested storey joints, is an absolute
  floor displacement), ``actuator`` (the MJCF oil column driving it; default:
  the channel's name), ``dof`` (the 1-based DOF of the numerical substructure
  it imposes) and optional overrides of the channel's loading-system
  parameters (:data:`CHANNEL_OVERRIDES`);
* ``[substructure]`` — the numerical part (:func:`numerical_substructure`);
* ``[[device]]`` tables — control devices on the specimen (MR dampers, :mod:`.devices`);
* ``[partition]`` — ``integrator``;
* ``[motion]``, ``[compensation]``, ``[parameters.*]`` (the ``--set`` keys of
  :func:`base_params`).

The one-channel shorthand of the first version stays valid: ``[specimen]
joint`` / ``actuator`` and ``[partition] dof`` describe one channel named
``actuator``. Every bad input raises an :class:`~vlab.errors.InputError` of
one line naming the file, the table and key, the value, its unit and what is
allowed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from vlab.errors import InputError
from vlab.hybrid.integrators import INTEGRATORS
from vlab.hybrid.structure import LinearStructure, shear_building
from vlab.params import Param, loop_params

from .interlock import INTERLOCK_PARAMS
from .servo import SERVO_MODELS

__all__ = ["TABLES", "CHANNEL_KEYS", "CHANNEL_OVERRIDES", "Channel", "LabFile", "base_params",
           "read_lab_file", "numerical_substructure", "channel_value"]

#: the tables of a displacement lab file and the keys each may hold (None: parameters)
TABLES = {"lab": {"kind", "name", "title", "source", "analysis"},
          "specimen": {"file", "joint", "actuator", "undriven"},
          "channel": None,
          "device": None,
          "device_law": None,
          "substructure": {"masses", "stiffnesses", "dampings", "mass", "damping", "stiffness",
                           "ground_influence"},
          "partition": {"dof", "integrator"},
          "motion": {"default", "pga_g"},
          "compensation": {"default"},
          "parameters": None}

#: per-channel override in ``[[channel]]`` → the lab-wide parameter it replaces for that channel
CHANNEL_OVERRIDES = {
    "piston_area": "actuator.piston_area",
    "rated_flow": "actuator.rated_flow",
    "stroke": "actuator.stroke",
    "kp": "actuator.kp",
    "leakage": "actuator.leakage",
    "valve_time_constant": "hydraulics.valve_time_constant",
    "bulk_modulus": "hydraulics.bulk_modulus",
    "lvdt_noise": "sensors.lvdt_noise",
    "force_noise": "sensors.force_noise",
    "lvdt_range": "sensors.lvdt_range",
    "force_range": "sensors.force_range",
    "model": "actuator.model",
    "delay_ms": "actuator.delay_ms",
    "servo": "actuator.servo",
    "gain": "servo.gain",
    "a1b0": "servo.a1b0",
    "a2": "servo.a2",
    "a3": "servo.a3",
    "b1": "servo.b1",
    "b2": "servo.b2",
}

#: the keys of a ``[[channel]]`` table
CHANNEL_KEYS = ("name", "joint", "tendon", "actuator", "dof") + tuple(CHANNEL_OVERRIDES)


def base_params() -> tuple[Param, ...]:
    """The lab-wide ``--set`` parameters of a displacement lab (every channel's defaults)."""
    return (
        *loop_params(1000.0, "the specimen file's <option timestep>"),
        Param("partition.integrator", "central-difference", "-",
              "integrator of the numerical substructure (exact-linear: the exact integrator with "
              "a linear load hold)", choices=tuple(INTEGRATORS) + ("exact-linear",)),
        Param("actuator.piston_area", 1.0e-3, "m²", "piston area", minimum=1e-7),
        Param("actuator.rated_flow", 1.0e-3, "m³/s", "servo-valve rated flow", minimum=1e-8),
        Param("actuator.stroke", 0.1, "m", "stroke (±)", minimum=1e-4),
        Param("actuator.kp", 2000.0, "V/m", "servo-controller proportional gain", minimum=0.0),
        Param("actuator.leakage", 1.0e-12, "m³/(s·Pa)", "leakage coefficient", minimum=0.0),
        Param("hydraulics.supply_pressure", 21.0e6, "Pa", "supply pressure", minimum=1e5),
        Param("hydraulics.bulk_modulus", 1.4e9, "Pa", "effective bulk modulus (with the file's "
              "oil-column stiffness k_h it sets the chamber volume 4β_eA²/k_h)", minimum=1e7),
        Param("hydraulics.valve_time_constant", 0.002, "s", "servo-valve time constant",
              minimum=1e-5),
        Param("sensors.lvdt_noise", 2.0e-6, "m", "LVDT noise RMS", minimum=0.0),
        Param("sensors.force_noise", 1.0, "N", "load-cell noise RMS", minimum=0.0),
        Param("sensors.lvdt_range", 0.1, "m", "LVDT range (±) for the A/D quantisation", minimum=1e-4),
        Param("sensors.force_range", 1.0e5, "N", "load-cell range (±)", minimum=1.0),
        Param("sensors.adc_bits", 16, "bit", "A/D resolution over each sensor's range",
              minimum=8, maximum=32),
        Param("actuator.model", "servo-hydraulic", "-", "servo-hydraulic (servo-controller, "
              "valve and the file's oil column) or pure-delay (the command imposed exactly, "
              "actuator.delay_ms late; the force by inverse dynamics)",
              choices=("servo-hydraulic", "pure-delay")),
        Param("actuator.delay_ms", 0.0, "ms", "delay of the pure-delay actuator", minimum=0.0,
              maximum=200.0),
        Param("loading.ideal", "inverse", "-", "ideal actuators (--ideal): inverse (the "
              "coordinates imposed at the control samples, the forces by inverse dynamics) or "
              "path (the driven joints on a cubic Hermite path inside the physics substeps, "
              "[specimen] undriven joints and the devices dynamic, the holding forces measured; "
              "the numerical substructure carries the driven joints' mass)",
              choices=("inverse", "path")),
        Param("actuator.servo", "proportional", "-", "servo model: proportional (k_p on the "
              "LVDT, first-order valve), benchmark (the vRTHS benchmark's: reference gain, "
              "D/A, second-order spool; servo.*) or pid-dp (k_p on the LVDT minus "
              "servo.dp_gain times the high-passed load cell, first-order valve)",
              choices=SERVO_MODELS + ("pid-dp",)),
        Param("servo.dp_gain", 0.0, "V/N", "pid-dp servo: differential-pressure (load-cell) "
              "stabilisation gain", minimum=0.0),
        Param("servo.dp_highpass_hz", 1.0, "Hz", "pid-dp servo: high-pass of the "
              "differential-pressure feedback", minimum=0.0),
        Param("servo.gain", 1.0, "-", "benchmark servo: reference gain on the command",
              minimum=1e-3),
        Param("servo.a1b0", 2.1283e13, "N/(s·m)", "benchmark servo: servo-valve gain a1·β0",
              minimum=1.0),
        Param("servo.a2", 0.0, "N/m", "benchmark servo: oil-column stiffness a2 (0: the "
              "file's oil column k_h; otherwise it must equal it)", minimum=0.0),
        Param("servo.a3", 3.3, "1/s", "benchmark servo: actuator pole a3 (leakage a3/a2)",
              minimum=0.0),
        Param("servo.b1", 425.0, "1/s", "benchmark servo: spool β1", minimum=0.0),
        Param("servo.b2", 9.9976e4, "1/s²", "benchmark servo: spool β2", minimum=1.0),
        Param("servo.flow_law", "linear", "-", "benchmark servo's valve flow: linear (the "
              "benchmark's) or orifice (Q ∝ x_v·√(1 − sign(x_v)·P_L/P_s))",
              choices=("linear", "orifice")),
        Param("daq.dac_limit_v", 10.0, "V", "D/A output range (±): the servo-valve command's "
              "saturation", minimum=0.01),
        Param("daq.dac_bits", 0, "bit", "D/A resolution over its range (0: not quantised; "
              "benchmark servo)", minimum=0, maximum=32),
        *INTERLOCK_PARAMS,
        Param("specimen.file", "", "-", "the specimen's MJCF file"),
    )


@dataclass(frozen=True)
class Channel:
    """One loading channel: an actuator imposing one interface coordinate.

    Attributes
    ----------
    name : str
        Report channel name (``act1`` …; ``actuator`` in the one-channel shorthand).
    coordinate : str
        The MJCF joint or fixed tendon whose position is the interface displacement.
    is_tendon : bool
        Whether ``coordinate`` is a tendon.
    actuator : str
        The MJCF oil-column actuator driving it.
    dof : int
        0-based DOF of the numerical substructure it imposes.
    table : str
        Where it was declared (for messages): ``[[channel]] act1`` or ``[specimen]``.
    """

    name: str
    coordinate: str
    is_tendon: bool
    actuator: str
    dof: int
    table: str

    def key(self, what: str) -> str:
        """The ``--set`` key of this channel's override of ``what`` (``channel.act1.kp``)."""
        return f"channel.{self.name}.{what}"


def channel_value(p, channel: Channel, what: str):
    """A channel's value of an overridable parameter: its own override, else the lab-wide one.

    Parameters
    ----------
    p : ParamSet
    channel : Channel
    what : str
        A key of :data:`CHANNEL_OVERRIDES` (``kp``, ``piston_area`` …).
    """
    own = channel.key(what)
    return p[own] if own in p.declared else p[CHANNEL_OVERRIDES[what]]


@dataclass
class LabFile:
    """A displacement lab file, read and checked (the MJCF is checked by :mod:`.specimen`).

    Attributes
    ----------
    path : Path
    specimen_path : Path
        The MJCF file, resolved.
    channels : tuple of Channel
    numerical : LinearStructure
        The numerical substructure.
    params : tuple of Param
        Every ``--set`` parameter (lab-wide, then the channels' overrides).
    shorthand : bool
        The lab file uses the one-channel form (``[specimen] joint``).
    devices : tuple of DeviceSpec
        The ``[[device]]`` tables (:mod:`.devices`).
    undriven : tuple of str
        ``[specimen] undriven``: joints of the specimen no channel drives (with
        ``loading.ideal = "path"``, :mod:`.path`).
    """

    path: Path
    specimen_path: Path
    channels: tuple
    numerical: LinearStructure
    params: tuple
    shorthand: bool
    devices: tuple = ()
    undriven: tuple = ()


def _matrix(fail, key: str, value, n: Optional[int]) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise fail(f"[substructure] {key} = {value!r}: expected numbers") from None
    if a.ndim != 2 or a.shape[0] != a.shape[1] or (n is not None and a.shape[0] != n):
        raise fail(f"[substructure] {key}: shape {a.shape}; expected a square "
                   f"{'n×n' if n is None else f'{n}×{n}'} matrix (a list of rows)")
    if not np.all(np.isfinite(a)):
        raise fail(f"[substructure] {key}: expected finite numbers")
    return a


def _vector(fail, key: str, value, n: Optional[int], positive: bool) -> np.ndarray:
    if not isinstance(value, list) or not value or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                                       for v in value):
        raise fail(f"[substructure] {key} = {value!r}: expected a list of numbers, floor 1 first")
    a = np.array(value, dtype=float)
    if n is not None and len(a) != n:
        raise fail(f"[substructure] {key}: {len(a)} values; expected {n} (one per floor)")
    if positive and not np.all(a > 0) or not np.all(a >= 0):
        raise fail(f"[substructure] {key} = {value!r}: expected {'positive' if positive else 'non-negative'} numbers")
    return a


def numerical_substructure(fail, table: dict) -> LinearStructure:
    """The numerical substructure of a ``[substructure]`` table.

    Either a shear building (``masses``, ``stiffnesses`` and optional
    ``dampings``: kg, N/m, N·s/m, floor 1 first) or matrices (``mass``,
    ``damping``, ``stiffness``: lists of rows; optional ``ground_influence``).

    Parameters
    ----------
    fail : callable
        ``fail(message) -> InputError`` naming the lab file.
    table : dict
        The table.
    """
    shear = {"masses", "stiffnesses", "dampings"} & set(table)
    mats = {"mass", "damping", "stiffness", "ground_influence"} & set(table)
    if shear and mats:
        raise fail("[substructure]: give either a shear building (masses, stiffnesses, dampings) "
                   "or matrices (mass, damping, stiffness), not both")
    try:
        if shear:
            for key in ("masses", "stiffnesses"):
                if key not in table:
                    raise fail(f"[substructure] {key} is missing (a shear building needs masses "
                               f"and stiffnesses; dampings optional)")
            m = _vector(fail, "masses", table["masses"], None, True)
            k = _vector(fail, "stiffnesses", table["stiffnesses"], len(m), True)
            c = (_vector(fail, "dampings", table["dampings"], len(m), False)
                 if "dampings" in table else np.zeros(len(m)))
            return shear_building(m, k, c)
        for key in ("mass", "stiffness"):
            if key not in table:
                raise fail(f"[substructure] {key} is missing; give mass, stiffness (and damping) "
                           f"matrices, or masses and stiffnesses of a shear building")
        M = _matrix(fail, "mass", table["mass"], None)
        n = M.shape[0]
        K = _matrix(fail, "stiffness", table["stiffness"], n)
        C = _matrix(fail, "damping", table["damping"], n) if "damping" in table else np.zeros((n, n))
        iota = None
        if "ground_influence" in table:
            iota = _vector(fail, "ground_influence", table["ground_influence"], n, False)
        return LinearStructure(M, C, K, iota)
    except InputError as exc:
        if str(exc).startswith("lab file"):
            raise
        raise fail(f"[substructure]: {exc}") from None


def _tables(fail, doc: dict) -> dict:
    for name in doc:
        if name not in TABLES:
            raise fail(f"[{name}]: unknown table for kind = \"displacement\"; allowed: "
                       f"{', '.join(f'[[{t}]]' if t in ('channel', 'device') else t for t in TABLES)}")
    tables = {}
    for name, allowed in TABLES.items():
        if name in ("channel", "device"):
            continue
        t = doc.get(name, {})
        if not isinstance(t, dict):
            raise fail(f"{name} = {t!r}: expected a table [{name}]")
        for key in t if allowed is not None else ():
            if key not in allowed:
                raise fail(f"[{name}] {key}: unknown key; allowed: {', '.join(sorted(allowed))}")
        tables[name] = t
    return tables


def _whole_number(fail, where: str, key: str, value, lo: int, hi: int, meaning: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise fail(f"{where} {key} = {value!r}: expected a whole number {lo}..{hi} ({meaning})")
    return value


def _channels(path: Path, fail, doc: dict, tables: dict, n_dof: int):
    """The channels of the file, and the per-channel overrides ``{Param key: value}``."""
    from vlab.labfile import _string
    spec_t, part = tables["specimen"], tables["partition"]
    raw = doc.get("channel")
    if raw is None:                     # the one-channel shorthand
        if "joint" not in spec_t:
            raise fail("[[channel]] is missing: give one [[channel]] table per actuator (joint or "
                       "tendon, actuator, dof), or [specimen] joint and actuator for one channel")
        joint = _string(path, "specimen", "joint", spec_t["joint"])
        act = _string(path, "specimen", "actuator", spec_t.get("actuator", "actuator"))
        dof = _whole_number(fail, "[partition]", "dof", part.get("dof", 1), 1, n_dof,
                            "the floor, or DOF, the actuator drives")
        return (Channel("actuator", joint, False, act, dof - 1, "[specimen]"),), {}, True
    for key in ("joint", "actuator"):
        if key in spec_t:
            raise fail(f"[specimen] {key}: not with [[channel]] tables (each channel names its "
                       f"joint or tendon and actuator); allowed in [specimen]: file")
    if "dof" in part:
        raise fail("[partition] dof: not with [[channel]] tables (each channel names its dof); "
                   "allowed in [partition]: integrator")
    if not isinstance(raw, list) or not raw or not all(isinstance(t, dict) for t in raw):
        raise fail(f"channel = {raw!r}: expected one or more [[channel]] tables")
    channels, overrides, seen_dof = [], {}, {}
    declared = {q.key: q for q in base_params()}
    for i, t in enumerate(raw):
        name = t.get("name", f"act{i + 1}")
        where = f"[[channel]] {i + 1}"
        if not isinstance(name, str) or not name.strip() or not all(c.isalnum() or c in "_-"
                                                                   for c in name):
            raise fail(f"{where} name = {name!r}: expected a non-empty name of letters, digits, "
                       f"'_' or '-' (the report's channel name)")
        where = f"[[channel]] {name}"
        for key in t:
            if key not in CHANNEL_KEYS:
                raise fail(f"{where} {key}: unknown key; allowed: {', '.join(CHANNEL_KEYS)}")
        if any(c.name == name for c in channels):
            raise fail(f"{where} name = {name!r}: two channels have this name; each needs its own")
        if ("joint" in t) == ("tendon" in t):
            raise fail(f"{where}: give joint (a slide or hinge joint of the specimen) or tendon "
                       f"(a fixed tendon), exactly one of them")
        kind = "tendon" if "tendon" in t else "joint"
        coord = t[kind]
        if not isinstance(coord, str) or not coord.strip():
            raise fail(f"{where} {kind} = {coord!r}: expected a non-empty string (a {kind} of "
                       f"the specimen file)")
        act = t.get("actuator", name)
        if not isinstance(act, str) or not act.strip():
            raise fail(f"{where} actuator = {act!r}: expected a non-empty string (an actuator of "
                       f"the specimen file)")
        if "dof" not in t:
            raise fail(f"{where} dof is missing: the DOF (1..{n_dof}) of the numerical "
                       f"substructure this channel imposes")
        dof = _whole_number(fail, where, "dof", t["dof"], 1, n_dof,
                            "the DOF of the numerical substructure the channel imposes")
        if dof in seen_dof:
            raise fail(f"{where} dof = {dof}: channel {seen_dof[dof]} imposes it already; one "
                       f"channel per DOF")
        seen_dof[dof] = name
        ch = Channel(name, coord, kind == "tendon", act, dof - 1, where)
        for what, lab_key in CHANNEL_OVERRIDES.items():
            if what in t:
                q = declared[lab_key]
                v = t[what]
                if q.choices:
                    if v not in q.choices:
                        raise fail(f"{where} {what} = {v!r}: unknown; allowed: "
                                   f"{', '.join(q.choices)}")
                elif isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise fail(f"{where} {what} = {v!r}: expected a number in {q.unit} "
                               f"({q.meaning})")
                try:
                    v = q.parse(v)
                except InputError as exc:
                    raise fail(f"{where} {what}: {exc}") from None
                overrides[ch.key(what)] = Param(ch.key(what), v, q.unit,
                                                f"{q.meaning} of channel {name}", q.choices,
                                                q.minimum, q.maximum)
        channels.append(ch)
    return tuple(channels), overrides, False


def read_lab_file(path: Path, doc: dict, extra: tuple = ()) -> LabFile:
    """Read and check a displacement lab file (all but its MJCF).

    Parameters
    ----------
    path : Path
        The lab file.
    doc : dict
        Its parsed TOML.
    extra : tuple of Param
        Parameters of the file's seed analysis (:mod:`.seed`), after the kind's.
    """
    from vlab.labfile import _fail, _parse_param, flatten_parameters
    fail = lambda what: _fail(path, what)  # noqa: E731
    tables = _tables(fail, doc)
    spec_t = tables["specimen"]
    if "file" not in spec_t:
        raise fail("[specimen] file is missing (the specimen's MJCF file, relative to the lab file)")
    from vlab.labfile import specimen_path as checked_path
    specimen_path = checked_path(path, "file", spec_t["file"])
    if not tables["substructure"]:
        raise fail("[substructure] is missing: the numerical part (masses and stiffnesses of "
                   "a shear building, or mass and stiffness matrices)")
    numerical = numerical_substructure(fail, tables["substructure"])
    channels, overrides, shorthand = _channels(path, fail, doc, tables, numerical.n_dof)
    # lab-wide parameters: the file's [parameters] values replace the defaults
    base = list(base_params()) + list(extra)
    values = flatten_parameters(path, tables["parameters"])
    part = tables["partition"]
    if "integrator" in part:
        values["partition.integrator"] = part["integrator"]
    values["specimen.file"] = str(specimen_path)
    out = []
    for q in base + list(overrides.values()):
        if q.key in values:
            v = values.pop(q.key)
            if q.key == "partition.integrator" and v not in q.choices:
                raise fail(f"[partition] integrator = {v!r}: unknown; allowed: {', '.join(q.choices)}")
            q = Param(q.key, v if q.key == "specimen.file" else _parse_param(path, q, v),
                      q.unit, q.meaning, q.choices, q.minimum, q.maximum)
        out.append(q)
    if values:
        key = sorted(values)[0]
        table, _, k = key.rpartition(".")
        raise fail(f"[parameters{'.' + table if table else ''}] {k}: not a parameter of a "
                   f"displacement lab; allowed: "
                   f"{', '.join(q.key for q in base if q.key != 'specimen.file')}")
    from .devices import device_params, read_devices
    devices = read_devices(fail, doc)
    undriven = spec_t.get("undriven", [])
    if not isinstance(undriven, list) or not all(isinstance(j, str) and j.strip()
                                                 for j in undriven):
        raise fail(f"[specimen] undriven = {undriven!r}: expected a list of joint names of the "
                   f"specimen file (joints no channel drives)")
    return LabFile(path, specimen_path, channels, numerical, tuple(out) + device_params(devices),
                   shorthand, devices, tuple(undriven))
