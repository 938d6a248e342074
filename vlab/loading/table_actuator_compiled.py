"""A table-plus-actuator RTHS step in compiled blocks (the nine steps of :mod:`vlab.hybrid.loop`).

The unified partition (:class:`~vlab.hybrid.unified.UnifiedPartition`) on
:class:`~vlab.loading.table_actuator.TableActuatorLoading` (ub-3story's, and the
shake-table kind's ``partition.type = "unified"``). Compiled: the realistic loading system with any of its inner loops
(``actuator.control``: series-spring, effective-force, force), any force
compensator (none, the preset's default, inside the block; any other — a
user's controller — called from it, :mod:`vlab.controllers.kernel`) and the
unified partition with any of its options (every integrator shares one
kernel), and the cross-compensation of the table and the actuator
(:mod:`vlab.controllers.cross_compensation`, its kernels); and the ideal
loading system (:func:`ideal_block`).
"""

from __future__ import annotations


import numpy as np

from vlab.controllers.base import Compensator
from vlab.controllers.effective_force import EffectiveForceControl
from vlab.controllers.linear import DigitalFilter
from vlab.controllers.series_spring import SeriesSpringForceControl
from vlab.controllers.kernel import CompiledCompensator, compensate
from vlab.hybrid.loop import STEP_CONTROLLER, STEP_DIVERGED, STEP_OK, end_of_step
from vlab.controllers.cross_compensation import cross_step, cross_table_step
from vlab.hybrid.unified import (TABLE_DISP, TABLE_DISP_STATE, UnifiedPartition, unified_commit,
                                 unified_propose, unified_record)
from vlab.jit import njit
from vlab.loading.interlocks import actuators_within
from vlab.loading.delay import delayed_row
from vlab.loading.sensors import sensors_read
from vlab.specimen import advance_kernel, advance_sensed_kernel, sense_kernel
from vlab.watchdogs import watchdogs_kernel

from vlab.loading.table_actuator_kernels import (ACTUATOR_TARGET, F_COMMAND, TABLE_TARGET,
                                                drive_actuator, drive_table,
                                                effective_force_command, measure_interface,
                                                record_row, series_spring_command)


def _inner_kernels(inner):
    """``(series, series-spring kernel, force-loop kernel)``: the inner loop's, and an unused one.

    One block signature serves both inner loops: the one not in use is given
    as an inert tuple of the same types.
    """
    series = type(inner) is SeriesSpringForceControl
    if series:
        return True, inner.kernel, (np.zeros(5), np.zeros(1))
    identity = DigitalFilter.gain_only(1.0).kernel
    return False, (np.zeros(8), np.zeros(5), identity, identity), inner.kernel


def block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """``run(start, stop) -> (n_done, status)`` for :class:`~vlab.loading.table_actuator.TableActuatorLoading`, or None.

    Parameters
    ----------
    loading : TableActuatorLoading
    partition : UnifiedPartition
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    """
    wd = watchdogs_kernel(watchdogs)
    if (type(loading.inner) not in (SeriesSpringForceControl, EffectiveForceControl)
            or wd is None or type(partition) is not UnifiedPartition
            or partition.ground_disp is None):
        return None
    specimen, lk, pk = loading.specimen.kernel, loading.kernel, partition.kernel
    series, series_inner, force_inner = _inner_kernels(loading.inner)
    lcols, pcols = loading._record_columns, partition._record_columns
    interlocks, targets = loading.interlocks.kernel, np.zeros(2)
    cross = loading.cross is not None
    none = cross or type(loading.compensator) is Compensator  # in the block, or the target itself
    other = CompiledCompensator(None if none else loading.compensator)
    call = other.call
    values, i_load_cell = loading.vals, loading.i_load_cell
    # the cross-compensation's kernel and the table's lead of the ground (inert without it)
    ck = loading.cross.kernel if cross else (np.zeros(2), np.zeros(2), np.zeros(1),
                                              np.zeros(2), np.zeros(2), np.zeros(1))
    lead = (loading.ground_disp, loading._lead_i, loading._lead_f,
            float(partition.table_ground_weight))

    def run(start: int, stop: int) -> tuple[int, int]:
        return steps(start, stop, specimen, pk, pcols, lk, lcols, series, series_inner,
                     force_inner, call, values, i_load_cell, float(loading.dt), interlocks, wd, targets,
                     rows, qpos, cross, ck, lead)
    run.compensator = other           # keeps the slot registered while the block lives
    return run


@njit
def steps(start, stop, specimen, partition, pcols, loading, lcols, series, series_inner,
          force_inner, call, values, i_load_cell, dt, interlocks, watchdogs, targets, rows, qpos,
          cross, ck, lead):
    """Steps ``start … stop − 1`` of the test; ``(n_done, status)`` (:mod:`vlab.hybrid.loop`).

    ``call``: the force compensator (:mod:`vlab.controllers.kernel`), called
    with the load cell's reading ``values[i_load_cell]``; slot −1: none (the
    command is the target). ``cross``: the cross-compensation ``ck`` leads (or
    delays) both channels instead, the table's ground part read ahead by
    ``lead`` = ``(ground displacement, whole steps, fraction, its weight)``.
    """
    part_signals, signals, interface = partition[4], loading[6], loading[11]
    data_qpos = specimen[4]
    ground, lead_i, lead_f, ground_weight = lead
    last = ground.size - 1
    for n in range(start, stop):
        unified_propose(partition, n, targets)                       # 2–3 targets
        if cross:                                                    # 4–5 table servo-valve
            j = min(n + 1 + lead_i, last)
            ahead = (1.0 - lead_f) * ground[j] + lead_f * ground[min(j + 1, last)]
            x_ref = ground_weight * ahead + cross_table_step(ck, part_signals[TABLE_DISP_STATE])
        else:
            x_ref = part_signals[TABLE_DISP]
        drive_table(loading, x_ref)
        f_command = targets[1]                                       # 4 compensation
        if cross:
            f_command = cross_step(ck, f_command)
        elif call[2] >= 0:
            f_command = compensate(call, (n + 1) * dt, f_command, values[i_load_cell])
            if f_command != f_command:
                return n, STEP_CONTROLLER
        signals[F_COMMAND] = f_command
        signals[TABLE_TARGET] = targets[0]
        signals[ACTUATOR_TARGET] = targets[1]
        if series:                                                   # 4–5 inner loop, valve
            u_actuator = series_spring_command(loading, series_inner, f_command)
        else:
            u_actuator = effective_force_command(loading, force_inner, f_command)
        drive_actuator(loading, u_actuator)
        ok = advance_sensed_kernel(specimen) if n > start else advance_kernel(specimen)
        if not ok:                                                   # 6 physics
            return n, STEP_DIVERGED
        sense_kernel(specimen)                                       # 7 sensors
        measure_interface(loading, n)
        unified_commit(partition, n, interface)                      # 8 commit
        row = rows[n]                                                # 9 record, interlocks
        unified_record(partition, pcols, n, row)
        record_row(loading, lcols, row)
        qpos[n, :] = data_qpos
        status = end_of_step(n, actuators_within(interlocks), targets, interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK


def ideal_block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """``run(start, stop) -> (n_done, status)`` for an :class:`~vlab.loading.table_actuator.IdealTableActuatorLoading`, or None.

    Its ``drive`` / ``measure`` / ``record`` in one compiled loop with the
    unified partition's kernels; also for the pure-delay one
    (:class:`~vlab.loading.table_actuator.PureDelayLoading`).

    Parameters
    ----------
    loading : IdealTableActuatorLoading or PureDelayLoading
    partition : UnifiedPartition
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    """
    from vlab.loading.table_actuator import IdealTableActuatorLoading, PureDelayLoading
    wd = watchdogs_kernel(watchdogs)
    if (wd is None or type(loading) not in (IdealTableActuatorLoading, PureDelayLoading)
            or type(partition) is not UnifiedPartition):
        return None
    arr = loading.sensors
    io = (arr.kernel, arr.values, loading.qfrc, loading.interface, loading.state,
          np.asarray(loading._record_columns, dtype=np.int64), float(loading.m_built))
    delay = type(loading) is PureDelayLoading
    # the pure-delay system's history, delays (steps), step, table mass, kinematics and targets
    late = ((loading.hist, float(loading.delay_steps), float(loading.actuator_delay_steps),
             float(loading.dt), float(loading.m_platform), loading.kin, loading.targets,
             loading.delayed) if delay else
            (np.zeros((1, 3)), 0.0, 0.0, 1.0, 0.0, np.zeros(4), np.zeros(2), np.zeros(2)))
    specimen, pk, pcols = loading.specimen.kernel, partition.kernel, partition._record_columns
    data_qpos, targets = loading.specimen.data.qpos, np.zeros(2)

    def run(start: int, stop: int) -> tuple[int, int]:
        return ideal_steps(start, stop, specimen, pk, pcols, io, delay, late, data_qpos, wd,
                           targets, rows, qpos)
    return run


@njit
def ideal_steps(start, stop, specimen, partition, pcols, io, delay, late, data_qpos, watchdogs,
                targets, rows, qpos):
    """Steps ``start … stop − 1`` of the ideal (or pure-delay) loading system; ``(n_done, status)``.

    ``io``: the DAQ's kernel and values, MuJoCo's ``qfrc_applied``, the interface,
    the loading system's ``state`` (the table acceleration and the force of the
    step, m/s², N), its record columns and the built mass ``m^p`` (kg).
    ``delay``: the pure-delay system, ``late`` its history, delays, step, table
    mass, kinematics, targets as proposed and as applied.
    """
    sensors, values, qfrc, interface, state, cols, m_built = io
    hist, d_table, d_act, dt, m_table, kin, proposed, applied = late
    p_sig = partition[4]
    for n in range(start, stop):
        unified_propose(partition, n, targets)                       # 2–3 targets
        a_new, f_new = targets[0], targets[1]
        if delay:                                                    # PureDelayLoading.drive
            proposed[0], proposed[1] = targets[0], targets[1]
            hist[n + 1, 0], hist[n + 1, 1] = targets[0], targets[1]
            hist[n + 1, 2] = p_sig[TABLE_DISP]
            j = n + 1 - d_table
            applied[0] = delayed_row(hist, j, 0)
            applied[1] = delayed_row(hist, n + 1 - d_act, 1)
            x_prev = kin[0]
            kin[0] = delayed_row(hist, j, 2)
            kin[1] = (kin[0] - x_prev) / dt
            a_new, f_new = applied[0], applied[1]
        a_prev, f_prev = state[0], state[1]                          # 4–5 exact loads
        state[0], state[1] = a_new, f_new
        qfrc[0] = 0.5 * (f_prev + state[1]) - m_built * 0.5 * (a_prev + state[0])
        if not advance_kernel(specimen):                             # 6 physics
            return n, STEP_DIVERGED
        qfrc[0] = state[1] - m_built * state[0]                      # 7 exact readings
        sense_kernel(specimen)
        sensors_read(sensors, n + 1)
        a, f = state[0], state[1]
        interface[0], interface[1], interface[2] = values[0] + a, values[2], values[1]
        unified_commit(partition, n, interface)                      # 8 commit
        row = rows[n]                                                # 9 record
        unified_record(partition, pcols, n, row)
        row[cols[0]] = a
        row[cols[1]] = a
        row[cols[2]] = a
        row[cols[3]] = f
        row[cols[4]] = f
        row[cols[5]] = f
        row[cols[6]] = values[0] + a
        row[cols[7]] = values[1]
        row[cols[8]] = values[2]
        if delay:                                                    # PureDelayLoading.record
            row[cols[0]], row[cols[3]] = proposed[0], proposed[1]
            x_prev = kin[2]
            kin[2] = kin[0] + values[1]
            kin[3] = (kin[2] - x_prev) / dt
            f_t = m_table * state[0] - values[2]
            row[cols[9]], row[cols[10]], row[cols[11]] = abs(kin[0]), abs(kin[1]), abs(f_t)
            row[cols[12]], row[cols[13]], row[cols[14]] = abs(kin[2]), abs(kin[3]), abs(state[1])
        qpos[n, :] = data_qpos
        status = end_of_step(n, True, targets, interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK
