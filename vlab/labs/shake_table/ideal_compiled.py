"""A shake-table lab's ideal and pure-delay steps in compiled blocks.

The ideal loading system (:class:`~.loading.IdealLoading`, ``--ideal``: the
table's acceleration imposed exactly as the apparent gravity, the force
actuator's target on the top floor) and the pure-delay one
(:class:`~.pure_delay.PureDelayLoading`, ``table.model = pure-delay``: the
same, ``τ`` late), with each of the kind's partitions — the conventional test
(:class:`~.partitions.ConventionalTablePartition`), the table under a computed
support (:class:`~.partitions.SupportTablePartition`) and the force-based
partition (:class:`~vlab.hybrid.partition.ForceBasedPartition`) — on a
matrix integrator. The block is ``drive`` / ``measure`` / ``record`` of those
classes in one loop; their arrays (and MuJoCo's gravity and applied force,
the same memory as the model's) are handed over by name
(:class:`IdealIO`, :class:`DelayIO`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vlab.hybrid.displacement_partition import (displacement_commit,
                                                displacement_interface_acceleration,
                                                displacement_propose, displacement_record)
from vlab.hybrid.loop import STEP_DIVERGED, STEP_OK, end_of_step
from vlab.hybrid.partition import (force_partition_commit, force_partition_record,
                                   force_partition_step)
from vlab.jit import njit
from vlab.loading.delay import delayed_row
from vlab.loading.sensors import sensors_read
from vlab.specimen import advance_kernel, sense_kernel
from vlab.watchdogs import watchdogs_kernel

from .compiled import _partition_state


class IdealIO(NamedTuple):
    """The arrays of an :class:`~.loading.IdealLoading` (its own, MuJoCo's, the DAQ's)."""

    sig: np.ndarray             # mean and end table acc (m/s²), disp target (m), previous and current force (N)
    interface: np.ndarray
    gravity: np.ndarray         # model.opt.gravity (the table's acceleration, −a along x)
    xfrc: np.ndarray            # data.xfrc_applied of the top floor (zeros(6): no force channel)
    ground_acc: np.ndarray      # target ground acceleration per loop step, m/s²
    disp_ref: np.ndarray        # the table's displacement reference (force partition), m
    force: bool                 # a force channel
    i_load_cell: int            # DAQ position of the specimen's load cell (−1: none)
    i_top: int                  # … of the top floor's accelerometer
    sensors: tuple              # SensorArray.kernel
    values: np.ndarray          # its values
    qadr: np.ndarray            # the storey joints' qpos addresses
    iacc: np.ndarray            # the floor accelerometers' DAQ positions
    irec: np.ndarray            # the DAQ positions a seed analysis records (daq.* columns)
    data_qpos: np.ndarray
    columns: np.ndarray         # its record columns (:meth:`IdealLoading.columns` order)


class DelayIO(NamedTuple):
    """What :class:`~.pure_delay.PureDelayLoading` adds: the history, the delays, the kinematics."""

    hist: np.ndarray            # (n_steps + 2, 4): mean acc, end acc, disp target, force
    d_table: float              # the table's delay, steps
    d_force: float              # the force actuator's, steps
    dt: float
    m_table: float              # rigid mass on the table, kg
    m_floors: np.ndarray        # the factors of the table's inertia terms (the storeys' masses, kg)
    i_inertia: np.ndarray       # … their DAQ positions (the floor accelerometers)
    kin: np.ndarray             # stroke, velocity, force of the table; the force channel's


def ideal_io(loading) -> IdealIO:
    """:class:`IdealIO` of an :class:`~.loading.IdealLoading` (or a pure-delay one).

    Parameters
    ----------
    loading : IdealLoading
    """
    arr, floors = loading.sensors, loading.floors
    return IdealIO(loading.sig, loading.interface, loading.gravity,
                   loading.xfrc if loading.force else np.zeros(6), loading.ground_acc,
                   loading.disp_ref if loading.force else np.zeros(1), bool(loading.force),
                   int(loading._i_lc), int(loading._i_top), arr.kernel, arr.values,
                   np.array(floors.qadr, dtype=np.int64), np.array(floors.iacc, dtype=np.int64),
                   np.array(loading.daq.index, dtype=np.int64),
                   loading.specimen.data.qpos, np.asarray(loading._record_columns, dtype=np.int64))


def delay_io(loading) -> DelayIO:
    """:class:`DelayIO` of a :class:`~.pure_delay.PureDelayLoading`.

    Parameters
    ----------
    loading : PureDelayLoading
    """
    return DelayIO(loading.hist, float(loading.d_table), float(loading.d_force),
                   float(loading.dt), float(loading.m_table),
                   np.ascontiguousarray(loading.m_floors, dtype=float), loading.i_inertia,
                   loading.kin)


def block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs, delay: bool):
    """``run(start, stop) -> (n_done, status)`` for an ideal (or pure-delay) loading system, or None.

    Parameters
    ----------
    loading : IdealLoading or PureDelayLoading
    partition : ConventionalTablePartition, SupportTablePartition or ForceBasedPartition
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    delay : bool
        ``loading`` is a :class:`~.pure_delay.PureDelayLoading`.
    """
    wd = watchdogs_kernel(watchdogs)
    parts = _partition_state(partition)
    if wd is None or parts is None or (parts[2] is not None) != loading.force:
        return None
    conventional, support, force_based = parts
    io = ideal_io(loading)
    pure_delay = delay_io(loading) if delay else None
    specimen = loading.specimen.kernel
    targets = np.zeros(2 if loading.force else 1)
    acc = np.zeros(2)

    def run(start: int, stop: int) -> tuple[int, int]:
        return steps(start, stop, conventional, support, force_based, io, pure_delay, specimen,
                     wd, targets, acc, rows, qpos)
    return run


@njit
def steps(start, stop, conventional, support, force_based, io, delay, specimen, watchdogs,
          targets, acc, rows, qpos):
    """Steps ``start … stop − 1``; ``(n_done, status)`` (:mod:`vlab.hybrid.loop`).

    Parameters
    ----------
    conventional, support, force_based : tuple or None
        The partition's state, in the slot of its type (the others None;
        :func:`.compiled._partition_state`).
    io : IdealIO
    delay : DelayIO or None
        The pure-delay loading system's (None: the ideal one).
    specimen : tuple
        :attr:`vlab.specimen.Specimen.kernel` (RK4: each step ``advance_kernel``).
    acc : ndarray, shape (2,)
        Scratch: the support's interface acceleration (mean, end).
    """
    s, c, values = io.sig, io.columns, io.values
    n_floors = io.qadr.size
    for n in range(start, stop):
        # 1–3: the partition's targets
        if conventional is not None:
            ground_disp, ground_vel, ground_acc_table, _ga, sig, _pc = conventional
            sig[0], sig[1], sig[2] = ground_disp[n + 1], ground_vel[n + 1], ground_acc_table[n + 1]
            targets[0] = sig[0]
        if support is not None:
            displacement_propose(support[0], n, targets)
        if force_based is not None:
            force_partition_step(force_based[0], n, targets)
        # 4–5: the table's (and the force's) exact loads (IdealLoading.drive)
        if io.force:
            a0, a1 = io.ground_acc[n], io.ground_acc[n + 1]
            s[0], s[1], s[2] = 0.5 * (a0 + a1), a1, io.disp_ref[n + 1]
            s[3], s[4] = s[4], targets[1]
            io.xfrc[0] = 0.5 * (s[3] + s[4])
        else:
            if conventional is not None:
                g = conventional[3]
                s[0], s[1] = 0.5 * (g[n] + g[n + 1]), g[n + 1]
            if support is not None:
                displacement_interface_acceleration(support[0], n, acc)
                s[0], s[1] = acc[0], acc[1]
            s[2] = targets[0]
        io.gravity[0] = -s[0]
        if delay is not None:                       # PureDelayLoading.drive: τ late
            h = delay.hist
            h[n + 1, 0], h[n + 1, 1], h[n + 1, 2] = s[0], s[1], s[2]
            jt = n + 1 - delay.d_table
            s[0], s[1], s[2] = delayed_row(h, jt, 0), delayed_row(h, jt, 1), delayed_row(h, jt, 2)
            io.gravity[0] = -s[0]
            if io.force:
                h[n + 1, 3] = targets[1]
                jf = n + 1 - delay.d_force
                s[4] = delayed_row(h, jf, 3)
                s[3] = delayed_row(h, jf - 1.0, 3)
                io.xfrc[0] = 0.5 * (s[3] + s[4])
        # 6: physics
        if not advance_kernel(specimen):
            return n, STEP_DIVERGED
        # 7: exact readings at the end of the step
        io.gravity[0] = -s[1]
        if io.force:
            io.xfrc[0] = s[4]
        sense_kernel(specimen)
        sensors_read(io.sensors, n + 1)
        if io.force:
            io.interface[0] = values[io.i_top]
        elif io.i_load_cell >= 0:
            io.interface[0] = -values[io.i_load_cell]
        # 8: commit; 9: record
        row = rows[n]
        if conventional is not None:
            ground_acc, sig, pcols = conventional[3], conventional[4], conventional[5]
            row[pcols[0]], row[pcols[1]], row[pcols[2]] = ground_acc[n + 1], sig[1], sig[2]
        if support is not None:
            displacement_commit(support[0], n, io.interface)
            displacement_record(support[0], support[1], n, row)
            floor_cols, x, a = support[2], support[3], support[4]
            for i in range(x.size):
                row[floor_cols[2 * i]] = x[i]
                row[floor_cols[2 * i + 1]] = a[i]
        if force_based is not None:
            force_partition_commit(force_based[0], io.interface)
            force_partition_record(force_based[0], force_based[1], n, row)
        row[c[0]] = row[c[2]] = row[c[5]] = s[1]
        row[c[1]] = row[c[3]] = row[c[4]] = s[2]
        x_floor = 0.0
        for j in range(n_floors):
            x_floor += io.data_qpos[io.qadr[j]]
            row[c[6 + 2 * j]] = x_floor
            row[c[7 + 2 * j]] = values[io.iacc[j]]
        for j in range(io.irec.size):
            row[c[6 + 2 * n_floors + j]] = values[io.irec[j]]
        if io.force:
            k = 6 + 2 * n_floors + io.irec.size
            row[c[k]] = row[c[k + 1]] = row[c[k + 2]] = s[4]
        if delay is not None:                       # PureDelayLoading.record: the kinematics
            kin, dt = delay.kin, delay.dt
            base = c.size - (6 if io.force else 3)
            x_prev = kin[0]
            kin[0] = s[2]
            row[c[base]], row[c[base + 1]] = abs(kin[0]), abs((kin[0] - x_prev) / dt)
            f = 0.0
            for j in range(delay.m_floors.size):
                f += delay.m_floors[j] * values[delay.i_inertia[j]]
            row[c[base + 2]] = abs(delay.m_table * s[1] + f)
            if io.force:
                top = 0.0
                for j in range(n_floors):
                    top += io.data_qpos[io.qadr[j]]
                top += kin[0]
                top_prev = kin[3]
                kin[3] = top
                row[c[base + 3]], row[c[base + 4]] = abs(top), abs((top - top_prev) / dt)
                row[c[base + 5]] = abs(s[4])
        qpos[n, :] = io.data_qpos
        status = end_of_step(n, True, targets, io.interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK
