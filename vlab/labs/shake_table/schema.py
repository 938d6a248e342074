"""Reading and checking a ``kind = "shake-table"`` lab file.

The tables and keys (every one is documented in ``docs/LAB_GUIDE.md`` (Route 3)):

``[lab]``
    ``kind = "shake-table"``, ``name``, ``title``, ``source``, ``analysis``
    (``MODULE:NAME`` of a seed's :class:`~.seed.SeedAnalysis`).
``[specimen]``
    ``file`` (MJCF, relative to the lab file); ``joints`` — the physical
    storeys' slide joints, bottom up, each relative to the floor below (the
    first relative to the table); ``accelerometers`` — one MJCF accelerometer
    per physical floor (default ``floor1_acc`` …); ``load_cell`` — the MJCF
    ``force`` sensor under the specimen (needed by ``partition.type = "table"``
    with a computed substructure; default ``load_cell``); ``lvdts`` — optional,
    one MJCF ``jointpos`` sensor per physical storey joint: the floors'
    displacements as measured (``floorI.lvdt``, noise and A/D like the table's
    LVDT) instead of the joints' own; ``daq`` — optional, the DAQ's channel
    order (each channel's noise is drawn in it, step by step).
``[table]``
    names in the MJCF — ``joint`` (default ``table``; its actuator must be
    named ``table``), ``lvdt``, ``accelerometer``, ``dp`` (the oil column's
    ``actuatorfrc``) — and the settings ``table.*`` of :func:`params`
    (hydraulics, the controller ``control`` = ``tvc``/``pid``, TVC's tuning
    and gains, the PID servo), the rollers' ``friction`` (Coulomb, N) and
    ``roller_damping`` (N·s/m) written into the table joint (:mod:`.rig`);
    ``achieved`` — the table acceleration the ``reference`` runs on:
    ``velocity`` (central differences of the table's velocity, the default)
    or ``sampled`` (its true acceleration sampled each step).
``[[channel]]``
    at most one: the force actuator at the specimen's top —
    ``actuator`` (the MJCF actuator, also the channel's name), optional
    ``tendon`` or ``joint`` (checked against the actuator's transmission),
    ``load_cell`` (MJCF sensor), ``load_cell_scale`` (its factor to N),
    ``velocity`` (MJCF sensor of the piston velocity; ``""``: none, only with
    ``controller = "loop-shaping"``), ``load_cell_range`` (N, the load cell's
    A/D range; default the actuator's force capacity), ``ram_joint`` (a
    load-cell joint carrying the ram on the floor: the ideal model removes it
    and the ram) and the settings ``CHANNEL.*`` of :func:`params` and
    :func:`.loop_shaping.controller_params` (``controller`` = ``effective-force``
    or ``loop-shaping``).
``[substructure]``
    the computed storeys, as :func:`vlab.labs.displacement.schema.numerical_substructure`
    reads them (a shear building, or matrices for ``type = "table"``).
``[partition]``
    ``type`` (``table``, ``force`` or ``unified``), ``dof`` (``table``: the substructure
    DOF under the specimen, default the top), ``integrator``; ``unified``'s
    keys (mass and load splitting, the base storeys, its options; the
    ``[specimen]`` and ``[[channel]]`` keys it adds): :mod:`.unified`.
``[motion]``, ``[compensation]``, ``[parameters.*]`` (``loop``, ``hydraulics``, ``sensors``).

Every error is an :class:`~vlab.errors.InputError` of one line naming the
file, the table, the key, the value and what is allowed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np

from vlab.hybrid.integrators import INTEGRATORS
from vlab.hybrid.structure import LinearStructure
from vlab.labs.displacement.schema import numerical_substructure
from vlab.loading.tvc_tuning import control_params
from vlab.params import Param, loop_params

from . import unified

__all__ = ["TABLES", "TABLE_NAMES", "CHANNEL_NAMES", "ShakeTableConfig", "read_config", "params"]

#: names of MJCF elements a ``[table]`` table may give, with their defaults
TABLE_NAMES = {"joint": "table", "lvdt": "table_lvdt", "accelerometer": "table_acc",
               "dp": "table_dp"}
#: names (and the load cell's scale) a ``[[channel]]`` table may give, with their defaults
CHANNEL_NAMES = {"actuator": "force", "tendon": "", "joint": "", "load_cell": "force_load_cell",
                 "velocity": "force_vel", "ram_joint": ""}
#: the table's reference inputs (``[table] achieved``)
ACHIEVED = ("velocity", "sampled")
#: settings of the table: ``[table] KEY`` → parameter ``table.KEY``
TABLE_SETTINGS = ("piston_area", "rated_flow", "stroke", "leakage", "kp", "ki", "kd",
                  "velocity_feedforward", "dp_gain", "dp_highpass_hz", "highpass_hz", "control",
                  "tvc_tuning", "tvc_band_hz", "tvc_kd", "tvc_kv", "tvc_ka",
                  "tvc_velocity_feedforward", "tvc_lead_s", "tvc_velocity_crossover_hz",
                  "valve_lead", "friction", "roller_damping", "tvc_dp_gain")
#: numeric settings of the force channel: ``[[channel]] KEY`` → parameter ``CHANNEL.KEY``
CHANNEL_SETTINGS = ("piston_area", "rated_flow", "stroke", "leakage", "bandwidth_hz",
                    "velocity_compensation", "valve_lead", "controller", "crossover_hz",
                    "gain_margin_db", "phase_margin_deg", "decoupling", "compensator_model")
#: the tables of a shake-table lab file and the keys each may hold (None: nested parameters)
TABLES = {"lab": {"kind", "name", "title", "source", "analysis"},
          "specimen": ({"file", "joints", "accelerometers", "load_cell", "lvdts", "daq"}
                       | set(unified.SPECIMEN_KEYS)),
          "table": set(TABLE_NAMES) | set(TABLE_SETTINGS) | {"achieved"},
          "channel": (set(CHANNEL_NAMES) | {"load_cell_scale", "load_cell_range"}
                      | set(CHANNEL_SETTINGS) | set(unified.CHANNEL_NAMES)
                      | set(unified.CHANNEL_SETTINGS)),
          "substructure": {"masses", "stiffnesses", "dampings", "mass", "damping", "stiffness",
                           "ground_influence"},
          "partition": {"type", "dof", "integrator"} | set(unified.PARTITION_KEYS),
          "motion": {"default", "pga_g"},
          "compensation": {"default"},
          "parameters": None}
PARTITION_TYPES = ("table", "force", "unified")


def params(force_channel: Optional[str]) -> tuple[Param, ...]:
    """Every ``--set`` parameter of a shake-table lab, at the kind's defaults.

    Parameters
    ----------
    force_channel : str or None
        The force channel's name (its settings are ``NAME.*``), or None
        without one.
    """
    out = [
        *loop_params(1000.0, "the specimen file's <option timestep>"),
        Param("partition.integrator", "central-difference", "-",
              "integrator of the computed substructure", choices=tuple(INTEGRATORS)),
        Param("table.piston_area", 7.0e-3, "m²", "table actuator piston area (with the file's "
              "oil-column stiffness k_h and hydraulics.bulk_modulus it sets the chamber volume "
              "4β_eA²/k_h)", minimum=1e-7),
        Param("table.rated_flow", 5.6e-3, "m³/s", "table servo-valve rated flow", minimum=1e-8),
        Param("table.stroke", 0.15, "m", "table actuator stroke (±)", minimum=1e-4),
        Param("table.leakage", 2.0e-12, "m³/(s·Pa)", "table actuator leakage coefficient",
              minimum=0.0),
        *control_params("tvc", kd=600.0, ka=0.03, velocity_feedforward=0.9, lead_s=0.0015),
        Param("table.kp", 1000.0, "V/m", "table PID servo (table.control = pid): proportional "
              "gain (the commissioning's identification runs at 0.3 of it)", minimum=0.0),
        Param("table.ki", 0.0, "V/(m·s)", "table PID servo: integral gain", minimum=0.0),
        Param("table.kd", 0.0, "V·s/m", "table PID servo: derivative gain", minimum=0.0),
        Param("table.velocity_feedforward", 0.0, "-", "table PID servo: fraction of the "
              "reference velocity fed forward to the valve (0: PID only, 1: the flow the "
              "velocity needs)", minimum=0.0, maximum=1.5),
        Param("table.dp_gain", 0.0, "V/N", "differential-pressure (oil-column force) feedback "
              "that damps the oil-column resonance", minimum=0.0),
        Param("table.dp_highpass_hz", 0.5, "Hz", "high-pass on the differential-pressure "
              "feedback", minimum=0.0),
        Param("table.highpass_hz", 0.2, "Hz", "high-pass of the acceleration-to-displacement "
              "conversion of the table reference", minimum=0.01, maximum=2.0),
        Param("hydraulics.supply_pressure", 21.0e6, "Pa", "supply pressure", minimum=1e5),
        Param("hydraulics.bulk_modulus", 1.4e9, "Pa", "effective bulk modulus of the oil",
              minimum=1e7),
        Param("hydraulics.valve_time_constant", 0.002, "s", "servo-valve time constant",
              minimum=1e-5),
        Param("sensors.lvdt_noise", 2.0e-6, "m", "LVDT noise RMS", minimum=0.0),
        Param("sensors.acc_noise", 0.02, "m/s²", "accelerometer noise RMS", minimum=0.0),
        Param("sensors.force_noise", 1.0, "N", "load-cell and ΔP-force noise RMS", minimum=0.0),
        Param("sensors.velocity_noise", 1.0e-4, "m/s", "velocity transducer noise RMS",
              minimum=0.0),
        Param("sensors.acc_range_g", 5.0, "g", "accelerometer range (±) for the A/D quantisation",
              minimum=0.01),
        Param("sensors.adc_bits", 16, "bit", "A/D resolution over each sensor's range",
              minimum=8, maximum=32),
    ]
    if force_channel:
        c = force_channel
        out += [
            Param(f"{c}.piston_area", 1.2e-3, "m²", "force actuator piston area (chamber "
                  "volume 4β_eA²/k_h from the file's k_h)", minimum=1e-7),
            Param(f"{c}.rated_flow", 6.0e-4, "m³/s", "force actuator servo-valve rated flow",
                  minimum=1e-8),
            Param(f"{c}.stroke", 0.15, "m", "force actuator stroke (±)", minimum=1e-4),
            Param(f"{c}.leakage", 1.0e-12, "m³/(s·Pa)", "force actuator leakage coefficient",
                  minimum=0.0),
            Param(f"{c}.bandwidth_hz", 20.0, "Hz", "force loop corner ω_f/2π for a rigid "
                  "reaction (vlab.controllers.effective_force)", minimum=0.1),
            Param(f"{c}.velocity_compensation", 1.0, "-", "fraction κ of the natural velocity "
                  "feedback cancelled from the measured piston velocity (0: plain force loop)",
                  minimum=0.0, maximum=1.5),
            Param(f"{c}.valve_lead", True, "-", "add τ_v·(floor acceleration) to the "
                  "compensating velocity (cancels the spool lag's effect on it)"),
        ]
    out.append(Param("specimen.file", "", "-", "the specimen's MJCF file (table, storeys, "
                     "actuators, sensors)"))
    return tuple(out)


@dataclass(frozen=True)
class ShakeTableConfig:
    """What a shake-table lab file says, checked (MJCF names are checked by :mod:`.specimen`).

    Attributes
    ----------
    path : Path
        The lab file.
    specimen_path : Path
        The MJCF file.
    joints : tuple of str
        Physical storeys' slide joints, bottom up.
    accelerometers : tuple of str
        One MJCF accelerometer per physical floor.
    load_cell : str
        MJCF ``force`` sensor under the specimen.
    table : dict
        ``[table]`` names (:data:`TABLE_NAMES`).
    channel : dict or None
        ``[[channel]]`` names and ``load_cell_scale`` (:data:`CHANNEL_NAMES`), or None.
    substructure : LinearStructure or None
        The computed storeys (None: a conventional shake-table test).
    storey_k, storey_c : ndarray or None
        Storey stiffnesses (N/m) and dashpots (N·s/m) of a shear-building substructure.
    partition : str
        ``table``, ``force`` or ``unified``.
    dof : int
        ``table``: the substructure DOF under the specimen (0-based).
    values : dict
        ``{parameter key: value}`` the file sets (raw, parsed by the kind).
    unified : dict or None
        ``unified``: the storey's ``drift`` and ``shear`` sensors, ``shear_scale``
        and ``base_storeys`` (:func:`.unified.read_config`).
    lvdts : tuple of str
        MJCF jointpos sensors of the storey joints (empty: floors from the joints).
    daq : tuple of str
        The DAQ's channel order (empty: the kind's, :func:`.specimen.sensors`).
    achieved : str
        ``[table] achieved`` (:data:`ACHIEVED`).
    """

    path: Path
    specimen_path: Path
    joints: tuple
    accelerometers: tuple
    load_cell: str
    table: dict
    channel: Optional[dict]
    substructure: Optional[LinearStructure]
    storey_k: Optional[np.ndarray]
    storey_c: Optional[np.ndarray]
    partition: str
    dof: int
    values: dict
    unified: Optional[dict] = None
    lvdts: tuple = ()
    daq: tuple = ()
    achieved: str = "velocity"


def _names(fail, where: str, value: Any) -> tuple:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
        raise fail(f"{where} = {value!r}: expected a list of MJCF names (strings), bottom up")
    return tuple(value)


def read_config(path: Path, doc: dict) -> ShakeTableConfig:
    """Check a parsed shake-table lab file and return what it says.

    Parameters
    ----------
    path : Path
        The lab file.
    doc : dict
        Its parsed TOML.

    Raises
    ------
    InputError
        One line naming the file, table, key, value and what is allowed.
    """
    from vlab.labfile import _fail, _string
    fail = lambda what: _fail(path, what)  # noqa: E731
    for name in doc:
        if name not in TABLES:
            raise fail(f"[{name}]: unknown table for kind = \"shake-table\"; allowed: "
                       f"{', '.join(TABLES)}")
    tables: dict[str, Any] = {}
    for name, allowed in TABLES.items():
        t = doc.get(name, [] if name == "channel" else {})
        if name == "channel":
            if isinstance(t, dict):
                t = [t]
            if not isinstance(t, list) or not all(isinstance(c, dict) for c in t):
                raise fail(f"channel = {t!r}: expected [[channel]] tables")
            if len(t) > 1:
                raise fail(f"[[channel]]: {len(t)} channels; a shake-table lab takes at most one "
                           f"(the force actuator at the specimen's top)")
            for c in t:
                for key in c:
                    if key not in allowed:
                        raise fail(f"[[channel]] {key}: unknown key; allowed: "
                                   f"{', '.join(sorted(allowed))}")
            tables[name] = t
            continue
        if not isinstance(t, dict):
            raise fail(f"{name} = {t!r}: expected a table [{name}]")
        for key in t if allowed is not None else ():
            if key not in allowed:
                raise fail(f"[{name}] {key}: unknown key; allowed: {', '.join(sorted(allowed))}")
        tables[name] = t
    spec_t = tables["specimen"]
    for key in ("file", "joints"):
        if key not in spec_t:
            raise fail(f"[specimen] {key} is missing (the MJCF file, and the physical storeys' "
                       f"slide joints bottom up)")
    from vlab.labfile import specimen_path as checked_path
    specimen_path = checked_path(path, "file", spec_t["file"])
    # [] : a specimen whose outputs a seed analysis names (its own MJCF body tree on the table)
    joints = (() if spec_t["joints"] == [] else
              _names(fail, "[specimen] joints", spec_t["joints"]))
    accs = (_names(fail, "[specimen] accelerometers", spec_t["accelerometers"])
            if spec_t.get("accelerometers", []) else tuple(f"floor{i + 1}_acc" for i in range(len(joints))))
    if len(accs) != len(joints):
        raise fail(f"[specimen] accelerometers: {len(accs)} names; expected {len(joints)} (one per "
                   f"physical floor, as [specimen] joints)")
    load_cell = _string(path, "specimen", "load_cell", spec_t.get("load_cell", "load_cell"))
    lvdts = _names(fail, "[specimen] lvdts", spec_t["lvdts"]) if "lvdts" in spec_t else ()
    if lvdts and len(lvdts) != len(joints):
        raise fail(f"[specimen] lvdts: {len(lvdts)} names; expected {len(joints)} (one per "
                   f"physical storey joint, as [specimen] joints)")
    daq = _names(fail, "[specimen] daq", spec_t["daq"]) if "daq" in spec_t else ()
    achieved = tables["table"].get("achieved", "velocity")
    if achieved not in ACHIEVED:
        raise fail(f"[table] achieved = {achieved!r}: expected one of {', '.join(ACHIEVED)} "
                   f"(the table acceleration the reference runs on)")
    values: dict[str, Any] = {}
    table_t = tables["table"]
    names = {k: _string(path, "table", k, table_t.get(k, v)) for k, v in TABLE_NAMES.items()}
    for key in TABLE_SETTINGS:
        if key in table_t:
            values[f"table.{key}"] = ("table", key, table_t[key])
    channel = None
    if tables["channel"]:
        c = tables["channel"][0]
        channel = {}
        for k, v in CHANNEL_NAMES.items():
            if k == "velocity" and c.get(k) == "":
                channel[k] = ""      # no velocity sensor (checked against the controller)
            elif k in c or v:
                channel[k] = _string(path, "[channel]", k, c.get(k, v))
            else:
                channel[k] = ""
        if c.get("tendon") and c.get("joint"):
            raise fail("[[channel]]: give tendon or joint (the actuator's transmission), not both")
        if channel["actuator"] == "table":
            raise fail("[[channel]] actuator = 'table': the table's own name; name the force "
                       "actuator otherwise (e.g. 'force')")
        scale = c.get("load_cell_scale", 1.0)
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or scale == 0:
            raise fail(f"[[channel]] load_cell_scale = {scale!r}: expected a non-zero number "
                       f"(N per unit of the MJCF sensor)")
        channel["load_cell_scale"] = float(scale)
        rng = c.get("load_cell_range", 0.0)
        if isinstance(rng, bool) or not isinstance(rng, (int, float)) or rng < 0:
            raise fail(f"[[channel]] load_cell_range = {rng!r}: expected a number ≥ 0 (N; 0: "
                       f"the actuator's force capacity)")
        channel["load_cell_range"] = float(rng)
        for key in CHANNEL_SETTINGS:
            if key in c:
                values[f"{channel['actuator']}.{key}"] = ("[channel]", key, c[key])
    part = tables["partition"]
    kind = part.get("type")
    if kind not in PARTITION_TYPES:
        raise fail(f"[partition] type = {kind!r}: expected one of {', '.join(PARTITION_TYPES)} "
                   f"('table': the table reproduces the ground (and a computed support's) motion; "
                   f"'force': computed storeys above, a force actuator at the specimen's top; "
                   f"'unified': one storey built, storeys below and above computed, mass and "
                   f"load splitting between the table and an actuator at its floor)")
    sub_t = tables["substructure"]
    sub = numerical_substructure(fail, sub_t) if sub_t else None
    k_s = c_s = None
    uni = None
    channel_t = tables["channel"][0] if tables["channel"] else {}
    if kind == "unified":
        uni = unified.read_config(path, spec_t, part, channel_t, channel, joints, sub_t, sub,
                                  values)
        k_s = np.array(sub_t["stiffnesses"], float)
        c_s = np.array(sub_t.get("dampings", [0.0] * len(k_s)), float)
    else:
        unified.reject_keys(fail, spec_t, part, channel_t)
    if kind == "force":
        if sub is None:
            raise fail("[substructure] is missing: partition type 'force' computes the storeys "
                       "above the specimen (masses, stiffnesses, dampings of a shear building)")
        if "masses" not in sub_t:
            raise fail("[substructure]: partition type 'force' needs a shear building (masses, "
                       "stiffnesses, dampings): its first storey's force is the actuator's target")
        if channel is None:
            raise fail("[[channel]] is missing: partition type 'force' needs the force actuator at "
                       "the specimen's top")
        k_s = np.array(sub_t["stiffnesses"], float)
        c_s = np.array(sub_t.get("dampings", [0.0] * len(k_s)), float)
    elif channel is not None and kind == "table":
        raise fail("[[channel]]: partition type 'table' drives the table only; remove the channel "
                   "or use type = 'force'")
    dof = 0
    if "dof" in part:
        if kind != "table" or sub is None:
            raise fail("[partition] dof: only for type 'table' with a [substructure] (the DOF "
                       "under the specimen)")
        d = part["dof"]
        n = sub.n_dof
        if isinstance(d, bool) or not isinstance(d, int) or not 1 <= d <= n:
            raise fail(f"[partition] dof = {d!r}: expected a whole number 1..{n} (the "
                       f"substructure's floor, or DOF, that carries the specimen)")
        dof = d - 1
    elif sub is not None:
        dof = sub.n_dof - 1
    if "integrator" in part:
        values["partition.integrator"] = ("partition", "integrator", part["integrator"])
    from vlab.labfile import flatten_parameters
    for key, v in flatten_parameters(path, tables["parameters"]).items():
        group, _, k = key.rpartition(".")
        values[key] = (f"parameters.{group}" if group else "parameters", k, v)
    return ShakeTableConfig(path=path, specimen_path=specimen_path, joints=joints,
                            accelerometers=accs, load_cell=load_cell, table=names, channel=channel,
                            substructure=sub, storey_k=k_s, storey_c=c_s, partition=kind, dof=dof,
                            values=values, unified=uni, lvdts=lvdts, daq=daq, achieved=achieved)
