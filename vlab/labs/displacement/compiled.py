"""A displacement lab's RTHS step in compiled blocks (the nine steps of :mod:`vlab.hybrid.loop`).

The servo-hydraulic loading system (:class:`~.loading.ServoLoading`) of any
displacement lab file — N channels, each a P servo-controller, a servo-valve
and the file's oil column — with either partition (one channel:
:class:`~vlab.hybrid.benchmark_partition.DisplacementInterfacePartition`;
several: :class:`~vlab.hybrid.multi_actuator_partition.MultiActuatorPartition`)
and a matrix integrator. The actuator control (:class:`~.loading.ControllerSet`:
the library's compensators, one per channel, or one MIMO controller, a user's
included) is called from the block once per step on the block's arrays
(:mod:`vlab.controllers.kernel`); with one channel its compensator runs as
its kernel when it has one (``ats``, a :class:`~vlab.controllers.kernel.
KernelController`), no Python in the step; ``none`` on every channel is the
target itself. The ideal and pure-delay loading system (:class:`~.loading.PrescribedLoading`)
has its own block (:mod:`.prescribed_compiled`).

The loading system's state is handed over by name (:func:`block`); the block
is the plain :meth:`ServoLoading.drive` / ``measure`` / ``record`` in one loop.
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.base import Compensator
from vlab.devices.kernel import (devices_command, devices_measure, devices_record, devices_sense,
                                 devices_substeps)
from vlab.controllers.ats import AdaptiveTimeSeries, ats_step
from vlab.controllers.kernel import (NO_CALL, CompiledCompensator, PythonCompensator, compensate,
                                     python_step_arrays)
from vlab.hybrid.benchmark_partition import (DisplacementInterfacePartition, interface_commit,
                                             interface_propose, interface_record)
from vlab.hybrid.integrators import is_matrix_integrator
from vlab.hybrid.loop import STEP_CONTROLLER, STEP_DIVERGED, STEP_OK, end_of_step
from vlab.hybrid.multi_actuator_partition import (MultiActuatorPartition, multi_partition_commit,
                                                  multi_partition_propose, multi_partition_record)
from vlab.jit import njit
from vlab.loading.hydraulics import servo_valve_flow
from vlab.loading.interlocks import StoreyDriftInterlock, actuators_within, drifts_within
from vlab.loading.servo import table_servo_step
from vlab.loading.sensors import sensors_read
from vlab.specimen import advance_kernel, advance_sensed_kernel, sense_kernel
from vlab.watchdogs import watchdogs_kernel

from .interlock import monitor_update, monitor_within
from .servo import servo_step


def _passes_targets(controllers) -> bool:
    """True when every channel's compensator is ``none`` (the command is the target)."""
    return controllers.mimo is None and all(type(c) is Compensator for c in controllers.siso)


def actuator_control(loading):
    """``(python, slot, call, ats)``: how a block computes a loading system's commands.

    See :func:`commands`; ``python`` (a :class:`~vlab.controllers.kernel.CompiledCompensator`
    or :class:`~vlab.controllers.kernel.PythonCompensator`, or None) must live as long as the
    block. ``loading.controllers`` None (``--ideal``): the commands are the targets.

    Parameters
    ----------
    loading : ServoLoading or PrescribedLoading
        Its ``controllers`` (:class:`~.loading.ControllerSet`) and its arrays
        ``targets``, ``x_meas``, ``command``.
    """
    ctl = loading.controllers
    python, call, ats, slot = None, NO_CALL, None, -1
    if ctl is None or _passes_targets(ctl):
        pass                                            # the commands are the targets
    elif ctl.mimo is None and len(ctl.siso) == 1:       # one channel: its kernel, if it has one
        comp = ctl.siso[0]
        if type(comp) is AdaptiveTimeSeries and comp.kernel is not None:
            ats = comp.kernel
        else:
            python = CompiledCompensator(comp)
            call = python.call
        slot = -2
    else:                                               # several: the set on the block's arrays
        python = PythonCompensator(ctl, (loading.targets, loading.x_meas, loading.command))
        slot = python.slot
    return python, slot, call, ats


@njit
def commands(slot, call, ats, t, targets, command, x_meas) -> bool:
    """Step 4 in a block: ``command`` from ``targets`` (False: the compensator failed).

    Parameters
    ----------
    slot : int
        −1: the commands are the targets; −2: one channel's compensator, ``ats``
        or ``call``; else the slot of the channels' set on the block's arrays
        (:mod:`vlab.controllers.kernel`).
    call : tuple
        :attr:`vlab.controllers.kernel.CompiledCompensator.call`.
    ats : tuple or None
        :attr:`vlab.controllers.ats.AdaptiveTimeSeries.kernel`.
    t : float
        Time at the end of the step, s.
    targets, command, x_meas : ndarray
        Per channel, m.
    """
    if slot == -1:
        for i in range(targets.size):
            command[i] = targets[i]
    elif slot == -2:
        if ats is not None:
            command[0] = ats_step(ats, targets[0], x_meas[0])
        else:
            command[0] = compensate(call, t, targets[0], x_meas[0])
            if command[0] != command[0]:
                return False
    elif not python_step_arrays(slot, t):
        return False
    return True


def partition_kernels(loading, partition, watchdogs):
    """What a displacement block takes of the run, or None when the run has plain steps only.

    ``(single, multi, pcols, watchdogs, monitor)``: the one-channel or the
    several-channel partition's kernel (the other None), its record columns,
    the watchdogs' kernel and the instability monitor's (or None). None for
    another partition (e.g. ``vlab serve``'s trial path), no watchdogs, an
    integrator without a matrix kernel, or a monitor not on this partition.
    """
    if type(partition) is DisplacementInterfacePartition:
        single, multi = partition.kernel, None
    elif type(partition) is MultiActuatorPartition:
        single, multi = None, partition.kernel
    else:
        return None
    wd = watchdogs_kernel(watchdogs)
    if wd is None or not is_matrix_integrator(partition.integrator):
        return None
    monitor = loading.monitor.kernel if loading.monitor is not None else None
    if monitor is not None and (single is None or monitor[2] is not partition.energy_state):
        return None
    return single, multi, partition._record_columns, wd, monitor


def block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """``run(start, stop) -> (n_done, status)`` for a :class:`~.loading.ServoLoading`, or None.

    Parameters
    ----------
    loading : ServoLoading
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
    dt = float(loading.dt)
    n = len(loading.channels)
    state = (loading.targets, loading.command, loading.x_meas, loading.f_meas, loading.interface,
             loading.voltage)
    actuators = (loading.servos, np.array(loading._ia, dtype=np.int64),
                 tuple(v.kernel for v in loading.valves), loading._ctrl, loading._force,
                 loading._length, loading._velocity)
    daq = (loading.sensors.kernel, loading.sensors.values, np.array(loading._il, dtype=np.int64),
           np.array(loading._ic, dtype=np.int64))
    specimen, interlocks = loading.specimen.kernel, loading.interlocks.kernel
    energy_col, const_cols = loading.tail_columns
    columns = (loading._record_columns, np.ascontiguousarray(loading.voltage_columns),
               energy_col, np.ascontiguousarray(const_cols), loading._constant_values)
    targets = np.zeros(n)
    devices = loading.devices.kernel if loading.devices else None
    qfrc = loading.specimen.data.qfrc_applied
    ts = getattr(loading, "table_servos", None)
    if ts is not None and any(t is None for t in ts):
        return None                     # pid-dp on some channels only: the plain steps
    tservos = tuple(t.kernel for t in ts) if ts is not None else None
    extra = getattr(loading, "extra_interlock", None)
    if extra is not None and type(extra) is not StoreyDriftInterlock:
        return None                     # a seed's interlock without a kernel: the plain steps
    drift = extra.kernel if extra is not None else None

    def run(start: int, stop: int) -> tuple[int, int]:
        return steps(start, stop, single, multi, pcols, slot, call, ats, dt, state, actuators,
                     daq, specimen, columns, interlocks, monitor, wd, targets, rows, qpos,
                     devices, qfrc, tservos, drift)
    run.compensator = python          # keeps the slot registered while the block lives
    return run


@njit
def steps(start, stop, single, multi, pcols, slot, call, ats, dt, state, actuators, daq, specimen,
          columns, interlocks, monitor, watchdogs, targets, rows, qpos, devices, qfrc,
          tservos=None, drift=None):
    """Steps ``start … stop − 1``; ``(n_done, status)`` (:mod:`vlab.hybrid.loop`).

    Parameters
    ----------
    single, multi : tuple or None
        The partition's kernel: one of them (one channel, several).
    pcols : ndarray
        The partition's record columns.
    slot : int
        The actuator control's slot (:mod:`vlab.controllers.kernel`: the
        channels' set on the block's arrays); −1: the commands are the
        targets; −2: one channel's compensator, ``ats`` or ``call``.
    call : tuple
        :attr:`vlab.controllers.kernel.CompiledCompensator.call` of the one
        channel's compensator (its kernel, or its Python ``step``).
    ats : tuple or None
        :attr:`vlab.controllers.ats.AdaptiveTimeSeries.kernel`: ``ats`` run as its kernel.
    dt : float
        Control step, s.
    state : tuple of ndarray
        The loading system's targets, commands, LVDT and load-cell readings,
        interface forces, valve commands (its own arrays).
    actuators : tuple
        Servo rows (:data:`.servo.SERVO_ROW`), MJCF actuator indices, valve
        kernels, MuJoCo's ``ctrl``, ``actuator_force``, ``actuator_length``,
        ``actuator_velocity``.
    daq : tuple
        :attr:`SensorArray.kernel`, its values, the LVDTs' and load cells'
        positions in them.
    columns : tuple
        The loading system's record columns: its own, the valve commands', the
        spurious energy's (−1: none), the constants' and their values.
    monitor : tuple or None
        :attr:`.interlock.InstabilityMonitor.kernel` (one channel), or None.
    devices : DeviceSet or None
        The specimen's devices (:mod:`vlab.devices.kernel`), or None.
    qfrc : ndarray
        MuJoCo's ``qfrc_applied`` (the devices' forces).
    tservos : tuple or None
        Every channel's pid-dp servo-controller (:attr:`vlab.loading.servo.TableServo.kernel`),
        or None (the servo rows).
    drift : tuple or None
        A storey-drift interlock's kernel (:class:`~vlab.loading.interlocks.StoreyDriftInterlock`).
    """
    loading_targets, command, x_meas, f_meas, interface, voltage = state
    servos, act_index, valves, ctrl, force, length, velocity = actuators
    sensors, values, i_lvdt, i_load_cell = daq
    lcols, vcols, ecol, ccols, cvals = columns
    data_qpos, data_qvel = specimen[4], specimen[5]
    n_ch = targets.size
    for n in range(start, stop):
        t = (n + 1) * dt
        # 1–3 targets (numba keeps the branch of the partition given, the argument not None)
        if single is not None:
            interface_propose(single, targets)
        if multi is not None:
            multi_partition_propose(multi, targets)
        for i in range(n_ch):                                        # 4 compensation
            loading_targets[i] = targets[i]
        if not commands(slot, call, ats, t, targets, command, x_meas):
            return n, STEP_CONTROLLER
        for i in range(n_ch):                                        # 5 servos, valves
            ia = act_index[i]
            if tservos is not None:
                u = table_servo_step(tservos[i], command[i], 0.0, x_meas[i], f_meas[i])
                voltage[i] = u
                ctrl[ia] = servo_valve_flow(valves[i], u, force[ia])
            else:
                voltage[i], ctrl[ia] = servo_step(servos[i], valves[i], command[i], x_meas[i],
                                                  force[ia])
        if devices is not None:                                      # 6 physics
            if not devices_command(devices, n, t):
                return n, STEP_CONTROLLER
            ok = devices_substeps(specimen, devices, qfrc)
        else:
            ok = advance_sensed_kernel(specimen) if n > start else advance_kernel(specimen)
        if not ok:
            return n, STEP_DIVERGED
        sense_kernel(specimen)                                       # 7 sensors
        if devices is not None:
            devices_measure(devices, data_qpos, data_qvel)
            devices_sense(devices, n)
        sensors_read(sensors, n + 1)
        for i in range(n_ch):
            x_meas[i] = values[i_lvdt[i]]
            f_meas[i] = interface[i] = values[i_load_cell[i]]
        if monitor is not None:
            monitor_update(monitor, loading_targets[0], x_meas[0], f_meas[0])
        row = rows[n]                                                # 8 commit, 9 record
        if single is not None:
            interface_commit(single, n, interface[0])
            interface_record(single, n, row)
        if multi is not None:
            multi_partition_commit(multi, n, interface)
            multi_partition_record(multi, pcols, n, row)
        for i in range(n_ch):
            ia, j = act_index[i], 7 * i
            row[lcols[j]], row[lcols[j + 1]] = loading_targets[i], command[i]
            row[lcols[j + 2]], row[lcols[j + 3]] = x_meas[i], f_meas[i]
            row[lcols[j + 4]], row[lcols[j + 5]] = length[ia], velocity[ia]
            row[lcols[j + 6]] = force[ia]
        for i in range(vcols.size):
            row[vcols[i]] = voltage[i]
        within = actuators_within(interlocks)
        if drift is not None:
            within = within and drifts_within(drift)
        if monitor is not None:
            row[ecol] = monitor[1][0]
            within = within and monitor_within(monitor, t)
        for i in range(ccols.size):
            row[ccols[i]] = cvals[i]
        if devices is not None:
            devices_record(devices, row)
        qpos[n, :] = data_qpos
        status = end_of_step(n, within, targets, interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK
