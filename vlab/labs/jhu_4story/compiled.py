"""jhu-4story's RTHS step in compiled blocks (the nine steps of :mod:`vlab.hybrid.loop`).

The force channel's compensator runs inside the block when it is one of the
library's linear filters (``none``, ``pseudo-inverse``) and the table has no
compensator; any other configuration runs the plain loop (:func:`block`
returns None).
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.base import Compensator
from vlab.controllers.force_control import PseudoInverseFeedforward
from vlab.controllers.linear import DigitalFilter, filter_step
from vlab.hybrid.loop import STEP_DIVERGED, STEP_OK, end_of_step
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
    comp = _compensator_filter(loading.compensator)
    wd = watchdogs_kernel(watchdogs)
    if (comp is None or loading.table_compensator is not None or wd is None
            or type(partition) is not ForceBasedPartition):
        return None
    specimen, lk, pk = loading.specimen.kernel, loading.kernel, partition.kernel
    lcols, pcols = loading._record_columns, partition._record_columns
    interlocks, targets = loading.interlocks.kernel, np.zeros(2)

    def run(start: int, stop: int) -> tuple[int, int]:
        return steps(start, stop, specimen, pk, pcols, lk, lcols, comp, interlocks, wd,
                     targets, rows, qpos)
    return run


@njit
def steps(start, stop, specimen, partition, pcols, loading, lcols, compensator, interlocks,
          watchdogs, targets, rows, qpos):
    """Steps ``start … stop − 1`` of the test; ``(n_done, status)`` (:mod:`vlab.hybrid.loop`)."""
    interface = loading[17]
    data_qpos = specimen[4]
    for n in range(start, stop):
        force_partition_step(partition, n, targets)                     # 2–3 targets
        f_command = filter_step(compensator, targets[1])                 # 4 compensation
        drive_valves(loading, n, loading[9][n + 1], f_command, targets)  # 4–5 servo-valves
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
