"""berkeley-insulator's table rig for its commissioning and its seed's checks.

The rehearsal runs on the shake-table kind (:mod:`vlab.labs.shake_table`);
this rig — the realistic table with or without the insulator, its servo or
three-variable control, valve and DAQ (:mod:`.kernels`) — is what the seed's
own procedures drive directly: the bare-table runs that identify the
feed-forward error compensator (:func:`bare_table_simulate`, "RTHS runs
conducted on the bare shaking table") and the open-loop runs of
``identify``/``stability`` (:func:`.planning.rig_run`).
"""

from __future__ import annotations

import numpy as np

from vlab.controllers.linear import DigitalFilter
from vlab.loading.hydraulics import ServoValve
from vlab.loading.sensors import SensorArray
from vlab.loading.servo import TableServo, TableServoSettings
from vlab.loading.tvc import ReferenceGenerator, ThreeVariableController
from vlab.params import ParamSet
from vlab.specimen import DivergenceError, Specimen

from .parameters import _NO_SENSORS, actuator_specs, loop_steps
from .specimen import _check_physics_step, build_physical, sensors
from .insulator import insulator_design
from .table_control import table_servo_settings, table_tvc, tvc_settings  # noqa: F401 (re-exported)
from .kernels import SERVO, TVC, bare_table_steps, disableflags_view, rig_drive, rig_readings, rig_sense


class TableRig:
    """The realistic table: platform (with or without the insulator), valve, controller, DAQ.

    Parameters
    ----------
    p : ParamSet
    n_steps : int
        Loop steps of the run (sensor noise is drawn for all of them).
    rng : numpy.random.Generator
    specimen : bool, optional
        With the insulator (False: the bare table).

    Attributes
    ----------
    x_meas, a_meas, dp_meas : float
        The latest LVDT (m), accelerometer (m/s²) and differential-pressure
        force (N) readings.
    u : float
        The last servo-valve command, V.
    kernel : tuple
        What the kernels of :mod:`.kernels` take (the same arrays as the methods use).
    """

    def __init__(self, p: ParamSet, n_steps: int, rng: np.random.Generator, specimen: bool = True):
        dt, dtp = loop_steps(p)
        if specimen:
            _check_physics_step(p, insulator_design(p))
        self.dt = dt
        self.specimen = Specimen(build_physical(p, specimen=specimen), dt, dtp)
        (self.act_spec,) = actuator_specs(p)
        self.valve = ServoValve(self.act_spec, dt)
        self.sensors = SensorArray(sensors(p, False, specimen), self.specimen, n_steps, rng)
        s = self.sensors
        self.i_x, self.i_a, self.i_dp = s.index("table.lvdt"), s.index("table.acc"), s.index("table.dp_force")
        self.i_act = self.specimen.actuator_index("table")
        self.mode = p["table.control"]
        self._tvc = self._servo = self._ref = None
        if self.mode == "tvc":
            self._tvc = ThreeVariableController(table_tvc(p), self.act_spec, dt)
        else:
            self._servo = TableServo(table_servo_settings(p), self.act_spec, dt)
            self._ref = ReferenceGenerator(dt)
        # the controller not in use: an inert one, so that the kernel's types do not depend on the mode
        servo = self._servo or TableServo(TableServoSettings(kp=0.0), self.act_spec, dt)
        ref = self._ref or self._tvc.reference
        tvc = self._tvc or _InertTVC(dt)
        #: x_meas, a_meas, dp_meas, u
        self.signals = np.zeros(4)
        d = self.specimen.data
        self._disableflags = disableflags_view(self.specimen.model)
        self.kernel = (servo.kernel, ref.kernel, tvc.kernel, self.valve.kernel, self.sensors.kernel,
                       self.specimen.kernel, TVC if self._tvc is not None else SERVO,
                       np.array([self.i_x, self.i_a, self.i_dp, self.i_act], dtype=np.int64),
                       self._disableflags, _NO_SENSORS, d.ctrl, d.actuator_force, self.signals,
                       d.actuator_length, d.actuator_velocity)

    x_meas = property(lambda self: float(self.signals[0]), doc="The latest LVDT reading, m.")
    a_meas = property(lambda self: float(self.signals[1]),
                      doc="The latest table accelerometer reading, m/s².")
    dp_meas = property(lambda self: float(self.signals[2]),
                       doc="The latest differential-pressure force reading, N.")
    u = property(lambda self: float(self.signals[3]), doc="The last servo-valve command, V.")

    def drive(self, x_cmd: float) -> None:
        """Servo-valve command for a displacement command due at the end of the step.

        Parameters
        ----------
        x_cmd : float
            Displacement command, m.
        """
        rig_drive(self.kernel, x_cmd)

    def measure(self, k: int) -> np.ndarray:
        """Refresh the sensors after the physics step; return the DAQ values.

        Parameters
        ----------
        k : int
            Sample index of the sensor noise (the end of step ``k − 1``).
        """
        rig_sense(self.kernel)
        v = self.sensors.read(k)            # (where a sensor fault is installed)
        rig_readings(self.kernel)
        return v


class _InertTVC:
    """The kernel of a :class:`ThreeVariableController` with every gain zero (never stepped)."""

    def __init__(self, dt: float):
        self.reference = ReferenceGenerator(dt)
        self.kernel = (self.reference.kernel, DigitalFilter.gain_only(0.0).kernel, np.zeros(9),
                       np.zeros(4))


_BARE_CACHE: dict = {}
_BARE_KEYS = ("table.", "hydraulics.", "loop.", "sensors.")


def bare_table_simulate(p: ParamSet, command: np.ndarray, seed: int = 0) -> np.ndarray:
    """Run the bare table (no specimen) on a displacement command history.

    What the seed did to identify its error function ("RTHS runs conducted on
    the bare shaking table"); this is ``plant.simulate`` of the table channel.
    Results are cached per table parameters and command.

    Parameters
    ----------
    p : ParamSet
    command : ndarray
        Displacement command at every loop step, m (``command[k]`` due at the
        end of step k).
    seed : int, optional
        Seed of the sensor noise.

    Returns
    -------
    ndarray
        The LVDT reading at the end of every step, m.
    """
    import hashlib
    cmd = np.ascontiguousarray(command, float)
    items = tuple(sorted((k, v) for k, v in p.values.items() if k.startswith(_BARE_KEYS)))
    key = (items, hashlib.sha1(cmd.tobytes()).hexdigest(), seed)
    if key in _BARE_CACHE:
        return _BARE_CACHE[key].copy()
    n = cmd.size
    rig = TableRig(p, n, np.random.default_rng(seed), specimen=False)
    out = np.empty(n)
    done = bare_table_steps(rig.kernel, cmd, out)
    if done < n:
        raise DivergenceError(rig.specimen.divergence_message())
    if len(_BARE_CACHE) > 32:
        _BARE_CACHE.clear()
    _BARE_CACHE[key] = out
    return out.copy()
