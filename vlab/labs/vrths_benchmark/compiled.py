"""vrths-benchmark's whole RTHS step as one compiled block (compiled steps, :mod:`vlab.hybrid.loop`).

The lab's partition with a built-in integrator, any compensator, the
servo-hydraulic actuator (linear or orifice flow law) runs up to :data:`vlab.hybrid.loop.BLOCK` steps in one call of
:func:`steps`, made of the kernels the Python methods call one by one:

========================  ==========================================================
part                      kernel (module)
========================  ==========================================================
partition, integrator     ``interface_propose`` / ``interface_commit`` /
                          ``interface_record`` (:mod:`vlab.hybrid.benchmark_partition`)
compensator               ``ats_step`` (:mod:`vlab.controllers.ats`) for ``ats``; any
                          other through ``compensate``
                          (:mod:`vlab.controllers.kernel`)
servo-controller, valve   ``setup_command`` (:mod:`.specimen`)
MuJoCo                    ``advance_kernel`` / ``advance_sensed_kernel``
                          (:mod:`vlab.specimen`)
DAQ, energy monitor       ``servo_hydraulic_measure`` / ``servo_hydraulic_record`` /
                          ``monitor_within`` (:mod:`.loading`)
interlocks, watchdogs     ``actuators_within`` (:mod:`vlab.loading.interlocks`),
                          ``end_of_step`` (:mod:`vlab.hybrid.loop`)
========================  ==========================================================

The pure-delay and ideal actuators run the plain steps.
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.ats import AdaptiveTimeSeries, ats_step
from vlab.hybrid.benchmark_partition import (DisplacementInterfacePartition, interface_commit,
                                             interface_propose, interface_record)
from vlab.hybrid.integrators import is_matrix_integrator
from vlab.controllers.kernel import CompiledCompensator, compensate
from vlab.hybrid.loop import STEP_CONTROLLER, STEP_DIVERGED, STEP_OK, end_of_step
from vlab.jit import njit
from vlab.loading.interlocks import actuators_within
from vlab.specimen import advance_kernel, advance_sensed_kernel
from vlab.watchdogs import watchdogs_kernel

from .loading import monitor_within, servo_hydraulic_measure, servo_hydraulic_record
from .specimen import BenchmarkServoValve, setup_command


@njit
def steps(start: int, stop: int, partition, compensator, call, loading, interlocks,
          watchdogs, targets, dt: float, rows, qpos):
    """Steps ``start … stop − 1`` of the servo-hydraulic test (a kernel).

    The nine steps of :mod:`vlab.hybrid.loop` in the order of its plain loop.

    Parameters
    ----------
    start, stop : int
        First step and one past the last.
    partition : tuple
        :attr:`DisplacementInterfacePartition.kernel`.
    compensator : tuple or None
        :attr:`vlab.controllers.ats.AdaptiveTimeSeries.kernel`; None: the
        compensator of ``call`` is called instead.
    call : tuple
        :attr:`vlab.controllers.kernel.CompiledCompensator.call` (with ``compensator`` None).
    loading : tuple
        :attr:`ServoHydraulicLoading.kernel` (set-up, valve, specimen, sensors, monitor).
    interlocks : tuple
        :attr:`vlab.loading.interlocks.ActuatorInterlocks.kernel`.
    watchdogs : tuple
        :func:`vlab.watchdogs.watchdogs_kernel`.
    targets : ndarray, shape (1,)
        The channel's target (work array).
    dt : float
        Control step, s.
    rows : ndarray
        The record's data, one row per step.
    qpos : ndarray
        Joint positions of the physical half, one row per step.

    Returns
    -------
    (n_done, status) : tuple of int
        As :meth:`ServoHydraulicLoading.compiled_steps` promises.
    """
    setup, monitor, io, interface = loading[0], loading[1], loading[2], loading[3]
    measured = setup[1]
    specimen = setup[6]
    qpos_now = specimen[4]
    for n in range(start, stop):
        t = (n + 1) * dt
        # 1–3: the numerical substructure predicts; the interface DOF is the target
        interface_propose(partition, targets)
        # 4–5: compensation (ATS), servo-controller, D/A, servo-valve
        x_t = targets[0]
        io[0] = x_t
        if compensator is None:
            x_c = compensate(call, t, x_t, measured[0])
            if x_c != x_c:
                return n, STEP_CONTROLLER
        else:
            x_c = ats_step(compensator, x_t, measured[0])
        io[1] = x_c
        setup_command(setup, x_c)
        # 6: physics
        ok = advance_sensed_kernel(specimen) if n > start else advance_kernel(specimen)
        if not ok:
            return n, STEP_DIVERGED
        # 7: sensors and the energy monitor; 8: commit with the load-cell force
        servo_hydraulic_measure(loading, n)
        interface_commit(partition, n, interface[0])
        # 9: record, interlocks
        row = rows[n]
        interface_record(partition, n, row)
        servo_hydraulic_record(loading, row)
        for j in range(qpos_now.size):
            qpos[n, j] = qpos_now[j]
        within = actuators_within(interlocks) and monitor_within(monitor, t)
        status = end_of_step(n, within, targets, interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK


def steps_for(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """The compiled steps of ``loading`` (a :class:`ServoHydraulicLoading`), or None.

    None unless the partition is this lab's with a built-in (matrix) integrator,
    the valve is the benchmark's and the watchdogs can be compiled. ``ats``
    itself runs as its kernel; any other compensator is called from the block.

    Parameters
    ----------
    loading : ServoHydraulicLoading
    partition : object
        The loop's partition.
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    """
    comp = loading.compensator
    native = type(comp) is AdaptiveTimeSeries and comp.kernel is not None
    other = CompiledCompensator(None if native else comp)     # ATS: its own kernel
    if type(partition) is not DisplacementInterfacePartition:
        return None
    if not is_matrix_integrator(partition.integrator):
        return None
    if type(loading.setup.valve) is not BenchmarkServoValve \
            or loading.monitor.kernel[2] is not partition.energy_state:
        return None
    if not (isinstance(rows, np.ndarray) and rows.ndim == 2 and rows.dtype == np.float64):
        return None
    wd = watchdogs_kernel(watchdogs)
    if wd is None:
        return None
    args = (partition.kernel, comp.kernel if native else None,
            other.call, loading.kernel, loading.interlocks.kernel, wd,
            np.zeros(1), float(loading.setup.dt), rows, qpos)

    def run(start: int, stop: int) -> tuple[int, int]:
        return steps(start, stop, *args)
    run.compensator = other           # keeps the slot registered while the block lives

    return run
