"""berkeley-insulator's RTHS step in compiled blocks (the nine steps of :mod:`vlab.hybrid.loop`).

The table's compensator runs inside the block as its kernel when it is the
feed-forward error compensator (the preset's default); any other (another of
the library, a user's controller) is called from the block
(:mod:`vlab.controllers.kernel`). The table controller may be either
(displacement PID or three-variable control), the support's integrator any of
:mod:`vlab.hybrid.integrators`. The ideal table (``--ideal``) runs compiled too
(:func:`ideal_block`). Another partition or integrator runs the plain loop
(:func:`block` returns None).
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.feedforward_error import FeedforwardError, feedforward_error_step
from vlab.hybrid.displacement_partition import (DisplacementPartition, displacement_commit,
                                                displacement_propose, displacement_record)
from vlab.hybrid.integrators import is_matrix_integrator
from vlab.controllers.kernel import CompiledCompensator, compensate
from vlab.hybrid.loop import STEP_CONTROLLER, STEP_DIVERGED, STEP_OK, end_of_step
from vlab.jit import njit
from vlab.loading.interlocks import actuators_within
from vlab.specimen import advance_kernel
from vlab.watchdogs import watchdogs_kernel

from .kernels import ideal_drive, ideal_measure, ideal_record, rig_drive, table_measure, table_record


def _compensator_kernel(compensator):
    """The kernel of the table's compensator when it has one (feed-forward error), or None."""
    cls = type(compensator)
    if (isinstance(compensator, FeedforwardError) and cls.step is FeedforwardError.step
            and cls.error_estimate is FeedforwardError.error_estimate):
        return compensator.kernel
    return None


def block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """``run(start, stop) -> (n_done, status)`` for :class:`~.loading.TableLoading`, or None.

    Parameters
    ----------
    loading : TableLoading
    partition : DisplacementPartition
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    """
    wd = watchdogs_kernel(watchdogs)
    if (wd is None or type(partition) is not DisplacementPartition
            or not is_matrix_integrator(partition.integrator)):
        return None
    comp = _compensator_kernel(loading.compensator)
    other = CompiledCompensator(loading.compensator if comp is None else None)
    call = other.call
    pk, pcols = partition.kernel, np.array(partition._cols, dtype=np.int64)
    rig, channels, signals = loading.rig.kernel, loading.channels, loading.signals
    lcols, interface, measured = loading._record_columns, loading.interface, loading.rig.signals
    interlocks, targets, dt = loading.interlocks.kernel, np.zeros(1), float(loading.rig.dt)

    def run(start: int, stop: int) -> tuple[int, int]:
        return steps(start, stop, pk, pcols, comp, call, rig, channels, signals, measured, lcols,
                     interface, interlocks, wd, targets, dt, rows, qpos)
    run.compensator = other           # keeps the slot registered while the block lives
    return run


@njit
def steps(start, stop, partition, pcols, compensator, call, rig, channels, signals, measured,
          lcols, interface, interlocks, watchdogs, targets, dt, rows, qpos):
    """Steps ``start … stop − 1`` of the test; ``(n_done, status)`` (:mod:`vlab.hybrid.loop`).

    ``compensator`` is the feed-forward error kernel, or None: the table's
    compensator of ``call`` is called with the LVDT reading ``measured[0]``.
    """
    specimen = rig[5]
    data_qpos = specimen[4]
    for n in range(start, stop):
        displacement_propose(partition, n, targets)                     # 1–3 table target
        signals[0] = targets[0]
        if compensator is None:                                          # 4 compensation
            signals[1] = compensate(call, (n + 1) * dt, targets[0], measured[0])
            if signals[1] != signals[1]:
                return n, STEP_CONTROLLER
        else:
            signals[1] = feedforward_error_step(compensator, targets[0])
        rig_drive(rig, signals[1])                                       # 4–5 servo-valve
        if not advance_kernel(specimen):                                 # 6 physics
            return n, STEP_DIVERGED
        table_measure(rig, channels, n, interface)                       # 7 sensors
        displacement_commit(partition, n, interface)                     # 8 commit
        row = rows[n]                                                    # 9 record, interlocks
        displacement_record(partition, pcols, n, row)
        table_record(rig, channels, signals, lcols, row)
        qpos[n, :] = data_qpos
        status = end_of_step(n, actuators_within(interlocks), targets, interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK


def ideal_block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """``run(start, stop) -> (n_done, status)`` for :class:`~.loading.IdealTableLoading`, or None.

    Parameters
    ----------
    loading : IdealTableLoading
    partition : DisplacementPartition
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    """
    wd = watchdogs_kernel(watchdogs)
    if (wd is None or partition is not loading.partition
            or type(partition) is not DisplacementPartition
            or not is_matrix_integrator(partition.integrator)):
        return None
    pk, pcols = partition.kernel, np.array(partition._cols, dtype=np.int64)
    ideal, lcols, interface = loading.kernel, loading._record_columns, loading.interface
    targets = np.zeros(1)

    def run(start: int, stop: int) -> tuple[int, int]:
        return ideal_steps(start, stop, pk, pcols, ideal, lcols, interface, wd, targets, rows, qpos)
    return run


@njit
def ideal_steps(start, stop, partition, pcols, ideal, lcols, interface, watchdogs, targets, rows,
                qpos):
    """Steps ``start … stop − 1`` on the ideal table; ``(n_done, status)`` (no interlocks)."""
    specimen = ideal[2]
    data_qpos = specimen[4]
    for n in range(start, stop):
        displacement_propose(partition, n, targets)                     # 1–3 table target
        ideal_drive(ideal, n, targets[0])                                # 4–5 imposed acceleration
        if not advance_kernel(specimen):                                 # 6 physics
            return n, STEP_DIVERGED
        ideal_measure(ideal, n, interface)                               # 7 sensors
        displacement_commit(partition, n, interface)                     # 8 commit
        row = rows[n]                                                    # 9 record
        displacement_record(partition, pcols, n, row)
        ideal_record(ideal, lcols, row)
        qpos[n, :] = data_qpos
        status = end_of_step(n, True, targets, interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK
