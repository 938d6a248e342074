"""A lab of the generic ``displacement`` kind: a lab file and an MJCF, no Python.

The numerical substructure (matrices, or a shear building) is given in the lab
file; the physical specimen is an MJCF file whose slide (or hinge) joint
``[specimen] joint`` sits at one DOF of the structure, ``[partition] dof``.
One servo-hydraulic actuator — the MJCF actuator ``[specimen] actuator``, an
oil column (``dyntype="integrator"``, ``gainprm = k_h``, ``biasprm = 0 -k_h``)
— imposes that DOF's displacement on the specimen; the measured force goes
back into the numerical equation (:class:`~vlab.hybrid.benchmark_partition.
DisplacementInterfacePartition`).

The reference simulation is the whole structure: the numerical part plus the
specimen linearised *from its MJCF* at its DOF — its joint-space mass
(``mj_fullM``), joint stiffness and damping — so an edit of the specimen file
changes both halves alike.

Loading system: realistic, a proportional servo-controller (``actuator.kp``)
on a servo-valve (:class:`~vlab.loading.hydraulics.ServoValve`) driving the
file's oil column, LVDT and load cell with noise and quantisation, stroke,
velocity and force interlocks; ideal (``--ideal``), the joint follows the
target exactly (prescribed motion) and the force is MuJoCo's inverse dynamics
of the specimen (``mj_inverse``).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from scipy import linalg

from vlab import mjcf
from vlab.controllers.base import Compensator, PlantModel
from vlab.errors import InputError
from vlab.hybrid.benchmark_partition import DisplacementInterfacePartition
from vlab.hybrid.integrators import INTEGRATORS, make_integrator
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure, shear_building
from vlab.linearisation import linearise
from vlab.loading.hydraulics import HydraulicActuatorSpec, ServoValve
from vlab.loading.interlocks import ActuatorInterlocks
from vlab.loading.sensors import Sensor, SensorArray
from vlab.labs.kind import LabKind
from vlab.params import Param, ParamSet
from vlab.record import WritesColumns
from vlab.specimen import Specimen

#: the tables of a displacement lab file and the keys each may hold (None: parameters)
TABLES = {"lab": {"kind", "name", "title", "source"},
          "specimen": {"file", "joint", "actuator"},
          "substructure": {"masses", "stiffnesses", "dampings", "mass", "damping", "stiffness",
                           "ground_influence"},
          "partition": {"dof", "integrator"},
          "motion": {"default", "pga_g"},
          "compensation": {"default"},
          "parameters": None}


def _params() -> tuple[Param, ...]:
    return (
        Param("loop.rate_hz", 1000.0, "Hz", "control (loop) rate", minimum=100.0, maximum=20000.0),
        Param("loop.dt_physics_s", 0.0, "s", "MuJoCo physics step; must divide the control step "
              "(0: the specimen file's <option timestep>)", minimum=0.0),
        Param("partition.integrator", "central-difference", "-",
              "integrator of the numerical substructure", choices=tuple(INTEGRATORS)),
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
        Param("specimen.file", "", "-", "the specimen's MJCF file"),
    )


def _matrix(fail, key: str, value, n: int | None) -> np.ndarray:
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


def _vector(fail, key: str, value, n: int | None, positive: bool) -> np.ndarray:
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


class GenericDisplacementLab(LabKind):
    """A displacement-partition lab described by a lab file (the preset's ``kind``).

    Parameters
    ----------
    path : Path
        The lab file.
    doc : dict
        Its parsed TOML.
    """

    ACTUATORS = ("actuator",)

    def __init__(self, path: Path, doc: dict):
        from vlab.labfile import _fail, _string
        self.path = path
        fail = lambda what: _fail(path, what)  # noqa: E731
        for name in doc:
            if name not in TABLES:
                raise fail(f"[{name}]: unknown table for kind = \"displacement\"; allowed: "
                           f"{', '.join(TABLES)}")
        tables = {}
        for name, allowed in TABLES.items():
            t = doc.get(name, {})
            if not isinstance(t, dict):
                raise fail(f"{name} = {t!r}: expected a table [{name}]")
            for key in t if allowed is not None else ():
                if key not in allowed:
                    raise fail(f"[{name}] {key}: unknown key; allowed: {', '.join(sorted(allowed))}")
            tables[name] = t
        spec_t = tables["specimen"]
        for key in ("file", "joint"):
            if key not in spec_t:
                raise fail(f"[specimen] {key} is missing (the specimen's MJCF file and the joint "
                           f"the actuator drives)")
        self.specimen_path = (path.parent / _string(path, "specimen", "file", spec_t["file"])).resolve()
        if not self.specimen_path.is_file():
            raise fail(f"[specimen] file = {spec_t['file']!r}: no such file ({self.specimen_path})")
        self.joint = _string(path, "specimen", "joint", spec_t["joint"])
        self.actuator = _string(path, "specimen", "actuator", spec_t.get("actuator", "actuator"))
        self.numerical = numerical_substructure(fail, tables["substructure"])
        if not tables["substructure"]:
            raise fail("[substructure] is missing: the numerical part (masses and stiffnesses of "
                       "a shear building, or mass and stiffness matrices)")
        part = tables["partition"]
        n = self.numerical.n_dof
        dof = part.get("dof", 1)
        if isinstance(dof, bool) or not isinstance(dof, int) or not 1 <= dof <= n:
            raise fail(f"[partition] dof = {dof!r}: expected a whole number 1..{n} (the floor, or "
                       f"DOF, the actuator drives)")
        self.dof = dof - 1
        self.OUTPUTS = tuple(f"floor{i + 1}.{q}" for i in range(n) for q in ("disp", "abs_acc"))
        self.PARAMS = self._declare(fail, tables, part)
        # the specimen must be usable: its joint and actuator exist
        self.check_specimen(ParamSet(self.PARAMS))

    def _declare(self, fail, tables, part) -> tuple[Param, ...]:
        from vlab.labfile import _parse_param, flatten_parameters
        base = list(_params())
        values = flatten_parameters(self.path, tables["parameters"])
        if "integrator" in part:
            values["partition.integrator"] = part["integrator"]
        values["specimen.file"] = str(self.specimen_path)
        out = []
        for q in base:
            if q.key in values:
                v = values.pop(q.key)
                if q.key == "partition.integrator" and v not in q.choices:
                    raise fail(f"[partition] integrator = {v!r}: unknown; allowed: {', '.join(q.choices)}")
                q = Param(q.key, v if q.key == "specimen.file" else _parse_param(self.path, q, v),
                          q.unit, q.meaning, q.choices, q.minimum, q.maximum)
            out.append(q)
        if values:
            key = sorted(values)[0]
            table, _, k = key.rpartition(".")
            raise fail(f"[parameters{'.' + table if table else ''}] {k}: not a parameter of a "
                       f"displacement lab; allowed: {', '.join(q.key for q in base[:-1])}")
        return tuple(out)

    # ------------------------------------------------------------------ the specimen
    def build_physical(self, p: ParamSet, ideal: bool = False) -> mujoco.MjSpec:
        """The specimen file as it is (with the loop's physics step when it sets one).

        Parameters
        ----------
        p : ParamSet
        ideal : bool
            Unused: the ideal loading system prescribes the joint's motion on the same model.
        """
        spec = mjcf.load_spec(mjcf.specimen_file(p, ""))
        if p["loop.dt_physics_s"]:
            spec.option.timestep = p["loop.dt_physics_s"]
        return spec

    def check_specimen(self, p: ParamSet) -> None:
        """Raise InputError unless the file has the joint and the oil-column actuator.

        Parameters
        ----------
        p : ParamSet
        """
        model = self.build_physical(p).compile()
        src = f"specimen file {str(self.specimen_path)!r}"
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, self.joint)
        if j < 0 or int(model.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_SLIDE),
                                                   int(mujoco.mjtJoint.mjJNT_HINGE)):
            raise InputError(f"{src}: no slide or hinge joint named {self.joint!r} ([specimen] joint)")
        a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, self.actuator)
        if a < 0:
            raise InputError(f"{src}: no actuator named {self.actuator!r} ([specimen] actuator)")
        if (int(model.actuator_dyntype[a]) != int(mujoco.mjtDyn.mjDYN_INTEGRATOR)
                or not model.actuator_gainprm[a, 0] > 0
                or model.actuator_biasprm[a, 1] != -model.actuator_gainprm[a, 0]):
            raise InputError(f"{src}: actuator {self.actuator!r} is not an oil column; expected "
                             f"dyntype=\"integrator\" gainprm=\"k_h\" biastype=\"affine\" "
                             f"biasprm=\"0 -k_h\" with k_h > 0 (N/m)")
        if model.actuator_trnid[a, 0] != j:
            raise InputError(f"{src}: actuator {self.actuator!r} does not act on joint {self.joint!r}")

    def specimen_linear(self, p: ParamSet) -> tuple[float, float, float]:
        """The specimen at its DOF, from its MJCF: mass (kg), damping (N·s/m), stiffness (N/m).

        Parameters
        ----------
        p : ParamSet
        """
        m, c, k = linearise(self.build_physical(p).compile(), [self.joint])
        return float(m[0, 0]), float(c[0, 0]), float(k[0, 0])

    def whole_structure(self, p: ParamSet) -> LinearStructure:
        """Numerical substructure plus the specimen at its DOF (the reference structure).

        Parameters
        ----------
        p : ParamSet
        """
        m, c, k = self.specimen_linear(p)
        s = self.numerical
        M, C, K = (np.array(a, dtype=float) for a in (s.M, s.C, s.K))
        i = self.dof
        M[i, i] += m
        C[i, i] += c
        K[i, i] += k
        return LinearStructure(M, C, K, s.iota)

    def modes_hz(self, p: ParamSet) -> np.ndarray:
        """Undamped natural frequencies of the whole structure, Hz, ascending.

        Parameters
        ----------
        p : ParamSet
        """
        w = self.whole_structure(p)
        return np.sqrt(np.maximum(linalg.eigvalsh(w.K, w.M), 0.0)) / (2 * np.pi)

    # ------------------------------------------------------------------ the loop
    def loop_steps(self, p: ParamSet) -> tuple[float, float]:
        """Control step and physics step (by default the file's own timestep), s.

        Parameters
        ----------
        p : ParamSet
        """
        dt = 1.0 / p["loop.rate_hz"]
        dtp = p["loop.dt_physics_s"] or float(mjcf.load_spec(mjcf.specimen_file(p, "")).option.timestep)
        return dt, dtp

    def actuator_specs(self, p: ParamSet) -> tuple[HydraulicActuatorSpec]:
        """The actuator; its chamber volume from the file's oil-column stiffness.

        Parameters
        ----------
        p : ParamSet
        """
        model = self.build_physical(p).compile()
        a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, self.actuator)
        k_h = float(model.actuator_gainprm[a, 0])
        area, beta = p["actuator.piston_area"], p["hydraulics.bulk_modulus"]
        return (HydraulicActuatorSpec(piston_area_m2=area, oil_volume_m3=4 * beta * area ** 2 / k_h,
                                      bulk_modulus_pa=beta,
                                      supply_pressure_pa=p["hydraulics.supply_pressure"],
                                      rated_flow_m3_s=p["actuator.rated_flow"],
                                      valve_time_constant_s=p["hydraulics.valve_time_constant"],
                                      leakage_m3_s_pa=p["actuator.leakage"],
                                      stroke_m=p["actuator.stroke"]),)

    def plant_model(self, p: ParamSet) -> PlantModel:
        """The actuator loop as a compensator sees it: first order, ``ω = k_p·Q_max/(A·u_max)``.

        Parameters
        ----------
        p : ParamSet
        """
        import control as ct
        (spec,) = self.actuator_specs(p)
        w = max(p["actuator.kp"] * spec.velocity_capacity_m_s / spec.voltage_limit_v, 1e-6)
        return PlantModel(dt=self.loop_steps(p)[0], tf=ct.tf([w], [1.0, w]), delay_s=1.0 / w)

    def assemble(self, p: ParamSet, ground_acc: np.ndarray, compensator, ideal: bool,
                 rng: np.random.Generator):
        """Partition and loading system of one run (see :mod:`vlab.labs`).

        Parameters
        ----------
        p : ParamSet
        ground_acc : ndarray
            Ground acceleration at the loop rate, m/s² (n_steps + 1 samples).
        compensator : Compensator
            On the actuator's command path (ignored with ``ideal``).
        ideal : bool
        rng : numpy.random.Generator
        """
        dt, dtp = self.loop_steps(p)
        n_steps = len(ground_acc) - 1
        whole = self.whole_structure(p)
        m, c, k = self.specimen_linear(p)
        s = self.numerical
        integ = make_integrator(p["partition.integrator"], s.M, s.C, s.K, dt)
        partition = DisplacementInterfacePartition(s, whole.M @ whole.iota, integ, ground_acc,
                                                   self.dof, "actuator", dissipation=whole.C)
        if ideal:
            loading = PrescribedLoading(self, p, dt, n_steps)
        else:
            comp = compensator or Compensator()
            comp.reset(self.plant_model(p))
            loading = ServoLoading(self, p, dt, dtp, n_steps, comp, rng)
        info = {"structure": {"modes_hz": [round(float(f), 6) for f in self.modes_hz(p)],
                              "specimen": {"mass_kg": m, "damping_n_s_m": c, "stiffness_n_m": k},
                              "dof": self.dof + 1}}
        return partition, loading, info

    def add_outputs(self, p: ParamSet, record, ground_acc: np.ndarray) -> None:
        """Hybrid floors (numerical DOFs) and the exact reference of the whole structure.

        Parameters
        ----------
        p : ParamSet
        record : Record
        ground_acc : ndarray
            Target ground acceleration, samples at t = 0 … the last step.
        """
        a_g = record["ground_acc"]
        for i in range(self.numerical.n_dof):
            record.add(f"hybrid.floor{i + 1}.disp", record[f"comp.floor{i + 1}.rel_disp"])
            record.add(f"hybrid.floor{i + 1}.abs_acc",
                       record[f"comp.floor{i + 1}.rel_acc"] + self.numerical.iota[i] * a_g)
        x, _v, a_abs = simulate_linear(self.whole_structure(p), ground_acc, self.loop_steps(p)[0])
        for prefix in ("reference", "reference_target"):  # the numerical side applies ü_g exactly
            for i in range(self.numerical.n_dof):
                record.add(f"{prefix}.floor{i + 1}.disp", x[1:, i])
                record.add(f"{prefix}.floor{i + 1}.abs_acc", a_abs[1:, i])


class PrescribedSpecimen(Specimen):
    """The specimen with its joint following a prescribed motion (the ideal actuator).

    :meth:`advance` puts the joint at the target displacement with the
    velocity and acceleration of the target history (second-order backward
    differences) and computes the force the actuator must apply with MuJoCo's
    inverse dynamics (``qfrc_inverse``: inertia, joint spring and damper).

    Parameters
    ----------
    spec : mujoco.MjSpec
    dt : float
        Control step, s.
    joint : str
        The driven joint.
    """

    def __init__(self, spec: mujoco.MjSpec, dt: float, joint: str):
        super().__init__(spec, dt, dt, integrator="rk4")
        j = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        self.qadr, self.dof = int(self.model.jnt_qposadr[j]), int(self.model.jnt_dofadr[j])
        self.dt = dt
        self.history = [0.0, 0.0, 0.0]
        self.force = 0.0

    def advance(self) -> None:
        """Move the joint to the last target and compute the force it takes."""
        x0, x1, x2 = self.history
        dt = self.dt
        d = self.data
        d.qpos[self.qadr] = x2
        d.qvel[self.dof] = (3 * x2 - 4 * x1 + x0) / (2 * dt)
        d.qacc[self.dof] = (x2 - 2 * x1 + x0) / (dt * dt)
        d.time += dt
        mujoco.mj_inverse(self.model, d)
        self.force = float(d.qfrc_inverse[self.dof])


class PrescribedLoading(WritesColumns):
    """The ideal loading system: the target displacement exactly, the force by inverse dynamics.

    Parameters
    ----------
    lab : GenericDisplacementLab
    p : ParamSet
    dt : float
        Control step, s.
    n_steps : int
    """

    def __init__(self, lab: GenericDisplacementLab, p: ParamSet, dt: float, n_steps: int):
        self.specimen = PrescribedSpecimen(lab.build_physical(p, ideal=True), dt, lab.joint)
        self.interface = np.zeros(1)
        self.target = 0.0

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["actuator.target", "actuator.command", "actuator.measured", "actuator.force_measured"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Take the target displacement (m).

        Parameters
        ----------
        n : int
        t : float
        targets : ndarray
        """
        h = self.specimen.history
        h[0], h[1], h[2] = h[1], h[2], float(targets[0])
        self.target = h[2]

    def measure(self, n: int) -> np.ndarray:
        """The force the specimen took, N.

        Parameters
        ----------
        n : int
        """
        self.interface[0] = self.specimen.force
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Target, command and measured displacement are equal.

        Parameters
        ----------
        n : int
        row : ndarray
        """
        c = self._cols
        row[c[0]] = row[c[1]] = row[c[2]] = self.target
        row[c[3]] = self.interface[0]

    def check(self, t: float):
        """An ideal loading system has no limits.

        Parameters
        ----------
        t : float
        """
        return None


class ServoLoading(WritesColumns):
    """The realistic loading system: P servo-controller, servo-valve, the file's oil column.

    Parameters
    ----------
    lab : GenericDisplacementLab
    p : ParamSet
    dt, dtp : float
        Control and physics steps, s.
    n_steps : int
    compensator : Compensator
        On the command path (target → command).
    rng : numpy.random.Generator
        Sensor noise.
    """

    def __init__(self, lab: GenericDisplacementLab, p: ParamSet, dt: float, dtp: float,
                 n_steps: int, compensator: Compensator, rng: np.random.Generator):
        spec = lab.build_physical(p)
        if not p["loop.dt_physics_s"]:
            mjcf.check_option(spec, dtp, _integrator_name(spec), str(lab.specimen_path))
        self.specimen = Specimen(spec, dt, dtp, integrator=_integrator_name(spec))
        (self.act_spec,) = lab.actuator_specs(p)
        self.valve = ServoValve(self.act_spec, dt)
        q = 2.0 ** -(p["sensors.adc_bits"] - 1)
        sp = self.specimen
        j = mujoco.mj_name2id(sp.model, mujoco.mjtObj.mjOBJ_JOINT, lab.joint)
        self._qadr = int(sp.model.jnt_qposadr[j])
        self._ia = sp.actuator_index(lab.actuator)
        self._sensors = (p["sensors.lvdt_noise"], p["sensors.lvdt_range"] * q,
                         p["sensors.force_noise"], p["sensors.force_range"] * q)
        self._noise = rng.standard_normal((n_steps + 1, 2))
        self.kp = p["actuator.kp"]
        self.compensator = compensator
        self.interlocks = ActuatorInterlocks(sp, (lab.actuator,), (self.act_spec,))
        self.interface = np.zeros(1)
        self.target = self.command = self.x_meas = self.f_meas = 0.0
        self._t = 0.0

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        return ["actuator.target", "actuator.command", "actuator.measured", "actuator.force_measured",
                "actuator.stroke", "actuator.velocity", "actuator.force"]

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Compensate the target, run the P servo-controller and the valve.

        Parameters
        ----------
        n : int
        t : float
        targets : ndarray
        """
        self.target = float(targets[0])
        self.command = self.compensator.step(t, self.target, self.x_meas)
        u = self.kp * (self.command - self.x_meas)
        sp = self.specimen
        sp.ctrl[self._ia] = self.valve.flow_rate(u, sp.actuator_force[self._ia])

    def measure(self, n: int) -> np.ndarray:
        """LVDT and load cell with noise and quantisation; return the force, N.

        Parameters
        ----------
        n : int
        """
        sp = self.specimen
        sp.sense()
        xn, xq, fn, fq = self._sensors
        e = self._noise[n + 1]
        x = float(sp.data.qpos[self._qadr]) + xn * e[0]
        f = float(sp.actuator_force[self._ia]) + fn * e[1]
        self.x_meas = round(x / xq) * xq if xq > 0 else x
        self.f_meas = round(f / fq) * fq if fq > 0 else f
        self.interface[0] = self.f_meas
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Target, command, measurements and the actuator's state.

        Parameters
        ----------
        n : int
        row : ndarray
        """
        c, d, i = self._cols, self.specimen.data, self._ia
        row[c[0]], row[c[1]], row[c[2]], row[c[3]] = self.target, self.command, self.x_meas, self.f_meas
        row[c[4]], row[c[5]], row[c[6]] = d.actuator_length[i], d.actuator_velocity[i], d.actuator_force[i]

    def check(self, t: float):
        """Stroke, velocity and force interlocks.

        Parameters
        ----------
        t : float
        """
        return self.interlocks.check(t)


def _integrator_name(spec: mujoco.MjSpec) -> str:
    names = {mujoco.mjtIntegrator.mjINT_EULER: "euler",
             mujoco.mjtIntegrator.mjINT_IMPLICITFAST: "implicitfast",
             mujoco.mjtIntegrator.mjINT_RK4: "rk4"}
    if spec.option.integrator not in names:
        raise InputError(f"specimen file: integrator {spec.option.integrator} is not supported; "
                         f"use euler, implicitfast or RK4")
    return names[spec.option.integrator]


def preset_from_lab_file(path: Path, doc: dict):
    """The :class:`~vlab.labs.Preset` of a ``kind = "displacement"`` lab file.

    Parameters
    ----------
    path : Path
        The lab file.
    doc : dict
        Its parsed TOML.
    """
    from vlab.controllers.library import COMPENSATORS
    from vlab.labfile import _fail, _string
    from vlab.labs import Preset
    lab = GenericDisplacementLab(path, doc)
    head = doc.get("lab", {})
    motion = doc.get("motion", {})
    pga = motion.get("pga_g", 0.2)
    if isinstance(pga, bool) or not isinstance(pga, (int, float)) or not pga > 0:
        raise _fail(path, f"[motion] pga_g = {pga!r}: expected a positive acceleration in g")
    comps = dict(COMPENSATORS)
    comp = doc.get("compensation", {}).get("default", "none")
    if comp not in comps:
        raise _fail(path, f"[compensation] default = {comp!r}: unknown; allowed: {', '.join(comps)}")
    return Preset(
        id=_string(path, "lab", "name", head.get("name", path.stem)),
        title=_string(path, "lab", "title", head.get("title", "a displacement-partition lab")),
        partition="displacement", source=f"lab file {path}",
        params=lab.PARAMS, actuators=lab.ACTUATORS, sensors=("actuator.lvdt", "actuator.load_cell"),
        outputs=lab.OUTPUTS, compensators=comps, default_compensator=comp,
        default_motion=_string(path, "motion", "default",
                               motion.get("default", "synthetic:kanai-tajimi?duration=20&seed=1")),
        default_pga_g=float(pga), kind=lab, compensated_channels=("actuator",))


__all__ = ["GenericDisplacementLab", "preset_from_lab_file", "numerical_substructure"]
