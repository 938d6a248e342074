"""A shake-table lab's RTHS step in compiled blocks (the nine steps of :mod:`vlab.hybrid.loop`).

The realistic loading system (:class:`~.loading.TableLoading`) of any
shake-table lab file — the table's controller (``table.control``: the PID
servo with velocity feed-forward and Δp stabilisation, or three-variable
control, :func:`vlab.loading.tvc.table_control_step`) and servo-valve, and with ``partition.type = "force"`` the
force actuator's loop (:class:`~vlab.controllers.effective_force.EffectiveForceControl`)
and valve — with each of the kind's partitions: the conventional test
(:class:`~.partitions.ConventionalTablePartition`), the table under a
computed support (:class:`~.partitions.SupportTablePartition`) and the
force-based partition (:class:`~vlab.hybrid.partition.ForceBasedPartition`), on
a matrix integrator. A table or force compensator, the library's or a user's,
is called from the block (:mod:`vlab.controllers.kernel`); none is the target
itself. The ideal and pure-delay loading systems have their own block
(:mod:`.ideal_compiled`).

The block is :meth:`TableLoading.drive` / ``measure`` / ``record`` in one
loop; the loading system's arrays are handed over by name (:func:`block`).
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.effective_force import effective_force_step
from vlab.controllers.kernel import CompiledCompensator, compensate
from vlab.hybrid.displacement_partition import (displacement_commit, displacement_propose,
                                                displacement_record)
from vlab.hybrid.integrators import is_matrix_integrator
from vlab.hybrid.loop import STEP_CONTROLLER, STEP_DIVERGED, STEP_OK, end_of_step
from vlab.hybrid.partition import (ForceBasedPartition, force_partition_commit,
                                   force_partition_record, force_partition_step)
from vlab.jit import njit
from vlab.loading.hydraulics import servo_valve_flow
from vlab.loading.interlocks import actuators_within
from vlab.loading.sensors import sensors_read
from vlab.loading.tvc import table_control_step
from vlab.specimen import advance_kernel, advance_sensed_kernel, sense_kernel
from vlab.watchdogs import watchdogs_kernel

from .loop_shaping import loop_shaping_step
from .partitions import ConventionalTablePartition, SupportTablePartition


def _partition_state(partition):
    """``(conventional, support, force)``: the partition's kernel state in its slot, None in the others."""
    cols = np.asarray(partition._cols, dtype=np.int64)
    if type(partition) is ConventionalTablePartition:
        return (partition.ground_disp, partition.ground_vel, partition.ground_acc_table,
                partition.ground_acc, partition._sig, cols), None, None
    if not is_matrix_integrator(partition.integrator):
        return None
    if type(partition) is SupportTablePartition:
        integ = partition.integrator
        return None, (partition.kernel, cols[:8], cols[8:], integ.x, integ.a), None
    if type(partition) is ForceBasedPartition:
        return None, None, (partition.kernel, partition._record_columns)
    return None




def block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """``run(start, stop) -> (n_done, status)`` for a :class:`~.loading.TableLoading`, or None.

    Parameters
    ----------
    loading : TableLoading
    partition : ConventionalTablePartition, SupportTablePartition or ForceBasedPartition
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    """
    wd = watchdogs_kernel(watchdogs)
    parts = _partition_state(partition)
    if wd is None or parts is None or (parts[2] is not None) != loading.force:
        return None
    conventional, support, force_based = parts
    sp, arr = loading.specimen, loading.sensors
    tcomp = CompiledCompensator(loading.table_compensator)
    fcomp = CompiledCompensator(loading.force_compensator if loading.force else None)
    if loading.force:
        valves = (loading.valves[0].kernel, loading.valves[1].kernel)
        # the effective-force loop's kernel, or (loop shaping, run as ``shaped``) one of its shape
        effective = ((np.zeros(5), np.zeros(1)) if loading.shaped else loading.force_loop.kernel)
        force = (effective, loading.disp_ref, loading.vel_ref, loading.acc_ref,
                 np.array(loading._i_f, dtype=np.int64), int(loading.i_force))
    else:
        valves = (loading.valve.kernel, loading.valve.kernel)        # the second unused
        force = None
    d = sp.data
    table = (loading.servo.kernel, valves, int(loading.i_table),
             np.array(loading._i, dtype=np.int64), int(loading._i_lc))
    mujoco_io = (sp.ctrl, sp.actuator_force, d.actuator_length, d.actuator_velocity)
    daq = (arr.kernel, arr.values, arr.true_values)
    floors = (np.array(loading.floors.qadr, dtype=np.int64),
              np.array(loading.floors.iacc, dtype=np.int64), d.qpos,
              np.array(loading.daq.index, dtype=np.int64),
              np.array(loading.daq.raw_adr, dtype=np.int64), d.sensordata)
    calls, dt = (tcomp.call, fcomp.call), float(loading.dt)
    signals, interface, lcols = loading.sig, loading.interface, loading._record_columns
    specimen, interlocks = sp.kernel, loading.interlocks.kernel
    targets = np.zeros(2 if loading.force else 1)
    shaped = loading.force_loop.kernel if loading.force and loading.shaped else None
    lvdts = np.array(loading.floors.ilvdt, dtype=np.int64)

    def run(start: int, stop: int) -> tuple[int, int]:
        return steps(start, stop, conventional, support, force_based, table, force, calls, dt,
                     mujoco_io, daq, floors, signals, interface, lcols, specimen, interlocks, wd,
                     targets, rows, qpos, shaped, lvdts)
    run.compensators = (tcomp, fcomp)     # keeps their slots registered while the block lives
    return run


@njit
def steps(start, stop, conventional, support, force_based, table, force, calls, dt, mujoco_io,
          daq, floors, signals, interface, lcols, specimen, interlocks, watchdogs, targets, rows,
          qpos, shaped, lvdts):
    """Steps ``start … stop − 1``; ``(n_done, status)`` (:mod:`vlab.hybrid.loop`).

    Parameters
    ----------
    conventional, support, force_based : tuple or None
        The partition's state, in the slot of its type (the others None).
    table : tuple
        Table controller kernel (:class:`~vlab.loading.tvc.TableController`), the two valve kernels (table, force), the table's
        MJCF actuator, the DAQ positions of table LVDT, Δp force and
        accelerometer, the support load cell's (−1: none).
    force : tuple or None
        Force loop kernel, the table's displacement reference (disp, vel, acc),
        the DAQ positions of the force load cell, piston velocity and top
        accelerometer, the force actuator.
    calls : (tuple, tuple)
        Table and force compensators (:attr:`vlab.controllers.kernel.CompiledCompensator.call`);
        slot −1: none.
    signals : ndarray
        :attr:`TableLoading.sig`.
    shaped : tuple or None
        The loop-shaping force loop's kernel (:func:`.loop_shaping.loop_shaping_step`),
        or None: the effective-force loop of ``force``.
    lvdts : ndarray of int
        DAQ positions of the storeys' LVDTs (empty: the floors from the joints).
    """
    servo, valves, i_table, i_daq, i_load_cell = table
    ctrl, actuator_force, length, velocity = mujoco_io
    sensors, values, true_values = daq
    qadr, iacc, data_qpos, irec, raw_adr, sensordata = floors
    table_call, force_call = calls
    s = signals
    n_floors = qadr.size
    for n in range(start, stop):
        t = (n + 1) * dt
        # 1–3: the partition's targets
        if conventional is not None:
            ground_disp, ground_vel, ground_acc_table, _ga, sig, _pc = conventional
            sig[0], sig[1], sig[2] = ground_disp[n + 1], ground_vel[n + 1], ground_acc_table[n + 1]
            targets[0] = sig[0]
            x_t, v_t, a_t = sig[0], sig[1], sig[2]
        if support is not None:
            displacement_propose(support[0], n, targets)
            sig = support[0][7]
            x_t, v_t, a_t = targets[0], sig[1], sig[2]
        if force_based is not None:
            force_partition_step(force_based[0], n, targets)
        if force is not None:
            x_t, v_t, a_t = force[1][n + 1], force[2][n + 1], force[3][n + 1]
        # 4–5: compensation, the table servo (and the force loop), the valves
        x_c = x_t
        if table_call[2] >= 0:
            x_c = compensate(table_call, t, x_t, s[0])
            if x_c != x_c:
                return n, STEP_CONTROLLER
        u_d = table_control_step(servo, x_c, v_t, s[0], s[2], s[1])
        s[6], s[7], s[8], s[9] = a_t, x_t, x_c, u_d
        if force is not None:
            f_t = targets[1]
            f_c = f_t
            if force_call[2] >= 0:
                f_c = compensate(force_call, t, f_t, s[3])
                if f_c != f_c:
                    return n, STEP_CONTROLLER
            if shaped is not None:
                u_f = loop_shaping_step(shaped, f_c, s[3], u_d, s[1])
            else:
                u_f = effective_force_step(force[0], f_c, s[3], s[4], s[5])
            s[10], s[11], s[12] = f_t, f_c, u_f
            i_force = force[5]
            ctrl[i_table] = servo_valve_flow(valves[0], u_d, actuator_force[i_table])
            ctrl[i_force] = servo_valve_flow(valves[1], u_f, actuator_force[i_force])
        else:
            ctrl[i_table] = servo_valve_flow(valves[0], u_d, actuator_force[i_table])
        # 6: physics
        ok = advance_sensed_kernel(specimen) if n > start else advance_kernel(specimen)
        if not ok:
            return n, STEP_DIVERGED
        # 7: sensors, the interface value
        sense_kernel(specimen)
        sensors_read(sensors, n + 1)
        s[0], s[1], s[2] = values[i_daq[0]], values[i_daq[1]], values[i_daq[2]]
        if force is not None:
            j = force[4]
            s[3], s[5] = values[j[0]], values[j[2]]
            s[4] = values[j[1]] if j[1] >= 0 else 0.0
            interface[0] = s[5]
        elif i_load_cell >= 0:
            interface[0] = -values[i_load_cell]
        # 8: commit; 9: record, interlocks
        row = rows[n]
        if conventional is not None:
            ground_acc, sig, pcols = conventional[3], conventional[4], conventional[5]
            row[pcols[0]], row[pcols[1]], row[pcols[2]] = ground_acc[n + 1], sig[1], sig[2]
        if support is not None:
            displacement_commit(support[0], n, interface)
            displacement_record(support[0], support[1], n, row)
            floor_cols, x, a = support[2], support[3], support[4]
            for i in range(x.size):
                row[floor_cols[2 * i]] = x[i]
                row[floor_cols[2 * i + 1]] = a[i]
        if force_based is not None:
            force_partition_commit(force_based[0], interface)
            force_partition_record(force_based[0], force_based[1], n, row)
        c = lcols
        row[c[0]], row[c[1]], row[c[2]] = s[6], s[8], s[2]
        row[c[3]], row[c[4]], row[c[5]] = s[7], s[0], true_values[i_daq[2]]
        row[c[6]], row[c[7]] = s[9], length[i_table]
        row[c[8]], row[c[9]] = velocity[i_table], actuator_force[i_table]
        x_floor = 0.0
        for j in range(n_floors):
            x_floor += values[lvdts[j]] if lvdts.size else data_qpos[qadr[j]]
            row[c[10 + 2 * j]] = x_floor
            row[c[11 + 2 * j]] = values[iacc[j]]
        for j in range(irec.size):                  # a seed analysis's daq.* and raw columns
            row[c[10 + 2 * n_floors + j]] = values[irec[j]]
        for j in range(raw_adr.size):
            row[c[10 + 2 * n_floors + irec.size + j]] = sensordata[raw_adr[j]]
        if force is not None:
            k, i_force = 10 + 2 * n_floors + irec.size + raw_adr.size, force[5]
            row[c[k]], row[c[k + 1]], row[c[k + 2]], row[c[k + 3]] = s[10], s[11], s[3], s[12]
            row[c[k + 4]], row[c[k + 5]] = length[i_force], velocity[i_force]
            row[c[k + 6]] = actuator_force[i_force]
        qpos[n, :] = data_qpos
        status = end_of_step(n, actuators_within(interlocks), targets, interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK
