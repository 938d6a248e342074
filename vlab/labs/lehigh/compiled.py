"""The Lehigh labs' RTHS step in compiled blocks (the nine steps of :mod:`vlab.hybrid.loop`).

The realistic loading system (:class:`~.loading.DBFLoading`) runs inside the
block with any actuator control: vlab's model-based controller
(``mimo-model-based`` or ``diagonal-model-based``) on the channels in actuator
order as its kernel, any other (SISO compensators, a user's MIMO controller)
called from the block on the block's arrays (:mod:`vlab.controllers.kernel`). The damper law (passive, clipped-optimal
or overdriven clipped-optimal), the MR dampers and the frame's physics
substeps are always compiled. The ideal loading system (:class:`~.loading.IdealDBFLoading`,
floors on a prescribed path, no actuators) has its own block, :func:`ideal_steps`.
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.mimo_model_based import DiagonalModelBased, MimoModelBased, mimo_model_based_step
from vlab.controllers.kernel import PythonCompensator, python_step_arrays
from vlab.hybrid.loop import STEP_CONTROLLER, STEP_DIVERGED, STEP_OK, end_of_step
from vlab.hybrid.multi_actuator_partition import (MultiActuatorPartition, multi_partition_commit,
                                                  multi_partition_propose, multi_partition_record)
from vlab.jit import njit
from vlab.loading.interlocks import actuators_within, drifts_within
from vlab.loading.sensors import sensors_read
from vlab.watchdogs import watchdogs_kernel

from .kernels import (dbf_drive_dampers, dbf_drive_servos, dbf_measure, dbf_record, ideal_drive,
                      ideal_measure, ideal_record)
from .specimen import damper_specimen_advance, damper_specimen_sense


def _controller_kernel(controller):
    """The kernel of the actuator control when it is vlab's model-based MIMO controller, or None."""
    mimo = controller.mimo
    if type(mimo) not in (MimoModelBased, DiagonalModelBased) or controller._order is not None:
        return None
    return mimo.kernel


def block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """``run(start, stop) -> (n_done, status)`` for :class:`~.loading.DBFLoading`, or None.

    Parameters
    ----------
    loading : DBFLoading
    partition : MultiActuatorPartition
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    """
    wd = watchdogs_kernel(watchdogs)
    if (wd is None or type(partition) is not MultiActuatorPartition
            or loading.specimen.prescribed is not None):
        return None
    frame, pk, lk = loading.specimen.frame_kernel, partition.kernel, loading.kernel
    pcols, lcols = partition._record_columns, loading._record_columns
    actuators, drifts = loading.interlocks.kernel, loading.drift_interlock.kernel
    targets = np.zeros(len(partition.channels))
    controller = _controller_kernel(loading.controller)
    python = None if controller is not None else PythonCompensator(
        loading.controller, (targets, loading.x_meas, loading.u_cmd))
    slot, dt = -1 if python is None else python.slot, float(loading.dt)

    def run(start: int, stop: int) -> tuple[int, int]:
        return steps(start, stop, frame, pk, pcols, lk, lcols, controller, slot, dt, actuators,
                     drifts, wd, targets, rows, qpos)
    run.compensator = python          # keeps the slot registered while the block lives
    return run


@njit
def steps(start, stop, frame, partition, pcols, loading, lcols, controller, slot, dt, actuators,
          drifts, watchdogs, targets, rows, qpos):
    """Steps ``start … stop − 1`` of the test; ``(n_done, status)`` (:mod:`vlab.hybrid.loop`).

    ``controller`` is the model-based MIMO kernel, or None: the actuator
    control in ``slot`` is called on ``targets`` and the loading system's
    measured displacements and commands.
    """
    loading_targets, x_meas, u_cmd = loading[4], loading[5], loading[7]
    sensors, interface = loading[14], loading[17]
    data_qpos = frame[4]
    for n in range(start, stop):
        multi_partition_propose(partition, targets)                  # 2–3 targets
        dbf_drive_dampers(loading, n)                                # 4 damper law
        loading_targets[:] = targets
        if controller is None:                                       # 4 compensation
            if not python_step_arrays(slot, (n + 1) * dt):
                return n, STEP_CONTROLLER
        else:
            mimo_model_based_step(controller, targets, x_meas, u_cmd)
        dbf_drive_servos(loading)                                    # 5 servo-loops, valves
        if not damper_specimen_advance(frame):                       # 6 physics
            return n, STEP_DIVERGED
        damper_specimen_sense(frame)                                 # 7 sensors
        sensors_read(sensors, n + 1)
        dbf_measure(loading, sensors[6], n)
        multi_partition_commit(partition, n, interface)              # 8 commit
        row = rows[n]                                                # 9 record, interlocks
        multi_partition_record(partition, pcols, n, row)
        dbf_record(loading, lcols, row)
        qpos[n, :] = data_qpos
        within = actuators_within(actuators) and drifts_within(drifts)
        status = end_of_step(n, within, targets, interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK


def ideal_block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """``run(start, stop) -> (n_done, status)`` for :class:`~.loading.IdealDBFLoading`, or None.

    Parameters
    ----------
    loading : IdealDBFLoading
    partition : MultiActuatorPartition
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    """
    wd = watchdogs_kernel(watchdogs)
    if wd is None or type(partition) is not MultiActuatorPartition:
        return None
    frame, pk, lk = loading.specimen.frame_kernel, partition.kernel, loading.kernel
    pcols, lcols = partition._record_columns, loading._record_columns
    targets = np.zeros(len(partition.channels))

    def run(start: int, stop: int) -> tuple[int, int]:
        return ideal_steps(start, stop, frame, pk, pcols, lk, lcols, wd, targets, rows, qpos)
    return run


@njit
def ideal_steps(start, stop, frame, partition, pcols, loading, lcols, watchdogs, targets, rows,
                qpos):
    """Steps ``start … stop − 1`` with the ideal loading system; ``(n_done, status)``."""
    sensors, interface = loading[9], loading[13]
    data_qpos = frame[4]
    for n in range(start, stop):
        multi_partition_propose(partition, targets)                  # 2–3 targets
        ideal_drive(loading, n, targets)                             # 4–5 damper law, floor path
        if not damper_specimen_advance(frame):                       # 6 physics
            return n, STEP_DIVERGED
        damper_specimen_sense(frame)                                 # 7 sensors
        sensors_read(sensors, n + 1)
        ideal_measure(loading, n)
        multi_partition_commit(partition, n, interface)              # 8 commit
        row = rows[n]                                                # 9 record (no interlocks)
        multi_partition_record(partition, pcols, n, row)
        ideal_record(loading, lcols, row)
        qpos[n, :] = data_qpos
        status = end_of_step(n, True, targets, interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK
