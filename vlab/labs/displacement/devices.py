"""Devices of a displacement lab's specimen: the ``[[device]]`` tables and what a run builds of them.

A lab file may put control devices on its specimen, one ``[[device]]`` table
each::

    [[device]]
    name = "damper1"              # the report's name (default damper1, damper2 …)
    type = "mr-damper"            # the device (vlab.devices.mr_damper; the only type so far)
    joint = "storey1"             # its stroke: a slide joint of the MJCF, or
    # tendon = "drift2"           # a fixed tendon (e.g. floor 2 − floor 1: a brace between floors)
    law = "passive-on"            # passive-off (0 V), passive-on (command_v held),
                                  # clipped-optimal, overdriven-clipped-optimal, or MODULE:NAME
    command_v = 2.5               # V: passive-on's command (default 2.5, the seed's maximum)
    force_noise = 5.0             # N: RMS noise of its load cell (default 0), and of its
    current_noise = 0.01          # A: current monitor: what the laws see
    [device.model]                # optional: Spencer's parameters (SpencerParameters, SI units)
    c1_b = 15.0e6
    [device.driver]               # optional: the current driver and coil (CurrentDriver)
    time_constant_s = 0.01

The device's force ``F`` resists the velocity of its coordinate (generalised
force ``−cᵢ F`` on the joints of the coordinate ``Σ cᵢ qᵢ``). The actuators
feel it through the specimen: the oil columns' load cells (realistic) or the
inverse dynamics plus the devices' forces (``--ideal``, pure delay). The
record gets ``D.stroke``, ``D.velocity``, ``D.force``, ``D.command_v``,
``D.current``, ``D.desired`` and the transducers' ``D.force_measured`` and
``D.current_measured`` per device (their noise drawn after the loading
system's own sensors'; none with ``--ideal``). The kind's linear reference
leaves the devices out (the report says so).

The clipped-optimal laws (:mod:`vlab.devices.damper_control`; one commands
every device) decide on an LQG regulator designed on the kind's whole
structure (numerical substructure plus the specimen's linear model, devices
removed; the devices' forces placed through their coordinates), fed each step
with the computed absolute floor accelerations (the numerical substructure's
committed ``a + ι ü_g``), the devices' forces and currents; its settings are
the ``[device_law]`` table (:data:`DEVICE_LAW_KEYS`: ``q_acc`` per (m/s²)²
with forces in ``force_unit_n``, ``v_max``, ``v_overdrive``, ``v_backdrive``
V, ``ground_rms`` m/s², ``sensor_noise`` m/s², ``acc_filter_hz``).

A law ``MODULE:NAME`` is a class on the Python path, made with no arguments;
``reset(names)`` (optional) gets the devices' names, and each control step
``step(t, stroke, velocity, force, volts)`` reads the devices' last strokes
(m), velocities (m/s) and measured forces (N) and writes their commands (V) into
``volts``, in place. It is called from the compiled blocks too (once per
step, :mod:`vlab.controllers.kernel`).

Everything the loops run is :mod:`vlab.devices.kernel`'s (:class:`~vlab.devices.kernel.DeviceSet`).
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from vlab.controllers.kernel import PythonCompensator, take_failure
from vlab.controllers.user import ControllerError
from vlab.devices.damper_control import (AccelerationPrefilter, ControlledStructure, PassiveLaw,
                                         design_lqg_regulator, make_damper_law)
from vlab.devices.kernel import (DEVICE_COLUMNS, DeviceSet, devices_command, devices_measure,
                                 devices_prescribed, devices_record, devices_sense,
                                 devices_substeps)
from vlab.devices.mr_damper import N_STATE, CurrentDriver, MRDamper, SpencerParameters
from vlab.errors import InputError
from vlab.specimen import DivergenceError

from .specimen import ChannelSpecimen, PrescribedSpecimen

__all__ = ["DEVICE_KEYS", "DEVICE_TYPES", "DEVICE_LAWS", "DeviceSpec", "read_devices",
           "check_devices", "LabDevices", "DeviceChannelSpecimen", "DevicePrescribedSpecimen"]

#: the keys of a ``[[device]]`` table
DEVICE_KEYS = ("name", "type", "joint", "tendon", "law", "command_v", "force_noise",
               "current_noise", "model", "driver")
#: device types
DEVICE_TYPES = ("mr-damper",)
#: the built-in constant laws
DEVICE_LAWS = ("passive-off", "passive-on")
#: the built-in laws on a regulator of the whole structure (one commands every device)
REGULATED_LAWS = ("clipped-optimal", "overdriven-clipped-optimal")
#: the keys of ``[device_law]`` (the regulated laws' settings) and their defaults
DEVICE_LAW_KEYS = {"q_acc": 1.0e5, "force_unit_n": 1.0e3, "v_max": 2.5, "v_overdrive": 7.5,
                   "v_backdrive": -7.5, "ground_rms": 1.0, "sensor_noise": 0.05,
                   "acc_filter_hz": 0.0}


@dataclass(frozen=True)
class DeviceSpec:
    """One ``[[device]]`` table, read and checked (its coordinate is checked on the MJCF).

    Attributes
    ----------
    name : str
    coordinate : str
        The MJCF joint or fixed tendon of its stroke.
    is_tendon : bool
    law : str
        ``passive-off``, ``passive-on`` or ``MODULE:NAME``.
    command_v : float
        passive-on's command, V.
    params : SpencerParameters
    driver : CurrentDriver
    table : str
        Where it was declared (for messages).
    force_noise, current_noise : float
        RMS noise of its load cell (N) and current monitor (A).
    """

    name: str
    coordinate: str
    is_tendon: bool
    law: str
    command_v: float
    params: SpencerParameters
    driver: CurrentDriver
    table: str
    force_noise: float = 0.0
    current_noise: float = 0.0


def _number_table(fail, where: str, key: str, value, cls):
    """A dataclass of ``cls`` with the table's numbers replacing its defaults."""
    fields = {f.name for f in dataclasses.fields(cls)}
    if not isinstance(value, dict):
        raise fail(f"{where} {key} = {value!r}: expected a table [device.{key}] of numbers")
    for k, v in value.items():
        if k not in fields:
            raise fail(f"{where} {key}.{k}: unknown; allowed: {', '.join(sorted(fields))}")
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise fail(f"{where} {key}.{k} = {v!r}: expected a number (SI units)")
    try:
        return cls(**{k: float(v) for k, v in value.items()})
    except InputError as exc:
        raise fail(f"{where} {key}: {exc}") from None


def read_devices(fail, doc: dict) -> tuple[DeviceSpec, ...]:
    """The ``[[device]]`` tables of a lab file (none: an empty tuple).

    Parameters
    ----------
    fail : callable
        ``fail(message) -> InputError`` naming the lab file.
    doc : dict
        The parsed lab file.
    """
    raw = doc.get("device")
    if raw is None:
        return ()
    if not isinstance(raw, list) or not raw or not all(isinstance(t, dict) for t in raw):
        raise fail(f"device = {raw!r}: expected one or more [[device]] tables")
    out: list[DeviceSpec] = []
    for i, t in enumerate(raw):
        name = t.get("name", f"damper{i + 1}")
        where = f"[[device]] {i + 1}"
        if not isinstance(name, str) or not name.strip() or not all(c.isalnum() or c in "_-"
                                                                   for c in name):
            raise fail(f"{where} name = {name!r}: expected a non-empty name of letters, digits, "
                       f"'_' or '-' (the report's device name)")
        where = f"[[device]] {name}"
        for key in t:
            if key not in DEVICE_KEYS:
                raise fail(f"{where} {key}: unknown key; allowed: {', '.join(DEVICE_KEYS)}")
        if any(d.name == name for d in out):
            raise fail(f"{where} name = {name!r}: two devices have this name; each needs its own")
        typ = t.get("type", "mr-damper")
        if typ not in DEVICE_TYPES:
            raise fail(f"{where} type = {typ!r}: unknown; allowed: {', '.join(DEVICE_TYPES)}")
        if ("joint" in t) == ("tendon" in t):
            raise fail(f"{where}: give joint (a slide joint of the specimen) or tendon (a fixed "
                       f"tendon): the device's stroke, exactly one of them")
        kind = "tendon" if "tendon" in t else "joint"
        coord = t[kind]
        if not isinstance(coord, str) or not coord.strip():
            raise fail(f"{where} {kind} = {coord!r}: expected a non-empty string (a {kind} of "
                       f"the specimen file)")
        law = t.get("law", "passive-off")
        if not isinstance(law, str) or (law not in DEVICE_LAWS + REGULATED_LAWS and (
                law.count(":") != 1 or not all(law.split(":")))):
            raise fail(f"{where} law = {law!r}: unknown; allowed: "
                       f"{', '.join(DEVICE_LAWS + REGULATED_LAWS)} or MODULE:NAME (a law class "
                       f"on the Python path)")
        volts = t.get("command_v", 2.5)
        if isinstance(volts, bool) or not isinstance(volts, (int, float)) or not volts >= 0:
            raise fail(f"{where} command_v = {volts!r}: expected a number of volts >= 0 "
                       f"(passive-on's command)")
        noise = []
        for key, unit in (("force_noise", "N"), ("current_noise", "A")):
            v = t.get(key, 0.0)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0:
                raise fail(f"{where} {key} = {v!r}: expected a number of {unit} >= 0 (the RMS "
                           f"noise of the damper's {'load cell' if unit == 'N' else 'current monitor'})")
            noise.append(float(v))
        params = _number_table(fail, where, "model", t.get("model", {}), SpencerParameters)
        driver = _number_table(fail, where, "driver", t.get("driver", {}), CurrentDriver)
        out.append(DeviceSpec(name, coord, kind == "tendon", law, float(volts), params, driver,
                              where, *noise))
    laws = {d.law for d in out}
    shared = laws - set(DEVICE_LAWS)
    if shared and len(laws) > 1:
        raise fail(f"[[device]] law: {', '.join(sorted(shared))} commands every device (one "
                   f"regulator or Python law for all); found {', '.join(sorted(laws))}")
    return tuple(out)


def device_params(devices) -> tuple:
    """The ``--set`` parameters of the devices: ``device.NAME.law`` and ``device.NAME.command_v``.

    Parameters
    ----------
    devices : sequence of DeviceSpec
    """
    from vlab.params import Param
    out = []
    for d in devices:
        laws = DEVICE_LAWS + REGULATED_LAWS + ((d.law,) if d.law not in DEVICE_LAWS + REGULATED_LAWS
                                               else ())
        out += [Param(f"device.{d.name}.law", d.law, "-", f"command law of MR damper {d.name}",
                      choices=laws),
                Param(f"device.{d.name}.command_v", d.command_v, "V",
                      f"passive-on command of MR damper {d.name}", minimum=0.0, maximum=10.0),
                Param(f"device.{d.name}.force_noise", d.force_noise, "N",
                      f"load-cell noise RMS of MR damper {d.name}", minimum=0.0),
                Param(f"device.{d.name}.current_noise", d.current_noise, "A",
                      f"current-monitor noise RMS of MR damper {d.name}", minimum=0.0)]
    return tuple(out)


def run_devices(devices, p) -> tuple:
    """The devices with a run's ``--set`` values (:func:`device_params`); InputError if the laws mix.

    Parameters
    ----------
    devices : sequence of DeviceSpec
    p : ParamSet
    """
    out = tuple(dataclasses.replace(d, law=p[f"device.{d.name}.law"],
                                    command_v=float(p[f"device.{d.name}.command_v"]),
                                    force_noise=float(p[f"device.{d.name}.force_noise"]),
                                    current_noise=float(p[f"device.{d.name}.current_noise"]))
                for d in devices)
    laws = {d.law for d in out}
    shared = laws - set(DEVICE_LAWS)
    if shared and len(laws) > 1:
        raise InputError(f"device.*.law: {', '.join(sorted(shared))} commands every device (one "
                         f"regulator or Python law for all); found {', '.join(sorted(laws))}")
    return out


def read_device_law(fail, doc: dict) -> dict:
    """The ``[device_law]`` settings of the regulated laws (defaults: :data:`DEVICE_LAW_KEYS`).

    Parameters
    ----------
    fail : callable
        ``fail(message) -> InputError`` naming the lab file.
    doc : dict
        The parsed lab file.
    """
    t = doc.get("device_law", {})
    if not isinstance(t, dict):
        raise fail(f"device_law = {t!r}: expected a table [device_law]")
    out = dict(DEVICE_LAW_KEYS)
    for k, v in t.items():
        if k not in DEVICE_LAW_KEYS:
            raise fail(f"[device_law] {k}: unknown key; allowed: {', '.join(DEVICE_LAW_KEYS)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise fail(f"[device_law] {k} = {v!r}: expected a number (SI units)")
        out[k] = float(v)
    for k in ("q_acc", "force_unit_n", "ground_rms", "sensor_noise"):
        if not out[k] > 0:
            raise fail(f"[device_law] {k} = {out[k]!r}: expected a number > 0")
    if out["acc_filter_hz"] < 0:
        raise fail(f"[device_law] acc_filter_hz = {out['acc_filter_hz']!r} Hz: expected >= 0 "
                   f"(0: no filter)")
    return out


@dataclass(frozen=True)
class LawDesign:
    """What a regulated law is designed on: the whole structure, devices removed.

    Attributes
    ----------
    whole : LinearStructure
        Numerical substructure plus the specimen at the interface DOFs.
    dofs : tuple of int
        Each interface coordinate's DOF of the numerical substructure.
    dt : float
        Loop step, s.
    settings : dict
        ``[device_law]`` (:func:`read_device_law`).
    """

    whole: object
    dofs: tuple
    dt: float
    settings: dict


def _terms(model: mujoco.MjModel, d: DeviceSpec, src: str) -> list[tuple[int, float]]:
    """The device's coordinate as ``[(joint id, coefficient)]`` (InputError if not in the file)."""
    if d.is_tendon:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, d.coordinate)
        if i < 0:
            raise InputError(f"{src}: no tendon named {d.coordinate!r} ({d.table} tendon)")
        adr, num = int(model.tendon_adr[i]), int(model.tendon_num[i])
        if any(int(model.wrap_type[w]) != int(mujoco.mjtWrap.mjWRAP_JOINT)
               for w in range(adr, adr + num)):
            raise InputError(f"{src}: tendon {d.coordinate!r} ({d.table} tendon) is not a fixed "
                             f"tendon; expected <fixed> over slide joints")
        terms = [(int(model.wrap_objid[w]), float(model.wrap_prm[w])) for w in range(adr, adr + num)]
    else:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, d.coordinate)
        if j < 0:
            raise InputError(f"{src}: no joint named {d.coordinate!r} ({d.table} joint)")
        terms = [(j, 1.0)]
    for j, _ in terms:
        if int(model.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_SLIDE):
            raise InputError(f"{src}: joint {model.joint(j).name!r} of {d.table} is not a slide "
                             f"joint; a damper's stroke is a length (slide joints, fixed tendons)")
    return terms


def check_devices(model: mujoco.MjModel, devices, src: str) -> None:
    """Raise InputError unless every device's coordinate is a slide joint or fixed tendon of the file.

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled specimen.
    devices : sequence of DeviceSpec
    src : str
        The file, for messages.
    """
    for d in devices:
        _terms(model, d, src)


def _law(spec: str):
    module, name = spec.split(":")
    allowed = "MODULE:NAME of a device law class (step(t, stroke, velocity, force, volts))"
    try:
        cls = vars(importlib.import_module(module)).get(name)
    except ImportError as exc:
        raise InputError(f"[[device]] law = {spec!r}: cannot import {module!r} ({exc}); expected "
                         f"{allowed}") from None
    if not isinstance(cls, type) or not callable(getattr(cls, "step", None)):
        raise InputError(f"[[device]] law = {spec!r}: {name!r} is not a class with a step method "
                         f"in {module!r}; expected {allowed}")
    return cls()


def devices_note(devices, on: bool) -> str:
    """What an analysis of a lab with devices assumes of them ("" without devices).

    Parameters
    ----------
    devices : sequence of DeviceSpec
    on : bool
        The analysis runs the specimen with its devices (loop measurements:
        passive and Python laws as given, regulated laws at 0 V) rather than
        its linear model without them.
    """
    if not devices:
        return ""
    names = ", ".join(d.name for d in devices)
    if on:
        return (f"; the specimen's MR dampers ({names}) on, passive and Python laws as given, "
                f"regulated laws at 0 V (no numerical substructure)")
    return f"; the specimen's MR dampers ({names}) left out of the linear model"


class _GuardedLaw:
    """A Python law called on the devices' arrays; its failures name the law and the time."""

    def __init__(self, law, spec: str, arrays: tuple):
        self.law, self.spec, self.arrays = law, spec, arrays
        self.volts = arrays[3]

    def step(self, t: float) -> None:
        try:
            self.law.step(t, *self.arrays)
        except Exception as exc:  # noqa: BLE001 - reported as the loop's reason
            raise ControllerError(f"device law {self.spec!r} raised at t={t:.3f} s: "
                                  f"{type(exc).__name__}: {exc}") from exc
        if not math.isfinite(float(self.volts.sum())):     # NaN or ±inf in any (no allocation)
            raise ControllerError(f"device law {self.spec!r} commanded {self.volts.tolist()} V "
                                  f"at t={t:.3f} s; expected finite volts")


class LabDevices:
    """The devices of one run: their MR dampers, law and :class:`~vlab.devices.kernel.DeviceSet`.

    Parameters
    ----------
    specs : sequence of DeviceSpec
    model : mujoco.MjModel
        The compiled specimen the run steps.
    joints : sequence of str
        The specimen's joints in the order of ``T``'s columns.
    T : ndarray
        ``x = T q`` (interface coordinates from joint coordinates).
    substep_s : float
        MuJoCo's physics step (the forward-dynamics path), s.
    design : LawDesign, optional
        Needed by the regulated laws (clipped-optimal, overdriven clipped-optimal).
    """

    def __init__(self, specs, model: mujoco.MjModel, joints, T: np.ndarray, substep_s: float,
                 design: "LawDesign | None" = None):
        self.specs = tuple(specs)
        self.names = tuple(d.name for d in self.specs)
        n = len(self.specs)
        self.dampers = [MRDamper(d.params, d.driver) for d in self.specs]
        states = np.zeros((n, N_STATE))
        for j, dm in enumerate(self.dampers):
            dm.bind_state(states[j])
        consts = np.ascontiguousarray([dm.const for dm in self.dampers], dtype=float)
        ptr, qadr, dofadr, coef = [0], [], [], []
        col = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, jn): k
               for k, jn in enumerate(joints)}
        tinv_t = np.linalg.inv(np.asarray(T, float)).T
        rows = np.zeros((n, len(joints)))
        for j, d in enumerate(self.specs):
            c_joint = np.zeros(len(joints))
            for jid, c in _terms(model, d, "specimen file"):
                qadr.append(int(model.jnt_qposadr[jid]))
                dofadr.append(int(model.jnt_dofadr[jid]))
                coef.append(c)
                c_joint[col[jid]] += c
            ptr.append(len(coef))
            rows[j] = tinv_t @ c_joint          # stroke r·x and force r·F (r = T⁻ᵀ c)
        z = lambda: np.zeros(n)  # noqa: E731
        self.law = None
        slot = -1
        command_v = z()
        stroke, velocity, force, force_measured = z(), z(), z(), z()
        python_laws = {d.law for d in self.specs
                       if d.law not in DEVICE_LAWS and d.law not in REGULATED_LAWS}
        regulated = self.specs[0].law if self.specs[0].law in REGULATED_LAWS else None
        law_kernel, n_floors = PassiveLaw(0.0).kernel, 0
        if regulated:
            if design is None:
                raise InputError(f"[[device]] law = {regulated!r}: needs the whole structure "
                                 f"(this loading system has none)")
            self.law = _regulated_law(regulated, rows, design)
            law_kernel = self.law.kernel
            n_floors = design.whole.n_dof
        #: the regulated law's name (None: none); it commands the devices once connected to a
        #: partition (:meth:`connect`), 0 V until then (a loop measurement without the test)
        self.regulated = regulated
        #: the floors' ground influence and accelerations the regulated law sees
        self._iota = (np.asarray(design.whole.iota, float).copy() if regulated
                      else np.zeros(0))
        if python_laws:
            if len(python_laws) > 1 or any(d.law in DEVICE_LAWS for d in self.specs):
                raise InputError(f"[[device]] law: one Python law commands every device; found "
                                 f"{', '.join(sorted({d.law for d in self.specs}))}")
            spec = python_laws.pop()
            law = _law(spec)
            if callable(getattr(law, "reset", None)):
                law.reset(self.names)
            self.law = _GuardedLaw(law, spec, (stroke, velocity, force_measured, command_v))
            self._registered = PythonCompensator(self.law)
            slot = self._registered.slot
        law_volts = np.array([d.command_v if d.law == "passive-on" else 0.0 for d in self.specs])
        self.kernel = DeviceSet(states, consts, np.array(ptr, dtype=np.int64),
                                np.array(qadr, dtype=np.int64), np.array(dofadr, dtype=np.int64),
                                np.array(coef, dtype=float), np.ascontiguousarray(rows),
                                law_volts, int(slot), False, law_kernel,
                                np.zeros(n_floors), np.zeros(1), self._iota, np.zeros(n_floors),
                                z(), command_v, stroke, velocity, force, z(), z(),
                                np.zeros(len(DEVICE_COLUMNS) * n, dtype=np.int64),
                                float(substep_s), force_measured, z(), np.zeros((0, n, 2)))

    def use_law(self, law, n_floors: int) -> None:
        """Command every device by a regulated law a seed analysis made (its ``kernel``, ``reset``).

        The law sees the computed absolute accelerations of ``n_floors`` floors
        (ground influence 1) once connected to a partition (:meth:`connect`).

        Parameters
        ----------
        law : object
            E.g. :func:`vlab.devices.damper_control.make_damper_law`'s.
        n_floors : int
        """
        law.reset()
        self.law = law
        self.regulated = getattr(law, "name", "seed")
        self._iota = np.ones(n_floors)
        self.kernel = self.kernel._replace(law=law.kernel, iota=self._iota,
                                           integ_a=np.zeros(n_floors), acc_abs=np.zeros(n_floors))

    def draw_noise(self, rng: np.random.Generator, n_steps: int) -> None:
        """Draw the load cells' and current monitors' noise of a run (none if every RMS is 0).

        Drawn after the loading system's own sensors (one array, steps × devices × 2).

        Parameters
        ----------
        rng : numpy.random.Generator
        n_steps : int
        """
        sig = np.array([[d.force_noise, d.current_noise] for d in self.specs])
        if np.any(sig > 0):
            noise = rng.standard_normal((n_steps + 2, len(self.specs), 2)) * sig
            self.kernel = self.kernel._replace(noise=noise)

    def sense(self, n: int) -> None:
        """Step 7: the load cells and current monitors at the end of step ``n``."""
        devices_sense(self.kernel, n)

    def connect(self, partition) -> None:
        """A regulated law's inputs: the partition's integrator accelerations and ground motion.

        Until connected (``vlab identify``'s and ``vlab stability``'s loop runs, no
        numerical substructure) a regulated law's devices hold 0 V.

        Parameters
        ----------
        partition : DisplacementInterfacePartition or MultiActuatorPartition
        """
        if self.regulated:
            self.kernel = self.kernel._replace(regulated=True, integ_a=partition.integrator.a,
                                               ground=partition.ground_acc)

    def columns(self) -> list[str]:
        """The devices' record columns (:data:`~vlab.devices.kernel.DEVICE_COLUMNS` per device)."""
        return [f"{nm}.{q}" for nm in self.names for q in DEVICE_COLUMNS]

    def bind(self, columns: np.ndarray) -> None:
        """The record columns of :meth:`columns`, looked up by the loading system."""
        self.kernel.columns[:] = columns

    def command(self, n: int, t: float) -> None:
        """Step 4: the law's commands held on the drivers (ControllerError: a Python law failed)."""
        if not devices_command(self.kernel, n, t):
            raise ControllerError(take_failure(t))

    def record(self, row: np.ndarray) -> None:
        """Step 9: the devices' columns."""
        devices_record(self.kernel, row)


def _regulated_law(name: str, rows: np.ndarray, design: LawDesign):
    """The clipped-optimal law ``name`` on an LQG regulator of the whole structure.

    The control force of device ``j`` on the structure is ``−F_j`` along its
    coordinate: on the DOF of interface coordinate ``i``, ``rows[j, i]`` per
    unit (``Γ``); the regulated and measured outputs are every floor's
    absolute acceleration (:func:`vlab.devices.damper_control.design_lqg_regulator`).
    """
    w, st = design.whole, design.settings
    gamma = np.zeros((w.n_dof, rows.shape[0]))
    for i, dof in enumerate(design.dofs):
        gamma[dof] += rows[:, i]
    model = ControlledStructure(np.asarray(w.M, float), np.asarray(w.C, float),
                                np.asarray(w.K, float), np.asarray(w.iota, float), gamma,
                                tuple(range(w.n_dof)))
    reg = design_lqg_regulator(model, design.dt, st["q_acc"], force_unit_n=st["force_unit_n"],
                               ground_rms=st["ground_rms"], sensor_noise=st["sensor_noise"])
    pre = (AccelerationPrefilter(w.n_dof, st["acc_filter_hz"], design.dt)
           if st["acc_filter_hz"] > 0 else None)
    law = make_damper_law(name, reg, st["v_max"], st["v_overdrive"], st["v_backdrive"],
                          prefilter=pre)
    law.reset()
    return law


class DeviceChannelSpecimen(ChannelSpecimen):
    """A :class:`~.specimen.ChannelSpecimen` whose physics substeps carry its devices' forces.

    Parameters
    ----------
    spec, dt, dtp, integrator, aliases
        As for :class:`~.specimen.ChannelSpecimen`.
    devices : sequence of DeviceSpec
    joints, T
        The interface transform (:func:`~.specimen.interface_transform`).
    design : LawDesign, optional
        For a regulated law.
    """

    def __init__(self, spec, dt: float, dtp: float, integrator: str, aliases: dict, devices,
                 joints, T, design=None, law=None, n_floors: int = 0):
        super().__init__(spec, dt, dtp, integrator, aliases)
        if law is not None:
            devices = tuple(dataclasses.replace(d, law="passive-off") for d in devices)
        self.devices = LabDevices(devices, self.model, joints, T, dt / self.nsub,
                                  None if law is not None else design)
        if law is not None:
            self.devices.use_law(law, n_floors)
        self.qfrc = self.data.qfrc_applied

    def advance(self) -> None:
        """One control step of substeps with the devices (:func:`~vlab.devices.kernel.devices_substeps`)."""
        if not devices_substeps(self.kernel, self.devices.kernel, self.qfrc):
            raise DivergenceError(self.divergence_message())

    def sense(self) -> None:
        """MuJoCo's sensors, then the devices' strokes, velocities and forces."""
        super().sense()
        devices_measure(self.devices.kernel, self.data.qpos, self.data.qvel)


class DevicePrescribedSpecimen(PrescribedSpecimen):
    """A :class:`~.specimen.PrescribedSpecimen` whose interface forces include its devices'.

    Parameters
    ----------
    spec, dt, joints, T, n_steps, delay_s
        As for :class:`~.specimen.PrescribedSpecimen`.
    devices : sequence of DeviceSpec
    design : LawDesign, optional
        For a regulated law.
    """

    def __init__(self, spec, dt: float, joints, T, n_steps: int, delay_s: float, devices,
                 design=None):
        super().__init__(spec, dt, joints, T, n_steps, delay_s)
        self.devices = LabDevices(devices, self.model, joints, T, dt, design)

    def advance(self) -> None:
        """The imposed motion and inverse dynamics, then the devices over the step."""
        super().advance()
        devices_prescribed(self.devices.kernel, self.x, self.v, self.force, self.dt)
