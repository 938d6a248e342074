"""A displacement lab's ideal and pure-delay steps in compiled blocks (:class:`~.loading.PrescribedLoading`).

``--ideal`` (every interface coordinate on its target, exact sensors) and
``actuator.model = pure-delay`` (the compensators' commands imposed ``τ``
late, LVDT and load-cell noise, the stroke interlock and the instability
monitor) with either partition (one channel:
:class:`~vlab.hybrid.benchmark_partition.DisplacementInterfacePartition`;
several: :class:`~vlab.hybrid.multi_actuator_partition.MultiActuatorPartition`)
on a matrix integrator. The commands are made as in the servo-hydraulic
block (:func:`.compiled.commands`); the specimen's step is
:meth:`~.specimen.PrescribedSpecimen.advance` (:func:`prescribed_advance`:
the delayed commands' motion imposed, MuJoCo's ``mj_inverse`` for the
forces). The state lives in the loading system's and the specimen's arrays,
handed over by name (:class:`PrescribedState`, :class:`PrescribedIO`), so
that the plain steps can take over after a block (a fault).
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from vlab import jit
from vlab.hybrid.benchmark_partition import interface_commit, interface_propose, interface_record
from vlab.hybrid.loop import STEP_CONTROLLER, STEP_OK, end_of_step
from vlab.hybrid.multi_actuator_partition import (multi_partition_commit, multi_partition_propose,
                                                  multi_partition_record)
from vlab.jit import njit

from vlab.devices.kernel import devices_command, devices_prescribed, devices_record, devices_sense

from .compiled import actuator_control, commands, partition_kernels
from .interlock import monitor_update, monitor_within

#: ``mj_inverse(m, d)`` on :func:`vlab.jit.address` values (MuJoCo's C function when compiled)
mj_inverse = jit._bind("mj_inverse") if jit.ENABLED else mujoco.mj_inverse


class PrescribedState(NamedTuple):
    """:class:`~.specimen.PrescribedSpecimen` for :func:`prescribed_advance` (its own arrays)."""

    model: object               # jit.address(MjModel)
    data: object                # jit.address(MjData)
    history: np.ndarray         # row k + 1: the commands of step k (row 0: at rest), m
    delay_steps: float
    dt: float
    tinv: np.ndarray            # T⁻¹ (shape (0, 0): T is the identity)
    qadr: np.ndarray            # the joints' qpos addresses
    dofs: np.ndarray            # their DOF addresses
    x: np.ndarray               # the interface coordinates' displacement (m) …
    v: np.ndarray               # … velocity (m/s) …
    a: np.ndarray               # … acceleration (m/s²) of the step
    force: np.ndarray           # the forces they take, N
    q: np.ndarray               # (3, n): x, v, a in joint coordinates
    qfrc: np.ndarray            # the joints' inverse-dynamics forces
    qpos: np.ndarray            # MuJoCo's arrays
    qvel: np.ndarray
    qacc: np.ndarray
    qfrc_inverse: np.ndarray


class PrescribedIO(NamedTuple):
    """The loading system's arrays (:class:`~.loading.PrescribedLoading`) and its record columns."""

    targets: np.ndarray
    command: np.ndarray
    x_meas: np.ndarray
    f_meas: np.ndarray
    interface: np.ndarray
    noise: np.ndarray           # (n_steps + 1, n, 2): LVDT (m) and load-cell (N) noise per step
    strokes: np.ndarray         # each channel's stroke ± (m); empty: none checked
    columns: np.ndarray         # its record columns (:meth:`PrescribedLoading.columns` order)
    energy_col: int             # the spurious energy's column (−1: none)
    constants: np.ndarray       # the constants' values (their columns follow it)


def prescribed_state(sp) -> PrescribedState:
    """:class:`PrescribedState` of a :class:`~.specimen.PrescribedSpecimen`.

    Parameters
    ----------
    sp : PrescribedSpecimen
    """
    d = sp.data
    tinv = np.zeros((0, 0)) if sp._tinv is None else np.ascontiguousarray(sp._tinv)
    return PrescribedState(jit.address(sp.model), jit.address(d), sp.history,
                           float(sp.delay_steps), float(sp.dt), tinv, sp.qadr, sp.dofs, sp.x,
                           sp.v, sp._a, sp.force, sp._q, sp._qfrc, d.qpos, d.qvel, d.qacc,
                           d.qfrc_inverse)


@njit
def _at(history, last: int, c: int, j: float) -> float:
    """Command of coordinate ``c`` at (fractional) sample ``j``; rest before 0 (``PrescribedSpecimen._at``)."""
    if j <= 0.0:
        return 0.0
    i = int(j)
    fr = j - i
    if fr == 0.0 or i >= last:
        return history[min(i, last), c]
    return history[i, c] + fr * (history[i + 1, c] - history[i, c])


@njit
def prescribed_advance(sp, last: int) -> None:
    """:meth:`PrescribedSpecimen.advance` (a kernel) with ``last`` commands pushed.

    Parameters
    ----------
    sp : PrescribedState
    last : int
        The history's last row (the step's commands).
    """
    dt, h, x, v, a = sp.dt, sp.history, sp.x, sp.v, sp.a
    j = last - sp.delay_steps
    centred = j + 1.0 <= last
    for c in range(x.size):
        x0 = _at(h, last, c, j)
        x[c] = x0
        if centred:
            xp, xm = _at(h, last, c, j + 1.0), _at(h, last, c, j - 1.0)
            v[c] = (xp - xm) / (2 * dt)
            a[c] = (xp - 2 * x0 + xm) / (dt * dt)
        else:
            x1, x2, x3 = _at(h, last, c, j - 1.0), _at(h, last, c, j - 2.0), _at(h, last, c, j - 3.0)
            v[c] = (3 * x0 - 4 * x1 + x2) / (2 * dt)
            a[c] = (2 * x0 - 5 * x1 + 4 * x2 - x3) / (dt * dt)
    tinv, q = sp.tinv, sp.q
    identity = tinv.shape[0] == 0
    if identity:
        for k in range(x.size):
            q[0, k], q[1, k], q[2, k] = x[k], v[k], a[k]
    else:
        jit.matvec(tinv, x, q[0])
        jit.matvec(tinv, v, q[1])
        jit.matvec(tinv, a, q[2])
    for k in range(sp.qadr.size):
        sp.qpos[sp.qadr[k]] = q[0, k]
        sp.qvel[sp.dofs[k]] = q[1, k]
        sp.qacc[sp.dofs[k]] = q[2, k]
    mj_inverse(sp.model, sp.data)
    if identity:
        for k in range(sp.dofs.size):
            sp.force[k] = sp.qfrc_inverse[sp.dofs[k]]
    else:
        for k in range(sp.dofs.size):
            sp.qfrc[k] = sp.qfrc_inverse[sp.dofs[k]]
        for r in range(tinv.shape[1]):              # force = T⁻ᵀ qfrc
            acc = 0.0
            for k in range(tinv.shape[0]):
                acc += tinv[k, r] * sp.qfrc[k]
            sp.force[r] = acc


def block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """``run(start, stop) -> (n_done, status)`` for a :class:`~.loading.PrescribedLoading`, or None.

    Parameters
    ----------
    loading : PrescribedLoading
    partition : DisplacementInterfacePartition or MultiActuatorPartition
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    """
    run_kernels = partition_kernels(loading, partition, watchdogs)
    if run_kernels is None:
        return None
    single, multi, pcols, wd, monitor = run_kernels
    python, slot, call, ats = actuator_control(loading)
    sp = loading.specimen
    n_ch = len(loading.channels)
    cols = np.asarray(loading._record_columns, dtype=np.int64)
    energy_col = int(cols[7 * n_ch]) if monitor is not None else -1
    strokes = np.array(loading.strokes if loading.strokes is not None else [], dtype=float)
    io = PrescribedIO(loading.targets, loading.command, loading.x_meas, loading.f_meas,
                      loading.interface, loading._noise, strokes, cols, energy_col,
                      np.array(list(loading.constants.values()), dtype=float))
    state = prescribed_state(sp)
    dt = float(sp.dt)
    targets = np.zeros(n_ch)
    data = sp.data
    devices = loading.devices.kernel if loading.devices else None

    def run(start: int, stop: int) -> tuple[int, int]:
        n_done, status = steps(start, stop, single, multi, pcols, slot, call, ats, dt, io, state,
                               monitor, wd, targets, rows, qpos, devices)
        sp.last = n_done                # the commands pushed (one per step begun and not failed)
        for _ in range(n_done - start):
            data.time += dt             # as PrescribedSpecimen.advance adds it, step by step
        return n_done, status
    run.compensator = python            # keeps the slot registered while the block lives
    return run


@njit
def steps(start, stop, single, multi, pcols, slot, call, ats, dt, io, sp, monitor, watchdogs,
          targets, rows, qpos, devices):
    """Steps ``start … stop − 1``; ``(n_done, status)`` (:mod:`vlab.hybrid.loop`).

    Parameters
    ----------
    single, multi : tuple or None
        The partition's kernel: one of them (one channel, several).
    pcols : ndarray
        The partition's record columns.
    slot, call, ats
        The commands (:func:`.compiled.commands`).
    dt : float
        Control step, s.
    io : PrescribedIO
    sp : PrescribedState
    monitor : tuple or None
        :attr:`.interlock.InstabilityMonitor.kernel` (one channel), or None.
    devices : DeviceSet or None
        The specimen's devices (:mod:`vlab.devices.kernel`), or None.
    """
    n_ch = targets.size
    c, data_qpos = io.columns, sp.qpos
    for n in range(start, stop):
        t = (n + 1) * dt
        # 1–3 targets
        if single is not None:
            interface_propose(single, targets)
        if multi is not None:
            multi_partition_propose(multi, targets)
        for i in range(n_ch):                                       # 4 commands
            io.targets[i] = targets[i]
        if not commands(slot, call, ats, t, io.targets, io.command, io.x_meas):
            return n, STEP_CONTROLLER
        if devices is not None and not devices_command(devices, n, t):
            return n, STEP_CONTROLLER
        last = n + 1                                                # 5 the commands pushed
        for i in range(n_ch):
            sp.history[last, i] = io.command[i]
        prescribed_advance(sp, last)                                # 6 the imposed motion
        if devices is not None:
            devices_prescribed(devices, sp.x, sp.v, sp.force, dt)
            devices_sense(devices, n)
        noise = io.noise[n + 1]                                     # 7 sensors
        for i in range(n_ch):
            io.x_meas[i] = sp.x[i] + noise[i, 0]
            io.f_meas[i] = io.interface[i] = sp.force[i] + noise[i, 1]
        if monitor is not None:
            monitor_update(monitor, io.targets[0], io.x_meas[0], io.f_meas[0])
        row = rows[n]                                               # 8 commit, 9 record
        if single is not None:
            interface_commit(single, n, io.interface[0])
            interface_record(single, n, row)
        if multi is not None:
            multi_partition_commit(multi, n, io.interface)
            multi_partition_record(multi, pcols, n, row)
        for i in range(n_ch):
            j = 7 * i
            row[c[j]], row[c[j + 1]] = io.targets[i], io.command[i]
            row[c[j + 2]], row[c[j + 3]] = io.x_meas[i], io.f_meas[i]
            row[c[j + 4]], row[c[j + 5]], row[c[j + 6]] = sp.x[i], sp.v[i], sp.force[i]
        j = 7 * n_ch
        if monitor is not None:
            row[io.energy_col] = monitor[1][0]
            j += 1
        for k in range(io.constants.size):
            row[c[j + k]] = io.constants[k]
        if devices is not None:
            devices_record(devices, row)
        within = True
        for i in range(io.strokes.size):
            if abs(sp.x[i]) > io.strokes[i]:
                within = False
                break
        if monitor is not None:
            within = within and monitor_within(monitor, t)
        qpos[n, :] = data_qpos
        status = end_of_step(n, within, targets, io.interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK
