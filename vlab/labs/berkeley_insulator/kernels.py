"""The per-step arithmetic of berkeley-insulator's table, as kernels.

:class:`~.loading.TableRig` calls them one by one from Python, and
:func:`bare_table_steps` in one compiled loop (the rehearsal itself runs on
the shake-table kind's blocks). They work on ``TableRig.kernel``::

    (servo, reference, tvc, valve, sensors, specimen, mode, idx, disableflags,
     no_sensors, ctrl, actuator_force, signals, actuator_length, actuator_velocity)

the table controllers (PID with ΔP feedback and its reference generator, or
three-variable control: ``mode`` says which; the other is an inert one), the
servo-valve, the DAQ, the specimen, the DAQ positions ``idx`` (LVDT,
accelerometer, ΔP force, then the actuator's index), the model's
``disableflags`` (:func:`disableflags_view`) and the rig's ``signals``:
x_meas, a_meas, dp_meas (m, m/s², N) and the valve command u (V).
"""

from __future__ import annotations

import mujoco
import numpy as np

from vlab import jit
from vlab.jit import njit
from vlab.loading.hydraulics import servo_valve_flow
from vlab.loading.sensors import sensors_read
from vlab.loading.servo import table_servo_step
from vlab.loading.tvc import reference_step, tvc_step
from vlab.specimen import advance_kernel, sense_kernel

#: ``TableRig.kernel[6]``: the table controller in use
SERVO, TVC = 0, 1


def disableflags_view(model: mujoco.MjModel) -> np.ndarray:
    """``model.opt.disableflags`` as a one-element int array (a view), for kernels.

    ``mjOption.disableflags`` follows ``o_friction[5]`` and eight ``int``
    settings in the C struct (mjmodel.h); the bindings expose ``o_friction``
    as an array view, which gives the address. The offset is found with two
    sentinels; a private zero array (the flag never set: sensors computed on
    every substep, slower, the same results) if it is not.

    Parameters
    ----------
    model : mujoco.MjModel
        Kept alive by the caller for as long as the view is used.
    """
    opt = model.opt
    base = opt.o_friction.ctypes.data + opt.o_friction.nbytes
    window = jit.int_view(base, 16)
    saved = opt.disableflags
    found = -1
    try:
        opt.disableflags = 0x5A17
        hits = [k for k in range(window.size) if window[k] == 0x5A17]
        opt.disableflags = 0x2C3B
        hits = [k for k in hits if window[k] == 0x2C3B]
        if len(hits) == 1:
            found = hits[0]
    finally:
        opt.disableflags = saved
    if found < 0:
        return np.zeros(1, dtype=np.intc)
    return jit.int_view(base + 4 * found, 1)


@njit
def rig_drive(rig, x_cmd: float) -> None:
    """:meth:`TableRig.drive` (a kernel): the valve command and the actuator's flow rate.

    Parameters
    ----------
    rig : tuple
        ``TableRig.kernel``.
    x_cmd : float
        Displacement command due at the end of the step, m.
    """
    servo, ref, tvc, valve, mode = rig[0], rig[1], rig[2], rig[3], rig[6]
    idx, flags, no_sensors, ctrl, force, sig = rig[7], rig[8], rig[9], rig[10], rig[11], rig[12]
    if mode == TVC:
        u = tvc_step(tvc, x_cmd, sig[0], sig[1], sig[2])
    else:
        reference_step(ref, x_cmd)
        u = table_servo_step(servo, x_cmd, ref[0][5], sig[0], sig[2])
    sig[3] = u
    i = idx[3]
    ctrl[i] = servo_valve_flow(valve, u, force[i])
    flags[0] |= no_sensors                  # sensors are read after the step only


@njit
def rig_sense(rig) -> None:
    """The rig's sensors refreshed after the physics step (sensors enabled, ``mj_forward``; a kernel).

    Parameters
    ----------
    rig : tuple
        ``TableRig.kernel``.
    """
    flags, no_sensors = rig[8], rig[9]
    flags[0] &= ~no_sensors
    sense_kernel(rig[5])


@njit
def rig_readings(rig) -> None:
    """The controller's readings (LVDT, accelerometer, ΔP force) from the DAQ's values (a kernel).

    Parameters
    ----------
    rig : tuple
        ``TableRig.kernel``.
    """
    v, idx, sig = rig[4][6], rig[7], rig[12]
    sig[0] = v[idx[0]]
    sig[1] = v[idx[1]]
    sig[2] = v[idx[2]]


@njit
def rig_measure(rig, k: int) -> None:
    """:meth:`TableRig.measure` in compiled steps: :func:`rig_sense`, the DAQ, :func:`rig_readings`.

    (The Python method reads the DAQ through ``SensorArray.read``, where a
    sensor fault is installed; the loop runs plain steps from a fault on.)

    Parameters
    ----------
    rig : tuple
        ``TableRig.kernel``.
    k : int
        Sample index of the sensor noise (the end of step ``k − 1``).
    """
    rig_sense(rig)
    sensors_read(rig[4], k)
    rig_readings(rig)


@njit
def bare_table_steps(rig, command, out) -> int:
    """The bare table on a displacement command history (a kernel; :func:`.loading.bare_table_simulate`).

    Per step: :func:`rig_drive`, the physics, :func:`rig_measure`, the LVDT reading.

    Parameters
    ----------
    rig : tuple
        ``TableRig.kernel`` of a rig without the insulator.
    command : ndarray
        Displacement command at every loop step, m.
    out : ndarray
        Filled with the LVDT reading at the end of every step, m.

    Returns
    -------
    int
        Steps done: ``command.size``, or the step at which MuJoCo diverged.
    """
    specimen, sig = rig[5], rig[12]
    for k in range(command.size):
        rig_drive(rig, command[k])
        if not advance_kernel(specimen):
            return k
        rig_measure(rig, k + 1)
        out[k] = sig[0]
    return command.size


@njit
def conventional_steps(specimen, sensors, acc, gravity, disableflags, no_sensors, out) -> int:
    """The conventional shake-table test's steps (:func:`~.reference.conventional_test`).

    At step k the table's apparent gravity is the ground acceleration's mean
    over the step while MuJoCo advances (sensors off on the substeps), then its
    value at the step's end for the sensing; row k + 1 of ``out`` gets the DAQ's
    values. Returns the steps done: ``acc.size − 1``, or the step at which
    MuJoCo diverged.

    Parameters
    ----------
    specimen : tuple
        :attr:`vlab.specimen.Specimen.kernel` of the conventional test's model.
    sensors : tuple
        :attr:`vlab.loading.sensors.SensorArray.kernel`.
    acc : ndarray
        Ground acceleration at the loop step, m/s², from t = 0.
    gravity, disableflags : ndarray
        The model's ``opt.gravity`` and :func:`disableflags_view`.
    no_sensors : int
        MuJoCo's sensor disable bit.
    out : ndarray, shape (acc.size, n_channels)
    """
    values = sensors[6]
    for k in range(acc.size - 1):
        gravity[0] = -0.5 * (acc[k] + acc[k + 1])
        disableflags[0] |= no_sensors
        ok = advance_kernel(specimen)
        disableflags[0] &= ~no_sensors
        if not ok:
            return k
        gravity[0] = -acc[k + 1]
        sense_kernel(specimen)
        sensors_read(sensors, k + 1)
        for i in range(values.size):
            out[k + 1, i] = values[i]
    return acc.size - 1
