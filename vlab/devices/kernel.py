"""The device kernel protocol: devices of the physical half, stepped by any loop, compiled.

A device (an MR damper …) acts along one coordinate of the specimen — a joint,
or a fixed tendon ``s = Σ cᵢ qᵢ`` (e.g. a storey drift ``q₂ − q₁``) — with a
force ``F`` that resists its stroke velocity: the generalised force on joint
``i`` is ``−cᵢ F``. A set of devices offers what every loop needs as one
named record, :class:`DeviceSet` (no positional tuple): its states and
constants, where each acts, the command law and the arrays the loop reads
and writes. A kind runs it with the kernels of this module, in its plain
steps and in its compiled blocks alike (numba; the same source):

* :func:`devices_command` — step 4: the command law's voltages held on the
  drivers (a constant law, or a clipped-optimal one on the computed floor
  accelerations, in the kernel; a Python law, ``MODULE:NAME``, called from the
  block through :mod:`vlab.controllers.kernel`'s slots);
* :func:`devices_substeps` — step 6 on MuJoCo's forward dynamics: per physics
  substep, the devices' forces into ``qfrc_applied``, ``mj_step``, the devices'
  states over the substep (stroke velocity linear in between);
* :func:`devices_measure` — step 7: strokes, velocities and forces at the end
  of the step; :func:`devices_sense`: the devices' load cells and current
  monitors (with their noise, drawn before the run);
* :func:`devices_prescribed` — step 6 of a prescribed (ideal or pure-delay)
  loading system, in the interface coordinates ``x``: the stroke ``r·x``, the
  states over the control step, and the force the actuators must add,
  ``force += r F`` (``r = T⁻ᵀ c``: the device's coordinate over the interface
  coordinates; the same row maps the stroke and the force).

Device types: the MR damper (:mod:`vlab.devices.mr_damper`: its state and
constant rows, read by their named indices there). The type is one per set
(``kind``), so that a compiled block takes one layout.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from vlab.controllers.kernel import python_step_arrays
from vlab.devices.damper_control import damper_law_step
from vlab.jit import mj_step, njit

from .mr_damper import CURRENT, damper_advance, damper_force, damper_set_command

__all__ = ["DeviceSet", "devices_command", "devices_substeps", "devices_measure",
           "devices_prescribed", "devices_forces", "devices_sense", "devices_record",
           "DEVICE_COLUMNS"]

#: record columns of a device ``D``: ``D.stroke`` (m), ``D.velocity`` (m/s), ``D.force`` (N,
#: resisting positive velocity), ``D.command_v`` (V), ``D.current`` (A), ``D.desired`` (N: the
#: damper force a clipped-optimal law's regulator asks for, ``−f_c``; 0 for the other laws),
#: ``D.force_measured`` (N) and ``D.current_measured`` (A): its load cell and current monitor
DEVICE_COLUMNS = ("stroke", "velocity", "force", "command_v", "current", "desired",
                  "force_measured", "current_measured")


class DeviceSet(NamedTuple):
    """The devices of a run as the kernels take them (every array the devices' own).

    The coordinate of device ``j`` is ``Σ coef[k]·q[qadr[k]]`` over
    ``k = ptr[j] … ptr[j+1] − 1`` (velocity: ``qvel[dofadr[k]]``).
    """

    states: np.ndarray          # (n, N_STATE): each device's state (mr_damper's layout)
    consts: np.ndarray          # (n, N_CONST): its constants
    ptr: np.ndarray             # (n + 1,) int64: device j's terms are ptr[j] … ptr[j+1] − 1
    qadr: np.ndarray            # int64: the terms' qpos addresses
    dofadr: np.ndarray          # int64: their DOF addresses (qvel, qfrc_applied)
    coef: np.ndarray            # their coefficients
    rows: np.ndarray            # (n, n_interface): the coordinate over the interface coordinates
    law_volts: np.ndarray       # (n,): a constant law's command, V
    law_slot: int               # the Python law's slot (vlab.controllers.kernel); −1: none
    regulated: bool             # a clipped-optimal law (``law``) commands the devices
    law: tuple                  # its kernel (vlab.devices.damper_control.damper_law_step)
    integ_a: np.ndarray         # the numerical substructure's accelerations (its integrator's)
    ground: np.ndarray          # the ground acceleration of every step, m/s²
    iota: np.ndarray            # the ground influence of the floors the law regulates
    acc_abs: np.ndarray         # the absolute floor accelerations the law sees, m/s²
    control_force: np.ndarray   # (n,): the forces on the structure, −force, N
    command_v: np.ndarray       # (n,): the commands of the step, V
    stroke: np.ndarray          # (n,): strokes, m
    velocity: np.ndarray        # (n,): stroke velocities, m/s
    force: np.ndarray           # (n,): forces, N
    velocity_before: np.ndarray  # (n,): stroke velocities at the start of the (sub)step, m/s
    current: np.ndarray         # (n,): coil currents, A (copied from the states)
    columns: np.ndarray         # (n·8,) int64: record columns (DEVICE_COLUMNS per device)
    substep_s: float            # the physics substep of devices_substeps, s
    force_measured: np.ndarray  # (n,): the load cells' readings, N (what the laws see)
    current_measured: np.ndarray  # (n,): the current monitors' readings, A
    noise: np.ndarray           # (n_steps + 2, n, 2): their noise per step (shape (0, n, 2): none)


@njit
def devices_command(dev, n: int, t: float) -> bool:
    """Step 4: the law's commands, held on the drivers (False: a Python law raised).

    A clipped-optimal law sees the computed absolute floor accelerations of
    step ``n`` (``a + ι ü_g[n]``, the committed state), the devices' forces on
    the structure and their currents (exact).

    Parameters
    ----------
    dev : DeviceSet
    n : int
        The step.
    t : float
        Time at the end of the step, s.
    """
    if dev.law_slot >= 0:
        if not python_step_arrays(dev.law_slot, t):
            return False
    elif dev.regulated:
        ug = dev.ground[n]
        for i in range(dev.acc_abs.size):
            dev.acc_abs[i] = dev.integ_a[i] + dev.iota[i] * ug
        for j in range(dev.force.size):
            dev.control_force[j] = -dev.force_measured[j]
        damper_law_step(dev.law, dev.acc_abs, dev.control_force, dev.current_measured,
                        dev.command_v)
    else:
        for j in range(dev.command_v.size):
            dev.command_v[j] = dev.law_volts[j]
    for j in range(dev.command_v.size):
        damper_set_command(dev.states[j], dev.consts[j], dev.command_v[j])
    return True


@njit
def _kinematics(dev, qpos: np.ndarray, qvel: np.ndarray) -> None:
    for j in range(dev.stroke.size):
        x = 0.0
        v = 0.0
        for k in range(dev.ptr[j], dev.ptr[j + 1]):
            x += dev.coef[k] * qpos[dev.qadr[k]]
            v += dev.coef[k] * qvel[dev.dofadr[k]]
        dev.stroke[j] = x
        dev.velocity[j] = v


@njit
def devices_forces(dev, qpos: np.ndarray, qvel: np.ndarray, qfrc: np.ndarray) -> None:
    """Strokes, velocities and forces of the present joint state; the forces into ``qfrc``.

    ``qfrc`` (MuJoCo's ``qfrc_applied``) is zeroed at the devices' DOFs first.

    Parameters
    ----------
    dev : DeviceSet
    qpos, qvel, qfrc : ndarray
        MuJoCo's arrays.
    """
    _kinematics(dev, qpos, qvel)
    for k in range(dev.dofadr.size):
        qfrc[dev.dofadr[k]] = 0.0
    for j in range(dev.stroke.size):
        f = damper_force(dev.states[j], dev.consts[j], dev.stroke[j], dev.velocity[j])
        dev.force[j] = f
        for k in range(dev.ptr[j], dev.ptr[j + 1]):
            qfrc[dev.dofadr[k]] -= dev.coef[k] * f


@njit
def devices_substeps(specimen, dev, qfrc: np.ndarray) -> bool:
    """Step 6 with devices: ``nsub`` substeps of forces, ``mj_step``, states; False if it diverged.

    Parameters
    ----------
    specimen : tuple
        :attr:`vlab.specimen.Specimen.kernel`.
    dev : DeviceSet
    qfrc : ndarray
        MuJoCo's ``qfrc_applied``.
    """
    m, d, nsub, badqacc, qpos, qvel = specimen
    h = dev.substep_s
    before = badqacc[0]
    for _ in range(nsub):
        devices_forces(dev, qpos, qvel, qfrc)
        for j in range(dev.velocity.size):
            dev.velocity_before[j] = dev.velocity[j]
        mj_step(m, d)
        _kinematics(dev, qpos, qvel)
        for j in range(dev.velocity.size):
            damper_advance(dev.states[j], dev.consts[j], dev.velocity_before[j], dev.velocity[j], h)
    return badqacc[0] == before and math.isfinite(qpos[0] + qvel[0])


@njit
def devices_measure(dev, qpos: np.ndarray, qvel: np.ndarray) -> None:
    """Step 7: strokes, velocities, forces and currents at the end of the step (exact).

    Parameters
    ----------
    dev : DeviceSet
    qpos, qvel : ndarray
        MuJoCo's arrays.
    """
    _kinematics(dev, qpos, qvel)
    for j in range(dev.stroke.size):
        dev.force[j] = damper_force(dev.states[j], dev.consts[j], dev.stroke[j], dev.velocity[j])
        dev.current[j] = dev.states[j][CURRENT]


@njit
def devices_prescribed(dev, x: np.ndarray, v: np.ndarray, force: np.ndarray, dt: float) -> None:
    """Step 6 of a prescribed loading system: the devices over the step, their forces added.

    Parameters
    ----------
    dev : DeviceSet
    x, v : ndarray
        The interface coordinates' displacement (m) and velocity (m/s) at the end of the step.
    force : ndarray
        The forces the interface coordinates take (N), the devices' added.
    dt : float
        Control step, s.
    """
    rows = dev.rows
    for j in range(dev.stroke.size):
        s = 0.0
        sv = 0.0
        for i in range(x.size):
            s += rows[j, i] * x[i]
            sv += rows[j, i] * v[i]
        damper_advance(dev.states[j], dev.consts[j], dev.velocity[j], sv, dt)
        dev.stroke[j] = s
        dev.velocity[j] = sv
        f = damper_force(dev.states[j], dev.consts[j], s, sv)
        dev.force[j] = f
        dev.current[j] = dev.states[j][CURRENT]
        for i in range(x.size):
            force[i] += rows[j, i] * f


@njit
def devices_sense(dev, n: int) -> None:
    """Step 7: the devices' load cells and current monitors at the end of step ``n``.

    Parameters
    ----------
    dev : DeviceSet
        Its forces and currents of the step set (:func:`devices_measure`, :func:`devices_prescribed`).
    n : int
        The step.
    """
    if dev.noise.shape[0] > 0:
        nz = dev.noise[n + 1]
        for j in range(dev.force.size):
            dev.force_measured[j] = dev.force[j] + nz[j, 0]
            dev.current_measured[j] = dev.current[j] + nz[j, 1]
    else:
        for j in range(dev.force.size):
            dev.force_measured[j] = dev.force[j]
            dev.current_measured[j] = dev.current[j]


@njit
def devices_record(dev, row: np.ndarray) -> None:
    """Step 9: the devices' columns of a record row.

    Parameters
    ----------
    dev : DeviceSet
    row : ndarray
    """
    c = dev.columns
    desired = dev.law[3][12]
    for j in range(dev.stroke.size):
        k = 8 * j
        row[c[k]], row[c[k + 1]], row[c[k + 2]] = dev.stroke[j], dev.velocity[j], dev.force[j]
        row[c[k + 3]], row[c[k + 4]] = dev.command_v[j], dev.current[j]
        row[c[k + 5]] = -desired[j] if dev.regulated else 0.0
        row[c[k + 6]], row[c[k + 7]] = dev.force_measured[j], dev.current_measured[j]

