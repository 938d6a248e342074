"""The ideal loading system's path rule: driven joints on a path inside the physics substeps.

The displacement kind's default ideal actuators (:class:`~.specimen.PrescribedSpecimen`)
impose every interface coordinate at the control samples and take the forces
from MuJoCo's inverse dynamics: every joint of the specimen is driven. A
specimen with joints no channel drives (a bracing DOF behind a damper, an
internal mass) needs the other rule, Lehigh's ideal loading system (seed 002):

* per physics substep, the devices' forces into ``qfrc_applied``, one forward
  ``mj_step`` of the whole specimen, then the **driven** joints put back on a
  cubic Hermite path from the committed state to the control step's end state
  (position ``x₁``, velocity ``v₁``), the devices' states over the substep;
  the undriven joints and the devices respond dynamically;
* after the step the force that holds each driven joint on its path without
  accelerating it: ``−(qfrc_passive + qfrc_applied)`` at its DOF (restoring,
  damping and device forces). The driven joints' inertia is therefore not in
  the measured force: the numerical substructure carries it.

:class:`PathSet` names what the kernels take (no positional tuple);
:func:`path_substeps` and :func:`path_holding_forces` run in plain and
compiled code alike (numba; :mod:`vlab.jit`). The devices are the kind's
(:class:`~vlab.devices.kernel.DeviceSet`), stepped exactly as
:func:`~vlab.devices.kernel.devices_substeps` does between the path's
corrections.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from vlab.devices.kernel import DeviceSet, _kinematics, devices_forces
from vlab.devices.mr_damper import CURRENT, damper_advance
from vlab.jit import mj_forward, mj_step, njit
from vlab.record import WritesColumns
from vlab.specimen import DivergenceError, Specimen

__all__ = ["PathSet", "path_set", "path_substeps", "path_holding_forces", "set_path",
           "PathSpecimen", "PathLoading", "no_devices"]


class PathSet(NamedTuple):
    """The driven joints of a path-rule specimen and their path over the control step."""

    qadr: np.ndarray        # int64: each driven joint's qpos address
    dofadr: np.ndarray      # int64: its DOF address (qvel, qfrc_*)
    hermite_pos: np.ndarray  # (nsub, 4): cubic Hermite weights of position at each substep's end
    hermite_vel: np.ndarray  # (nsub, 4): of velocity (times the control step)
    ends: np.ndarray        # (4, n): start position, start velocity, end position, end velocity
    control_s: float        # the control step, s (substep · nsub)
    qfrc_passive: np.ndarray  # MuJoCo's qfrc_passive (a view)
    holding: np.ndarray     # (n,): the forces holding the driven joints after the step, N


def path_set(model, data, joints, nsub: int, substep_s: float) -> PathSet:
    """The :class:`PathSet` of the driven ``joints`` (names) of a compiled specimen.

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    joints : sequence of str
        The driven joints (slide or hinge), in the channels' order.
    nsub : int
        Physics substeps per control step.
    substep_s : float
        The physics substep, s.
    """
    import mujoco
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]
    th = np.arange(1, nsub + 1) / nsub
    hp = np.column_stack([2 * th ** 3 - 3 * th ** 2 + 1, th ** 3 - 2 * th ** 2 + th,
                          -2 * th ** 3 + 3 * th ** 2, th ** 3 - th ** 2])
    hv = np.column_stack([6 * th ** 2 - 6 * th, 3 * th ** 2 - 4 * th + 1,
                          -6 * th ** 2 + 6 * th, 3 * th ** 2 - 2 * th])
    n = len(ids)
    return PathSet(np.array([int(model.jnt_qposadr[i]) for i in ids], dtype=np.int64),
                   np.array([int(model.jnt_dofadr[i]) for i in ids], dtype=np.int64),
                   np.ascontiguousarray(hp), np.ascontiguousarray(hv), np.zeros((4, n)),
                   float(substep_s * nsub), data.qfrc_passive, np.zeros(n))


@njit
def set_path(path, x0: np.ndarray, v0: np.ndarray, x1: np.ndarray, v1: np.ndarray) -> None:
    """The path of the next control step of the driven joints: from ``x0``, ``v0`` to ``x1``, ``v1``.

    Parameters
    ----------
    path : PathSet
    x0, v0 : ndarray
        Start position (m or rad) and velocity of each driven joint (an ideal
        partition's committed state).
    x1, v1 : ndarray
        End position and velocity (its targets and predicted velocities).
    """
    e = path.ends
    for i in range(path.qadr.size):
        e[0, i] = x0[i]
        e[1, i] = v0[i]
        e[2, i] = x1[i]
        e[3, i] = v1[i]


@njit
def path_substeps(specimen, dev, path, qfrc: np.ndarray) -> bool:
    """One control step: per substep the devices' forces, ``mj_step``, the path, the devices' states.

    Parameters
    ----------
    specimen : tuple
        :attr:`vlab.specimen.Specimen.kernel`.
    dev : DeviceSet
    path : PathSet
        Its ends set (:func:`set_path`).
    qfrc : ndarray
        MuJoCo's ``qfrc_applied``.

    Returns
    -------
    bool
        False if MuJoCo diverged.
    """
    m, d, nsub, badqacc, qpos, qvel = specimen
    h = dev.substep_s
    dtc = path.control_s
    e = path.ends
    before = badqacc[0]
    for k in range(nsub):
        devices_forces(dev, qpos, qvel, qfrc)
        for j in range(dev.velocity.size):
            dev.velocity_before[j] = dev.velocity[j]
        mj_step(m, d)
        cp, cv = path.hermite_pos[k], path.hermite_vel[k]
        for i in range(path.qadr.size):
            x0, v0, x1, v1 = e[0, i], e[1, i], e[2, i], e[3, i]
            qpos[path.qadr[i]] = cp[0] * x0 + cp[1] * dtc * v0 + cp[2] * x1 + cp[3] * dtc * v1
            qvel[path.dofadr[i]] = (cv[0] * x0 + cv[1] * dtc * v0 + cv[2] * x1
                                    + cv[3] * dtc * v1) / dtc
        _kinematics(dev, qpos, qvel)
        for j in range(dev.velocity.size):
            damper_advance(dev.states[j], dev.consts[j], dev.velocity_before[j], dev.velocity[j], h)
    return badqacc[0] == before and math.isfinite(qpos[0] + qvel[0])


@njit
def path_holding_forces(specimen, dev, path, qfrc: np.ndarray) -> None:
    """After the step: the devices' forces of the end state, ``mj_forward``, the holding forces.

    ``path.holding[i] = −(qfrc_passive + qfrc_applied)`` at driven joint ``i``'s DOF.

    Parameters
    ----------
    specimen : tuple
        :attr:`vlab.specimen.Specimen.kernel`.
    dev : DeviceSet
    path : PathSet
    qfrc : ndarray
        MuJoCo's ``qfrc_applied``.
    """
    m, d, _nsub, _badqacc, qpos, qvel = specimen
    devices_forces(dev, qpos, qvel, qfrc)
    mj_forward(m, d)
    for i in range(path.dofadr.size):
        k = path.dofadr[i]
        path.holding[i] = -(path.qfrc_passive[k] + qfrc[k])



def no_devices() -> DeviceSet:
    """An empty :class:`~vlab.devices.kernel.DeviceSet` (a path specimen without devices)."""
    from vlab.devices.damper_control import PassiveLaw
    from vlab.devices.mr_damper import N_CONST, N_STATE
    z = np.zeros(0)
    zi = np.zeros(0, dtype=np.int64)
    return DeviceSet(np.zeros((0, N_STATE)), np.zeros((0, N_CONST)), np.zeros(1, dtype=np.int64),
                     zi, zi, z, np.zeros((0, 0)), z, -1, False, PassiveLaw(0.0).kernel, z,
                     np.zeros(1), z, z, z, z, z, z, z, z, z, zi, 1.0, z, z, np.zeros((0, 0, 2)))


class PathSpecimen(Specimen):
    """The specimen stepped by the path rule: driven joints on their path, the rest dynamic.

    Parameters
    ----------
    spec : mujoco.MjSpec
    dt, dtp : float
        Control and physics steps, s.
    integrator : str
        The specimen file's (:func:`~.specimen.integrator_name`).
    joints : sequence of str
        The driven joints, in channel order.
    devices : sequence of DeviceSpec
        The run's devices (may be empty).
    design : LawDesign, optional
        For a regulated device law designed by the kind.
    law : object, optional
        A regulated law made by the seed's analysis (its ``kernel`` and ``reset``),
        replacing the kind's design.
    """

    def __init__(self, spec, dt: float, dtp: float, integrator: str, joints, devices=(),
                 design=None, law=None):
        import dataclasses
        from .devices import LabDevices
        super().__init__(spec, dt, dtp, integrator=integrator)
        self.dt_control = float(dt)
        m = self.model
        names = [m.joint(j).name for j in range(m.njnt)]
        h = dt / self.nsub
        self.path = path_set(m, self.data, joints, self.nsub, h)
        self.devices = None
        self.seed_law = law
        if devices:
            specs = (tuple(dataclasses.replace(d, law="passive-off") for d in devices)
                     if law is not None else tuple(devices))
            self.devices = LabDevices(specs, m, names, np.eye(len(names)), h, design)
            if law is not None:
                law.reset()
                self.devices.law = law
                self.devices.kernel = self.devices.kernel._replace(law=law.kernel)
        self.dev = self.devices.kernel if self.devices else no_devices()

    def advance(self) -> None:
        """The physics substeps of one control step (DivergenceError if MuJoCo diverged)."""
        if self.devices:
            self.dev = self.devices.kernel
        if not path_substeps(self.kernel, self.dev, self.path, self.data.qfrc_applied):
            raise DivergenceError(self.divergence_message())

    def sense(self) -> None:
        """The devices' forces of the end state, ``mj_forward``, the holding forces."""
        path_holding_forces(self.kernel, self.dev, self.path, self.data.qfrc_applied)
        for j in range(self.dev.current.size):
            self.dev.current[j] = self.dev.states[j][CURRENT]


class PathLoading(WritesColumns):
    """The ideal loading system of ``loading.ideal = "path"`` (plain loop).

    Per step: the devices' law on the committed state (step 4); the driven
    joints' path from the partition's committed interface state to its
    targets and predicted velocities; the physics substeps
    (:class:`PathSpecimen`); the holding forces are the measured interface
    forces (exact). The partition carries the driven joints' mass.

    Parameters
    ----------
    specimen : PathSpecimen
    channels : tuple of str
    """

    def __init__(self, specimen: PathSpecimen, channels: tuple):
        self.channels = tuple(channels)
        self.specimen = specimen
        self.devices = specimen.devices
        n = len(self.channels)
        self.targets = np.zeros(n)
        self.interface = np.zeros(n)
        self._x0, self._v0, self._v1 = np.zeros(n), np.zeros(n), np.zeros(n)
        self._integ = None
        self._iface = np.arange(n, dtype=np.int64)
        self.monitor = None             # no instability monitor (ideal)
        self.dt = specimen.dt_control

    def connect(self, partition, iota=None) -> None:
        """The partition whose committed state starts each step's path (and a regulated law's inputs).

        Parameters
        ----------
        partition : MultiActuatorPartition or DisplacementInterfacePartition
        iota : ndarray, optional
            The ground influence of the floors a regulated law sees (default: ones).
        """
        self._integ = partition.integrator
        self._iface = np.asarray(getattr(partition, "iface", None) if hasattr(partition, "iface")
                                 else [partition.dof], dtype=np.int64)
        dv = self.devices
        if dv is not None and (dv.regulated or self.specimen.seed_law is not None):
            n_floors = self._integ.a.size
            io = np.ones(n_floors) if iota is None else np.asarray(iota, float)
            dv.kernel = dv.kernel._replace(regulated=True, integ_a=self._integ.a,
                                           ground=partition.ground_acc, iota=io,
                                           acc_abs=np.zeros(n_floors))
            self.specimen.dev = dv.kernel

    def columns(self) -> list[str]:
        """Record columns written by this loading system."""
        out = [f"{ch}.{q}" for ch in self.channels
               for q in ("target", "command", "measured", "force_measured")]
        return out + (self.devices.columns() if self.devices else [])

    def bind(self, record) -> None:
        """Look up the record's columns, the devices' too."""
        super().bind(record)
        if self.devices:
            self.devices.bind(self._record_columns[-len(self.devices.columns()):])

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """The devices' law; the driven joints' path to the targets."""
        if self.devices:
            self.devices.command(n, t)
        integ, k = self._integ, self._iface
        for i in range(k.size):
            self.targets[i] = targets[i]
            self._x0[i] = integ.x[k[i]]
            self._v0[i] = integ.v[k[i]]
            self._v1[i] = integ.v_pred[k[i]]
        set_path(self.specimen.path, self._x0, self._v0, self.targets, self._v1)

    def measure(self, n: int) -> np.ndarray:
        """The holding forces of the driven joints (the interface forces, exact), N."""
        self.specimen.sense()
        if self.devices:
            self.devices.sense(n)
        self.interface[:] = self.specimen.path.holding
        return self.interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Targets (= commands), the driven joints' positions, the holding forces; devices."""
        c, q, path = self._cols, self.specimen.data.qpos, self.specimen.path
        for i in range(len(self.channels)):
            j = 4 * i
            row[c[j]], row[c[j + 1]] = self.targets[i], self.targets[i]
            row[c[j + 2]], row[c[j + 3]] = q[path.qadr[i]], self.interface[i]
        if self.devices:
            self.devices.record(row)

    def compiled_steps(self, partition, rows, qpos, watchdogs):
        """Compiled blocks of steps (:mod:`.path_compiled`), or None (:mod:`vlab.hybrid.loop`)."""
        from .path_compiled import block
        return block(self, partition, rows, qpos, watchdogs)

    def check(self, t: float):
        """No limits (ideal actuators)."""
        return None
