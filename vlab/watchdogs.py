"""The watchdogs a real lab's controller runs beside the actuator interlocks.

Checked by the RTHS loop every :data:`CHECK_EVERY` control steps (the cost is
one vector comparison per check, a fraction of a microsecond per step):

* **stale sensor** — a noisy channel whose reading has not changed, bit for
  bit, over :data:`STALE_CHECKS` consecutive checks delivers no new samples
  (a dropped-out transducer, a lost DAQ link): the test stops. Only channels
  whose noise is at least :data:`STALE_MIN_NOISE_OVER_RESOLUTION` times their
  quantisation step are watched (two samples of a live one are then equal with
  a probability below 0.3, so all 16 checks of the window with one below
  1.5e-9); exact or coarse channels cannot be told apart from a quiet signal
  and are not watched;
* **non-finite sensor** — a reading that is NaN or infinite stops the test;
* **command saturation** — a servo-valve held fully open (commanded spool at
  ≥ :data:`SATURATION_SPOOL` of its travel) for :data:`SATURATION_HOLD_S`
  seconds without a break means the loop has lost control of its actuator
  (an integrator winding up against a stuck valve, a frozen feedback): the
  test stops.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

from vlab.jit import njit
from vlab.loading.sensors import SensorArray

#: control steps between two watchdog checks
CHECK_EVERY = 8
#: consecutive unchanged checks that make a channel stale (128 control steps)
STALE_CHECKS = 16
#: a channel is watched for staleness when noise_rms ≥ this × resolution
STALE_MIN_NOISE_OVER_RESOLUTION = 1.0
#: |commanded spool| (fraction of full opening) counted as saturated
SATURATION_SPOOL = 0.98
#: how long a saturated valve command is tolerated, s
SATURATION_HOLD_S = 0.5

_KINDS = (("load_cell", "load cell"), ("lvdt", "displacement transducer (LVDT)"),
          ("acc", "accelerometer"), ("dp_force", "differential-pressure cell"),
          ("velocity", "velocity transducer"), ("strain", "strain gauge"),
          ("shear", "shear load cell"))


def describe_sensor(name: str) -> str:
    """``"load cell 'force.load_cell'"`` — the kind of transducer and its channel name.

    Parameters
    ----------
    name : str
        Sensor channel name.
    """
    last = name.rsplit(".", 1)[-1]
    for key, kind in _KINDS:
        if last.startswith(key) or last.endswith(key):
            return f"{kind} '{name}'"
    return f"sensor '{name}'"


def spool_attribute(valve) -> Optional[str]:
    """Name of a valve object's normalised spool position (``spool`` or ``x``), or None.

    Parameters
    ----------
    valve : object
        A :class:`~vlab.loading.hydraulics.ServoValve` or a lab's own valve model.
    """
    for attr in ("spool", "x"):
        if isinstance(getattr(valve, attr, None), float):
            return attr
    return None


class Watchdogs:
    """Stale and non-finite sensors, saturated valve commands.

    Parameters
    ----------
    arrays : sequence of SensorArray
        The lab's measured channels.
    valves : sequence of (str, object)
        ``(channel, valve)``: each servo-valve with its loading channel's name.
    dt : float
        Control step, s.
    """

    def __init__(self, arrays: Sequence[SensorArray], valves: Sequence[tuple], dt: float):
        self.arrays = []
        for arr in arrays:
            watched = [i for i, s in enumerate(arr.sensors)
                       if s.noise_rms > 0.0 and s.noise_rms >= STALE_MIN_NOISE_OVER_RESOLUTION * s.resolution
                       and arr._noise.shape[0] > 0 and float(np.max(np.abs(arr._noise[:, i]), initial=0.0)) > 0.0]
            if watched:
                self.arrays.append((arr, watched))
        self.valves = [(ch, v, spool_attribute(v)) for ch, v in valves]
        self.valves = [(ch, v, a) for ch, v, a in self.valves if a is not None]
        self.sat_limit = max(1, int(math.ceil(SATURATION_HOLD_S / (CHECK_EVERY * dt))))
        self.dt = dt
        # the watched channels as (array, channel) rows, their last reading and unchanged count
        self._channels = np.array([(a, i) for a, (_, idx) in enumerate(self.arrays) for i in idx],
                                  dtype=np.int64).reshape(-1, 2)
        self._last = np.full(len(self._channels), math.nan)
        self._same = np.zeros(len(self._channels), dtype=np.int64)
        self._sat = np.zeros(len(self.valves), dtype=np.int64)
        # one spool array per valve (element 0: the spool), when every valve keeps it in one
        spools = [getattr(v, "spool_state", None) for _, v, _ in self.valves]
        self.compiled = all(isinstance(a, np.ndarray) for a in spools)
        #: what :func:`watchdogs_check` takes (when :attr:`compiled`)
        self.kernel = (tuple(arr.values for arr, _ in self.arrays) or (np.zeros(0),),
                       self._channels, self._last, self._same,
                       tuple(spools) if spools and self.compiled else (np.zeros(1),),
                       self._sat if spools else np.zeros(0, dtype=np.int64), self.sat_limit)
        #: the code of the watchdog that fired in compiled steps (:meth:`reason`)
        self.fired = np.zeros(1, dtype=np.int64)

    def check(self, t: float) -> Optional[str]:
        """The reason to stop at time ``t`` (s), or None.

        Parameters
        ----------
        t : float
            Time at the end of the step just done, s.
        """
        if self.compiled:
            return self.reason(watchdogs_check(self.kernel), t)
        code = watchdogs_check(self.kernel[:4] + ((np.zeros(1),), np.zeros(0, dtype=np.int64),
                                                  self.sat_limit))
        if code:
            return self.reason(code, t)
        for k, (ch, valve, attr) in enumerate(self.valves):
            if abs(getattr(valve, attr)) >= SATURATION_SPOOL:
                self._sat[k] += 1
                if self._sat[k] >= self.sat_limit:
                    return self.reason(_SATURATED * _CODE + k, t)
            else:
                self._sat[k] = 0
        return None

    def reason(self, code: int, t: float) -> Optional[str]:
        """The message of a :func:`watchdogs_check` code (0: None) at time ``t``, s."""
        kind, k = divmod(int(code), _CODE)
        if kind == _NON_FINITE:
            arr = self.arrays[k][0]
            bad = [arr.names[i] for i, v in enumerate(arr.values.tolist()) if not math.isfinite(v)]
            return f"watchdog: {describe_sensor(bad[0])} reads a non-finite value at t={t:.3f} s"
        if kind == _STALE:
            a, i = self._channels[k]
            arr = self.arrays[a][0]
            held = STALE_CHECKS * CHECK_EVERY * self.dt
            return (f"watchdog: {describe_sensor(arr.names[i])} delivered no new sample "
                    f"for {1e3 * held:.0f} ms (stale at {arr.values[i]:.6g}) at t={t:.3f} s")
        if kind == _SATURATED:
            return (f"watchdog: actuator '{self.valves[k][0]}' servo-valve command saturated (spool fully "
                    f"open) for {SATURATION_HOLD_S:g} s at t={t:.3f} s")
        return None


def watchdogs_kernel(watchdogs: Optional[Watchdogs]):
    """What :func:`watchdogs_step` takes for ``watchdogs`` (None: an inert one), or None.

    None when a valve of ``watchdogs`` keeps its spool outside an array (its
    loading system cannot run compiled steps with these watchdogs).

    Parameters
    ----------
    watchdogs : Watchdogs or None
    """
    if watchdogs is None:
        inert = ((np.zeros(0),), np.zeros((0, 2), dtype=np.int64), np.zeros(0),
                 np.zeros(0, dtype=np.int64), (np.zeros(1),), np.zeros(0, dtype=np.int64), 1)
        return inert, -1, np.zeros(1, dtype=np.int64)
    if not watchdogs.compiled:
        return None
    return watchdogs.kernel, CHECK_EVERY - 1, watchdogs.fired


@njit
def watchdogs_step(watchdogs, n: int) -> bool:
    """The watchdogs after step ``n`` in compiled steps: False when one fired (a kernel).

    They are checked after the steps with ``n % CHECK_EVERY == CHECK_EVERY − 1``,
    as in the plain loop; the code of the one that fired goes to
    :attr:`Watchdogs.fired` (the loop returns ``STEP_WATCHDOG``).

    Parameters
    ----------
    watchdogs : tuple
        :func:`watchdogs_kernel`.
    n : int
        The step just done.
    """
    kernel, mask, fired = watchdogs
    if (n & mask) != mask:
        return True
    code = watchdogs_check(kernel)
    if code:
        fired[0] = code
        return False
    return True


_CODE = 1_000_000
_NON_FINITE, _STALE, _SATURATED = 1, 2, 3


@njit
def watchdogs_check(watchdogs) -> int:
    """One watchdog check (a kernel): 0, or which watchdog fired (:meth:`Watchdogs.reason`).

    The sensor arrays in order, each first for a non-finite reading, then its
    watched channels for staleness; then the valves for saturation. Counters
    advance as in a lab controller's check.

    Parameters
    ----------
    watchdogs : tuple
        :attr:`Watchdogs.kernel`.
    """
    values, channels, last, same, spools, sat, sat_limit = watchdogs
    k = 0
    for a in range(len(values)):
        if k >= channels.shape[0] or channels[k, 0] != a:
            continue
        vals = values[a]
        total = 0.0
        for v in vals:
            total += v
        if not math.isfinite(total):
            return _NON_FINITE * _CODE + a
        while k < channels.shape[0] and channels[k, 0] == a:
            v = vals[channels[k, 1]]
            if v == last[k]:
                same[k] += 1
                if same[k] >= STALE_CHECKS:
                    return _STALE * _CODE + k
            else:
                same[k] = 0
                last[k] = v
            k += 1
    for j in range(sat.size):
        if abs(spools[j][0]) >= SATURATION_SPOOL:
            sat[j] += 1
            if sat[j] >= sat_limit:
                return _SATURATED * _CODE + j
        else:
            sat[j] = 0
    return 0
