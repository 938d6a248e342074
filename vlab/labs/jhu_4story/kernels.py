"""The per-step arithmetic of jhu-4story's loading system, as kernels.

:class:`~.loading.TableForceLoading` calls them one by one from Python;
:mod:`.compiled` runs them in compiled blocks of steps. Both work on
``TableForceLoading.kernel``: the servo, valves, force-loop filters, sensors
and the step's signals (``signals``: x_meas, f_meas, dp_meas, x_command,
f_command, u_d, u_f, force target, the table accelerometer); the table's
controller is :class:`~vlab.loading.tvc.TableController` (PID or TVC).
"""

from __future__ import annotations

from vlab.controllers.linear import filter_step
from vlab.jit import njit
from vlab.loading.hydraulics import servo_valve_flow
from vlab.loading.sensors import sensors_read
from vlab.loading.tvc import table_control_step


@njit
def drive_valves(loading, n: int, x_ref: float, f_command: float, targets) -> None:
    """The two valves' flows for step ``n`` (ctrl), from the table reference and the force command.

    Parameters
    ----------
    loading : tuple
        ``TableForceLoading.kernel``.
    n : int
        The step.
    x_ref : float
        Table displacement reference (after its compensator, if any), m.
    f_command : float
        Force command (the compensator's output), N.
    targets : ndarray
        The partition's targets (table acceleration, force), for the record.
    """
    (servo, table_valve, force_valve, cf, cd_filter, cd_valve, decoupling, _sensors, idx,
     _disp_ref, vel_ref, _acc_ref, sig, ctrl, _length, _velocity, force, _interface) = loading
    x_meas, f_meas, dp_meas = sig[0], sig[1], sig[2]
    u_d = table_control_step(servo, x_ref, vel_ref[n + 1], x_meas, sig[8], dp_meas)
    u_f = filter_step(cf, f_command - f_meas)
    if decoupling:
        u_f += filter_step(cd_filter, servo_valve_flow(cd_valve, u_d, dp_meas))
    sig[3], sig[4], sig[5], sig[6], sig[7] = x_ref, f_command, u_d, u_f, targets[1]
    i_table, i_force = idx[6], idx[7]
    ctrl[i_table] = servo_valve_flow(table_valve, u_d, force[i_table])
    ctrl[i_force] = servo_valve_flow(force_valve, u_f, force[i_force])


@njit
def measure_interface(loading, n: int) -> None:
    """Read the DAQ after step ``n`` (sensors refreshed), then :func:`take_measurements`.

    Parameters
    ----------
    loading : tuple
        ``TableForceLoading.kernel``.
    n : int
    """
    sensors_read(loading[7], n + 1)
    take_measurements(loading)


@njit
def take_measurements(loading) -> None:
    """The loop's measurements from the DAQ's values; the interface: floor 1's acceleration.

    Parameters
    ----------
    loading : tuple
        ``TableForceLoading.kernel``.
    """
    sensors, idx, sig, interface = loading[7], loading[8], loading[12], loading[17]
    v = sensors[6]
    sig[0], sig[1], sig[2] = v[idx[1]], v[idx[0]], v[idx[2]]
    sig[8] = v[idx[4]]
    interface[0] = v[idx[3]]


@njit
def record_row(loading, cols, n: int, row) -> None:
    """Targets, commands, measurements and actuator states of step ``n`` into ``row``.

    Parameters
    ----------
    loading : tuple
        ``TableForceLoading.kernel``.
    cols : ndarray of int
        The record columns of ``TableForceLoading.columns()``.
    n : int
    row : ndarray
    """
    sensors, idx, acc_ref, sig = loading[7], loading[8], loading[11], loading[12]
    length, velocity, force = loading[14], loading[15], loading[16]
    v, tv = sensors[6], sensors[5]
    it, jf = idx[6], idx[7]
    row[cols[0]] = acc_ref[n + 1]
    row[cols[1]] = sig[3]
    row[cols[2]] = v[idx[4]]
    row[cols[3]] = v[idx[1]]
    row[cols[4]] = tv[idx[4]]
    row[cols[5]] = sig[7]
    row[cols[6]] = sig[4]
    row[cols[7]] = sig[1]
    row[cols[8]] = sig[5]
    row[cols[9]] = sig[6]
    row[cols[10]] = v[idx[3]]
    row[cols[11]] = v[idx[5]]
    row[cols[12]] = length[it]
    row[cols[13]] = velocity[it]
    row[cols[14]] = force[it]
    row[cols[15]] = length[jf]
    row[cols[16]] = velocity[jf]
    row[cols[17]] = force[jf]
