"""The per-step arithmetic of a table-plus-actuator loading system, as kernels.

:class:`~vlab.loading.table_actuator.TableActuatorLoading` (ub-3story's, and the
shake-table kind's ``partition.type = "unified"``) calls them one by one from Python;
:mod:`vlab.loading.table_actuator_compiled` runs them in compiled blocks of steps. Both work on
``TableActuatorLoading.kernel``: the table's controller (PID or TVC), feed-forward and valve,
the actuator's valve, the sensors, the DAQ positions of the channels the loop reads
(:data:`CHANNELS`: their roles, each lab names its own channels) and the step's signals
(:data:`SIGNALS`).
"""

from __future__ import annotations

from vlab.controllers.effective_force import effective_force_step
from vlab.controllers.series_spring import series_spring_step
from vlab.jit import njit
from vlab.loading.hydraulics import servo_valve_flow
from vlab.loading.sensors import sensors_read
from vlab.loading.tvc import table_control_step

#: roles of the sensor channels the loop reads (ub-3story's DAQ names), then the table's and
#: the actuator's MuJoCo actuator indices
CHANNELS = ("table.lvdt", "table.dp_force", "table.acc", "actuator.load_cell", "actuator.lvdt",
            "actuator.dp_force", "floor2.acc", "storey2.lvdt", "storey2.shear",
            "actuator.velocity")
(_TABLE_LVDT, _TABLE_DP, _TABLE_ACC, _LOAD_CELL, _ACT_LVDT, _ACT_DP, _FLOOR_ACC, _STOREY_LVDT,
 _SHEAR, _ACT_VELOCITY) = range(len(CHANNELS))
_I_TABLE, _I_ACT = len(CHANNELS), len(CHANNELS) + 1

#: the step's signals of ``TableActuatorLoading.signals``, in order
SIGNALS = ("x_ref", "f_command", "u_table", "u_actuator", "table_target", "actuator_target")
X_REF, F_COMMAND, U_TABLE, U_ACTUATOR, TABLE_TARGET, ACTUATOR_TARGET = range(len(SIGNALS))


@njit
def table_feedforward_step(feed, x_ref: float) -> float:
    """:class:`~vlab.loading.table_actuator.TableFeedforward` (a kernel): the velocity to feed forward, m/s.

    Parameters
    ----------
    feed : tuple
        ``TableFeedforward.kernel``: ``[Δt, τ_lead]`` and the state ``[x, x known, v]``.
    x_ref : float
        This step's displacement reference, m.
    """
    c, s = feed
    dt, lead = c[0], c[1]
    if s[1] == 0.0:
        s[0] = x_ref
        s[1] = 1.0
    v = (x_ref - s[0]) / dt
    a = (v - s[2]) / dt
    s[0] = x_ref
    s[2] = v
    return v + lead * a


@njit
def drive_table(loading, x_ref: float) -> None:
    """The table's valve flow for the step (ctrl) from its displacement reference.

    Parameters
    ----------
    loading : tuple
        ``TableActuatorLoading.kernel``.
    x_ref : float
        Table displacement reference for the end of the step, m.
    """
    servo, feed, valve, _act_valve, sensors, idx, sig, ctrl, force = loading[:9]
    v = sensors[6]
    u_t = table_control_step(servo, x_ref, table_feedforward_step(feed, x_ref),
                             v[idx[_TABLE_LVDT]], v[idx[_TABLE_ACC]], v[idx[_TABLE_DP]])
    sig[X_REF] = x_ref
    sig[U_TABLE] = u_t
    it = idx[_I_TABLE]
    ctrl[it] = servo_valve_flow(valve, u_t, force[it])


@njit
def drive_actuator(loading, voltage: float) -> None:
    """The actuator's valve flow for the step (ctrl) from its inner loop's command.

    Parameters
    ----------
    loading : tuple
        ``TableActuatorLoading.kernel``.
    voltage : float
        The inner loop's valve command, V.
    """
    valve, idx, sig, ctrl, force = loading[3], loading[5], loading[6], loading[7], loading[8]
    sig[U_ACTUATOR] = voltage
    ja = idx[_I_ACT]
    ctrl[ja] = servo_valve_flow(valve, voltage, force[ja])


@njit
def series_spring_command(loading, inner, f_command: float) -> float:
    """The series-spring inner loop's valve command from the force command and the DAQ, V.

    Parameters
    ----------
    loading : tuple
        ``TableActuatorLoading.kernel``.
    inner : tuple
        ``SeriesSpringForceControl.kernel``.
    f_command : float
        Force command (the compensator's output), N.
    """
    v, idx = loading[4][6], loading[5]
    x_floor = v[idx[_TABLE_LVDT]] + v[idx[_STOREY_LVDT]]
    return series_spring_step(inner, f_command, x_floor, v[idx[_ACT_LVDT]], v[idx[_FLOOR_ACC]],
                              v[idx[_ACT_DP]])


@njit
def effective_force_command(loading, inner, f_command: float) -> float:
    """The force (or effective-force) inner loop's valve command from the force command, V.

    Parameters
    ----------
    loading : tuple
        ``TableActuatorLoading.kernel``.
    inner : tuple
        ``EffectiveForceControl.kernel``.
    f_command : float
        Force command (the compensator's output), N.
    """
    v, idx = loading[4][6], loading[5]
    return effective_force_step(inner, f_command, v[idx[_LOAD_CELL]], v[idx[_ACT_VELOCITY]],
                                v[idx[_FLOOR_ACC]])


@njit
def measure_interface(loading, n: int) -> None:
    """Read the DAQ after step ``n`` (sensors refreshed); interface ``[ü_2, f21, x21]``.

    Parameters
    ----------
    loading : tuple
        ``TableActuatorLoading.kernel``.
    n : int
        The step.
    """
    sensors, idx, interface = loading[4], loading[5], loading[11]
    sensors_read(sensors, n + 1)
    v = sensors[6]
    interface[0] = v[idx[_FLOOR_ACC]]
    interface[1] = v[idx[_SHEAR]]
    interface[2] = v[idx[_STOREY_LVDT]]


@njit
def record_row(loading, cols, row) -> None:
    """Targets, commands, measurements and actuator states of the step into ``row``.

    Parameters
    ----------
    loading : tuple
        ``TableActuatorLoading.kernel``.
    cols : ndarray of int
        The record columns of ``TableActuatorLoading.columns()``.
    row : ndarray
        The record's row of the step.
    """
    sensors, idx, sig, force, length, velocity = (loading[4], loading[5], loading[6],
                                                  loading[8], loading[9], loading[10])
    v, tv = sensors[6], sensors[5]
    it, ja = idx[_I_TABLE], idx[_I_ACT]
    row[cols[0]] = sig[TABLE_TARGET]
    row[cols[1]] = sig[X_REF]
    row[cols[2]] = v[idx[_TABLE_ACC]]
    row[cols[3]] = v[idx[_TABLE_LVDT]]
    row[cols[4]] = tv[idx[_TABLE_ACC]]
    row[cols[5]] = sig[ACTUATOR_TARGET]
    row[cols[6]] = sig[F_COMMAND]
    row[cols[7]] = v[idx[_LOAD_CELL]]
    row[cols[8]] = sig[U_TABLE]
    row[cols[9]] = sig[U_ACTUATOR]
    row[cols[10]] = v[idx[_FLOOR_ACC]]
    row[cols[11]] = v[idx[_STOREY_LVDT]]
    row[cols[12]] = v[idx[_SHEAR]]
    row[cols[13]] = length[it]
    row[cols[14]] = velocity[it]
    row[cols[15]] = force[it]
    row[cols[16]] = length[ja]
    row[cols[17]] = velocity[ja]
    row[cols[18]] = force[ja]
