"""Sensors of the physical half: read from MuJoCo, then through the measurement path.

Each :class:`Sensor` reads one value of ``data.sensordata`` (times a scale, e.g.
a load cell's stiffness turning its deformation into force) and passes it
through the measurement-path filters of a data-acquisition channel: additive
Gaussian noise and quantisation. Noise is drawn for the whole run up front so
that the loop allocates nothing and a seed reproduces a run exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vlab.jit import njit


@njit
def read_channels(sensordata: np.ndarray, index: np.ndarray, scale: np.ndarray,
                  resolution: np.ndarray, noise: np.ndarray, n: int, true: np.ndarray,
                  values: np.ndarray) -> None:
    """The measurement path of every channel: scale, add noise, quantise (a kernel).

    Parameters
    ----------
    sensordata : ndarray
        MuJoCo's ``data.sensordata``.
    index, scale, resolution : ndarray
        Per channel: position in ``sensordata``, factor to the channel unit,
        quantisation step (0: none).
    noise : ndarray, shape (n_steps + 1, n_channels)
        The run's noise samples, channel unit.
    n : int
        The step (row of ``noise``).
    true, values : ndarray
        Filled with the exact and the measured value of each channel.
    """
    for i in range(index.size):
        v = sensordata[index[i]] * scale[i]
        true[i] = v
        v += noise[n, i]
        q = resolution[i]
        if q > 0.0:
            v = q * math.floor(v / q + 0.5)
        values[i] = v


@njit
def sensors_read(sensors, n: int) -> None:
    """:meth:`SensorArray.read` in compiled code: fill its values and true values at step ``n``.

    Parameters
    ----------
    sensors : tuple
        :attr:`SensorArray.kernel`.
    n : int
    """
    sd, index, scale, resolution, noise, true, values = sensors
    read_channels(sd, index, scale, resolution, noise, n, true, values)


@dataclass(frozen=True)
class Sensor:
    """One measured channel.

    Attributes
    ----------
    name : str
        Channel name (``table.acc``, ``force.load_cell`` …).
    mujoco_sensor : str
        Name of the MuJoCo sensor read.
    component : int
        Which value of a vector sensor (0 = x).
    scale : float
        Factor from the MuJoCo value to the channel's unit.
    unit : str
        Unit of the channel.
    noise_rms : float
        Standard deviation of the additive noise, channel unit.
    resolution : float
        Quantisation step, channel unit (0: none).
    """

    name: str
    mujoco_sensor: str
    component: int = 0
    scale: float = 1.0
    unit: str = ""
    noise_rms: float = 0.0
    resolution: float = 0.0


class SensorArray:
    """Reads a set of sensors into a preallocated vector every step.

    Parameters
    ----------
    sensors : sequence of Sensor
    specimen : vlab.specimen.Specimen
    n_steps : int
        Number of loop steps of the run (noise is drawn for all of them).
    rng : numpy.random.Generator
    ideal : bool
        Exact, noise-free, unquantised readings.
    """

    def __init__(self, sensors, specimen, n_steps: int, rng: np.random.Generator, ideal: bool = False):
        self.sensors = tuple(sensors)
        self.names = [s.name for s in self.sensors]
        self._sd = specimen.sensordata
        self._idx = np.array([specimen.sensor_index(s.mujoco_sensor) + s.component
                              for s in self.sensors], dtype=np.int64)
        self._scale = np.array([s.scale for s in self.sensors], dtype=float)
        self._res = np.array([0.0 if ideal else s.resolution for s in self.sensors], dtype=float)
        sig = np.array([0.0 if ideal else s.noise_rms for s in self.sensors])
        self._noise = rng.standard_normal((n_steps + 1, len(self.sensors))) * sig
        self.values = np.zeros(len(self.sensors))
        self.true_values = np.zeros(len(self.sensors))
        #: what :func:`sensors_read` takes
        self.kernel = (self._sd, self._idx, self._scale, self._res, self._noise,
                       self.true_values, self.values)

    def index(self, name: str) -> int:
        """Position of channel ``name`` in :attr:`values`."""
        return self.names.index(name)

    def read(self, n: int) -> np.ndarray:
        """Read every channel at step ``n``; return :attr:`values` (also fills :attr:`true_values`)."""
        read_channels(self._sd, self._idx, self._scale, self._res, self._noise, n,
                      self.true_values, self.values)
        return self.values
