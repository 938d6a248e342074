"""jhu-4story's RTHS step in compiled blocks (the nine steps of :mod:`vlab.hybrid.loop`).

The force channel's compensator runs inside the block as its kernel when it is
one of the library's linear filters (``none``, ``pseudo-inverse``); any other
(a user's controller) is called from the block (:mod:`vlab.controllers.kernel`).
Another partition or a compensator on the table's reference runs the plain
loop (:func:`block` returns None).
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.base import Compensator
from vlab.controllers.force_control import PseudoInverseFeedforward
from vlab.controllers.linear import DigitalFilter, filter_step
from vlab.controllers.kernel import CompiledCompensator, compensate
from vlab.hybrid.loop import STEP_CONTROLLER, STEP_DIVERGED, STEP_OK, end_of_step
from vlab.hybrid.partition import (ForceBasedPartition, force_partition_commit,
                                   force_partition_record, force_partition_step)
from vlab.jit import njit
from vlab.loading.interlocks import actuators_within
from vlab.specimen import advance_kernel, advance_sensed_kernel, sense_kernel
from vlab.watchdogs import watchdogs_kernel

from .kernels import drive_valves, measure_interface, record_row

_IDENTITY = DigitalFilter.gain_only(1.0)


def _compensator_filter(compensator):
    """The kernel of a force compensator that is a linear filter of the target, or None."""
    if type(compensator) is PseudoInverseFeedforward:
        return compensator.filter.kernel
    if type(compensator) is Compensator:          # "none": the command is the target
        return DigitalFilter.gain_only(1.0).kernel
    return None


def block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """``run(start, stop) -> (n_done, status)`` for :class:`~.loading.TableForceLoading`, or None.

    Parameters
    ----------
    loading : TableForceLoading
    partition : ForceBasedPartition
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    """
    wd = watchdogs_kernel(watchdogs)
    if (wd is None or loading.table_compensator is not None
            or type(partition) is not ForceBasedPartition):
        return None
    comp = _compensator_filter(loading.compensator)
    other = CompiledCompensator(loading.compensator if comp is None else None)
    specimen, lk, pk = loading.specimen.kernel, loading.kernel, partition.kernel
    lcols, pcols = loading._record_columns, partition._record_columns
    interlocks, targets, dt = loading.interlocks.kernel, np.zeros(2), float(loading.dt)

    def run(start: int, stop: int) -> tuple[int, int]:
        return steps(start, stop, specimen, pk, pcols, lk, lcols, comp,
                     other.call, interlocks, wd, targets, dt, rows, qpos)
    run.compensator = other           # keeps the slot registered while the block lives
    return run


@njit
def steps(start, stop, specimen, partition, pcols, loading, lcols, compensator, call,
          interlocks, watchdogs, targets, dt, rows, qpos):
    """Steps ``start … stop − 1`` of the test; ``(n_done, status)`` (:mod:`vlab.hybrid.loop`).

    ``compensator`` is the force compensator's filter kernel, or None: the
    compensator of ``call`` (:mod:`vlab.controllers.kernel`) is called.
    """
    interface, disp_ref, signals = loading[17], loading[9], loading[12]
    data_qpos = specimen[4]
    for n in range(start, stop):
        force_partition_step(partition, n, targets)                     # 2–3 targets
        if compensator is None:                                          # 4 compensation
            f_command = compensate(call, (n + 1) * dt, targets[1], signals[1])
            if f_command != f_command:
                return n, STEP_CONTROLLER
        else:
            f_command = filter_step(compensator, targets[1])
        drive_valves(loading, n, disp_ref[n + 1], f_command, targets)   # 4–5 servo-valves
        ok = advance_sensed_kernel(specimen) if n > start else advance_kernel(specimen)
        if not ok:                                                       # 6 physics
            return n, STEP_DIVERGED
        sense_kernel(specimen)                                           # 7 sensors
        measure_interface(loading, n)
        force_partition_commit(partition, interface)                     # 8 commit
        row = rows[n]                                                    # 9 record, interlocks
        force_partition_record(partition, pcols, n, row)
        record_row(loading, lcols, n, row)
        qpos[n, :] = data_qpos
        status = end_of_step(n, actuators_within(interlocks), targets, interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK
