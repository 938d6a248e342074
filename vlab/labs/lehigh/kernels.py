"""The per-step arithmetic of the Lehigh loading system, as kernels.

:class:`~.loading.DBFLoading` calls them one by one from Python;
:mod:`.compiled` runs them in compiled blocks of steps. Both work on the same
arrays: ``DBFLoading.kernel`` (the actuators' servo-loops, valves, sensors and
signals) and ``_DamperChannels.kernel`` (the damper law, the dampers' states
and their measured channels).
"""

from __future__ import annotations

from vlab.devices.damper_control import damper_law_step
from vlab.devices.mr_damper import CURRENT, damper_set_command
from vlab.jit import njit
from vlab.loading.hydraulics import servo_valve_flow
from vlab.loading.servo import table_servo_step


@njit
def damper_channels_command(dampers, acc_abs) -> None:
    """Run the damper law on the last measurements; hold its commands on the drivers.

    Parameters
    ----------
    dampers : tuple
        ``_DamperChannels.kernel``.
    acc_abs : ndarray
        Absolute floor accelerations the law sees, m/s².
    """
    law, _states, _consts, _fm, control_force, current_meas, volts = dampers[:7]
    damper_law_step(law, acc_abs, control_force, current_meas, volts)
    damper_channels_hold(dampers)


@njit
def damper_channels_hold(dampers) -> None:
    """Hold the law's commands (``volts``) on the dampers' current drivers.

    Parameters
    ----------
    dampers : tuple
        ``_DamperChannels.kernel``.
    """
    states, consts, volts = dampers[1], dampers[2], dampers[6]
    for j in range(volts.size):
        damper_set_command(states[j], consts[j], volts[j])


@njit
def damper_channels_measure(dampers, n: int) -> None:
    """Damper load cells and current monitors at the end of step ``n``.

    Parameters
    ----------
    dampers : tuple
        ``_DamperChannels.kernel``.
    n : int
        The step.
    """
    (_law, states, _consts, force_meas, control_force, current_meas, _volts, noise_f, noise_i,
     damper_force) = dampers[:10]
    for j in range(force_meas.size):
        force_meas[j] = damper_force[j] + noise_f[n + 1, j]
        control_force[j] = -force_meas[j]
        current_meas[j] = states[j, CURRENT] + noise_i[n + 1, j]


@njit
def damper_channels_record(dampers, cols, j: int, row) -> int:
    """The damper channels into ``row`` from column ``cols[j]`` on; the next ``j``.

    Parameters
    ----------
    dampers : tuple
        ``_DamperChannels.kernel``.
    cols : ndarray of int
        Record columns.
    j : int
        Index in ``cols`` of the first damper column.
    row : ndarray
        The record row.
    """
    law, states, _consts, force_meas, _cf, _cm, volts = dampers[:7]
    stroke, velocity = dampers[10], dampers[11]
    passive = law[0] == 0
    desired = law[3][12]
    for k in range(volts.size):
        row[cols[j]] = force_meas[k]
        row[cols[j + 1]] = 0.0 if passive else -desired[k]
        row[cols[j + 2]] = volts[k]
        row[cols[j + 3]] = states[k, CURRENT]
        row[cols[j + 4]] = stroke[k]
        row[cols[j + 5]] = velocity[k]
        j += 6
    return j


@njit
def dbf_floor_accelerations(loading, n: int) -> None:
    """The computed absolute floor accelerations the damper law sees at step ``n`` (``acc``).

    Parameters
    ----------
    loading : tuple
        ``DBFLoading.kernel`` or ``IdealDBFLoading.kernel`` (the same first four entries).
    n : int
        The step.
    """
    acc, a, ground = loading[0], loading[1], loading[2]
    ug = ground[n]
    for i in range(acc.size):
        acc[i] = a[i] + ug


@njit
def dbf_drive_dampers(loading, n: int) -> None:
    """The computed absolute floor accelerations of step ``n``; the damper law on them.

    Parameters
    ----------
    loading : tuple
        ``DBFLoading.kernel`` or ``IdealDBFLoading.kernel``.
    n : int
        The step.
    """
    dbf_floor_accelerations(loading, n)
    damper_channels_command(loading[3], loading[0])


@njit
def dbf_drive_servos(loading) -> None:
    """Each actuator's inner servo-loop on its command, and its valve's flow (``ctrl``).

    Parameters
    ----------
    loading : tuple
        ``DBFLoading.kernel``; its commands ``u_cmd`` are set.
    """
    x_meas, f_meas, u_cmd, volts = loading[5], loading[6], loading[7], loading[8]
    servos, valves, i_act, ctrl, force = loading[9], loading[10], loading[11], loading[12], loading[13]
    for i in range(3):
        v = table_servo_step(servos[i], u_cmd[i], 0.0, x_meas[i], f_meas[i])
        volts[i] = v
        a = i_act[i]
        ctrl[a] = servo_valve_flow(valves[i], v, force[a])


@njit
def dbf_measure(loading, values, n: int) -> None:
    """LVDTs, load cells (the interface forces) and damper channels after step ``n``.

    Parameters
    ----------
    loading : tuple
        ``DBFLoading.kernel`` (the specimen sensed).
    values : ndarray
        The DAQ channels of step ``n`` (``SensorArray.read(n + 1)``).
    n : int
        The step.
    """
    x_meas, f_meas = loading[5], loading[6]
    i_lvdt, i_lc, interface = loading[15], loading[16], loading[17]
    for i in range(3):
        x_meas[i] = values[i_lvdt[i]]
        f_meas[i] = values[i_lc[i]]
    damper_channels_measure(loading[3], n)
    for i in range(3):
        interface[i] = f_meas[i]


@njit
def dbf_record(loading, cols, row) -> None:
    """Targets, commands, measurements, actuator states and damper channels into ``row``.

    Parameters
    ----------
    loading : tuple
        ``DBFLoading.kernel``.
    cols : ndarray of int
        The record columns of ``DBFLoading.columns()``.
    row : ndarray
        The record row of the step.
    """
    targets, x_meas, f_meas, u_cmd, volts = loading[4], loading[5], loading[6], loading[7], loading[8]
    i_act, force, length, velocity = loading[11], loading[13], loading[18], loading[19]
    j = 0
    for i in range(3):
        a = i_act[i]
        row[cols[j]] = targets[i]
        row[cols[j + 1]] = u_cmd[i]
        row[cols[j + 2]] = x_meas[i]
        row[cols[j + 3]] = f_meas[i]
        row[cols[j + 4]] = volts[i]
        row[cols[j + 5]] = length[a]
        row[cols[j + 6]] = velocity[a]
        row[cols[j + 7]] = force[a]
        j += 8
    damper_channels_record(loading[3], cols, j, row)


@njit
def ideal_drive(loading, n: int, targets) -> None:
    """The ideal loading system's drive: the damper law, then the floors' path for step ``n``.

    Parameters
    ----------
    loading : tuple
        ``IdealDBFLoading.kernel`` (its first four entries as ``DBFLoading.kernel``'s).
    n : int
        The step.
    targets : ndarray
        The partition's targets (the floors' displacements at the end of the step), m.
    """
    dbf_drive_dampers(loading, n)
    ideal_path(loading, targets)


@njit
def ideal_path(loading, targets) -> None:
    """The floors' path over the step: from the committed state to the targets and predicted velocities.

    Parameters
    ----------
    loading : tuple
        ``IdealDBFLoading.kernel``.
    targets : ndarray
        The partition's targets, m.
    """
    held, x, v, v_pred, path = loading[4], loading[5], loading[6], loading[7], loading[8]
    for i in range(held.size):
        held[i] = targets[i]
        path[0, i] = x[i]
        path[1, i] = v[i]
        path[2, i] = targets[i]
        path[3, i] = v_pred[i]


@njit
def ideal_measure(loading, n: int) -> None:
    """The exact forces holding the floors on their path, and the damper channels, after step ``n``.

    Parameters
    ----------
    loading : tuple
        ``IdealDBFLoading.kernel`` (the specimen sensed).
    n : int
        The step.
    """
    floors, passive, applied, interface = loading[10], loading[11], loading[12], loading[13]
    for i in range(floors.size):
        dof = floors[i]
        interface[i] = -(passive[dof] + applied[dof])
    damper_channels_measure(loading[3], n)


@njit
def ideal_record(loading, cols, row) -> None:
    """Targets (= commands), floor positions, holding forces and damper channels into ``row``.

    Parameters
    ----------
    loading : tuple
        ``IdealDBFLoading.kernel``.
    cols : ndarray of int
        The record columns of ``IdealDBFLoading.columns()``.
    row : ndarray
        The record row of the step.
    """
    targets, floors, interface, qpos = loading[4], loading[10], loading[13], loading[14]
    j = 0
    for i in range(floors.size):
        row[cols[j]] = targets[i]
        row[cols[j + 1]] = targets[i]
        row[cols[j + 2]] = qpos[floors[i]]
        row[cols[j + 3]] = interface[i]
        j += 4
    damper_channels_record(loading[3], cols, j, row)
