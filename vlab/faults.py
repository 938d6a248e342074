"""Lab faults injected into the physical half: ``--fault KIND[:CHANNEL]@T``.

A fault acts where it happens in a lab — on a transducer's reading, on a
servo-valve's flow into MuJoCo's oil column, on the hydraulic supply — from the
first control step that starts at or after ``T``. Nothing is faked in the
report: the loop, the lab's controllers, its interlocks and the watchdogs
(:mod:`vlab.watchdogs`) see the faulted physics and respond; the report then
lists each fault and what it led to.

Kinds
-----
``sensor-stuck[:CHANNEL]``
    The transducer's output freezes at its value at ``T`` (a jammed LVDT core,
    a load cell's bridge amplifier latched). The DAQ keeps sampling it, so the
    channel's noise and quantisation go on and no watchdog can tell; a loop
    closed on it loses its feedback (a stuck load cell under force control
    winds the actuator into a limit).
``sensor-dropout[:CHANNEL]``
    The channel delivers no new samples: the DAQ holds its last value exactly
    (a cable or DAQ-link loss). The stale-sensor watchdog detects it.
``valve-stuck[:CHANNEL]``
    The servo-valve spool jams at its opening at ``T``: the flow into the
    actuator is held at its value over the last step whatever the controller
    commands (the pressure-drop and leakage terms are held with it).
``supply-loss[:CHANNEL]``
    The hydraulic supply pressure is lost (pump trip): it bleeds down from the
    accumulators as ``P_s(t) = P_s·exp(−(t − T)/τ)``, τ = :data:`SUPPLY_BLEED_S`,
    so the valves deliver ever less flow against the load (orifice law
    ``Q ∝ √(P_s(t) − sign(Q)·P_L)``); the lab's low-pressure interlock stops the
    test when ``P_s(t)`` falls below :data:`SUPPLY_LOW_FRACTION` of the nominal
    pressure. Without CHANNEL the whole power unit is lost (every actuator);
    with it, one actuator's service manifold.

CHANNEL is a sensor name from ``vlab describe`` (``force.load_cell``) or, for
the sensor kinds, a loading channel, meaning the transducer it is controlled
on (``force`` → its load cell, ``table`` → its LVDT). Without CHANNEL a fault
hits the preset's primary channel.

A run without faults pays nothing for this module: the loop compares the step
number with the next fault step (−1), and everything else is installed on the
faulted objects only when the fault hits.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Iterable, Optional, Sequence

from vlab.errors import InputError
from vlab.loading.sensors import SensorArray
from vlab.watchdogs import describe_sensor

KINDS = ("sensor-stuck", "sensor-dropout", "valve-stuck", "supply-loss")
#: accumulator bleed-down time constant of a lost supply, s
SUPPLY_BLEED_S = 0.3
#: the low-pressure interlock trips below this fraction of the nominal supply pressure
SUPPLY_LOW_FRACTION = 0.6

_SPEC = re.compile(r"^\s*([a-z-]+)\s*(?::\s*([A-Za-z0-9_.\-]+)\s*)?@\s*(\S+)\s*$")


@dataclass
class Fault:
    """One fault to inject.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    channel : str or None
        As given (None: the default target).
    time_s : float
        When it hits, s.
    target : str
        The resolved sensor or actuator (empty until resolved).
    step : int
        First control step it acts in (-1 until resolved).
    acted_at_s : float or None
        Start time of that step, once it acted.
    """

    kind: str
    channel: Optional[str]
    time_s: float
    target: str = ""
    step: int = -1
    acted_at_s: Optional[float] = None

    @property
    def label(self) -> str:
        """``KIND:CHANNEL@T`` as given."""
        return f"{self.kind}{':' + self.channel if self.channel else ''}@{self.time_s:g}"

    @property
    def what(self) -> str:
        """What failed, in words (``load cell 'force.load_cell'``)."""
        if self.kind.startswith("sensor"):
            return describe_sensor(self.target)
        if self.kind == "valve-stuck":
            return f"servo-valve of actuator '{self.target}'"
        return ("hydraulic power unit (every actuator)" if self.target == "*"
                else f"hydraulic supply of actuator '{self.target}'")


def parse_fault(spec: Any) -> Fault:
    """A :class:`Fault` from ``KIND[:CHANNEL]@T`` (or a Fault, passed through).

    Parameters
    ----------
    spec : str or Fault
        E.g. ``"sensor-stuck:force@5"``.

    Raises
    ------
    InputError
        For another form, an unknown kind or a time that is not a finite number ≥ 0.
    """
    if isinstance(spec, Fault):
        return Fault(spec.kind, spec.channel, spec.time_s)
    text = str(spec)
    m = _SPEC.match(text)
    if not m:
        raise InputError(f"--fault {text!r}: expected KIND[:CHANNEL]@T (T in s), e.g. "
                         f"sensor-stuck:force@5; kinds: {', '.join(KINDS)}")
    kind, channel, when = m.groups()
    if kind not in KINDS:
        raise InputError(f"--fault {text!r}: unknown kind {kind!r}; expected one of {', '.join(KINDS)}")
    try:
        t = float(when)
    except ValueError:
        t = float("nan")
    if not (math.isfinite(t) and t >= 0.0):
        raise InputError(f"--fault {text!r}: time {when!r} s: expected a finite number of seconds ≥ 0")
    return Fault(kind, channel, t)


def parse_faults(specs: Optional[Iterable[Any]]) -> list[Fault]:
    """Every ``--fault`` parsed (see :func:`parse_fault`).

    Parameters
    ----------
    specs : iterable of str or Fault, or None
        The faults; a single string is one fault.
    """
    if specs is None:
        return []
    if isinstance(specs, (str, Fault)):
        specs = [specs]
    return [parse_fault(s) for s in specs]


def sensor_arrays(loading) -> list[SensorArray]:
    """The :class:`SensorArray` objects of a loading system (attributes, one level deep).

    Parameters
    ----------
    loading : object
        The loop's loading system.
    """
    found: list[SensorArray] = []
    for obj in _parts(loading):
        for v in vars(obj).values():
            if isinstance(v, SensorArray) and all(v is not f for f in found):
                found.append(v)
    return found


def valves(loading, channels: Sequence[str]) -> list[tuple[str, Any]]:
    """``(channel, valve)`` for each servo-valve model of a loading system.

    A ``valves`` sequence pairs with the channels in order; a single ``valve``
    belongs to a one-channel lab.

    Parameters
    ----------
    loading : object
        The loop's loading system.
    channels : sequence of str
        The preset's loading channels, in order.
    """
    for obj in _parts(loading):
        d = vars(obj)
        many = d.get("valves")
        if isinstance(many, (list, tuple)) and len(many) == len(channels):
            return list(zip(channels, many))
        if d.get("valve") is not None and len(channels) == 1:
            return [(channels[0], d["valve"])]
    return []


def _parts(loading) -> list:
    out = [loading]
    for v in vars(loading).values():
        if hasattr(v, "__dict__") and type(v).__module__.startswith("vlab.labs"):
            out.append(v)
    return out


@dataclass
class FaultSchedule:
    """The faults of one run, installed on the physical half when they hit.

    Parameters
    ----------
    faults : sequence of Fault
    preset : vlab.labs.Preset
        The lab (channels, primary channel).
    loading : object
        The loop's loading system.
    specs : mapping
        ``{channel: HydraulicActuatorSpec}`` (force capacity, supply pressure).
    dt : float
        Control step, s.
    """

    faults: Sequence[Fault]
    preset: Any
    loading: Any
    specs: dict
    dt: float
    _pending: list = field(default_factory=list)
    _after_drive: list = field(default_factory=list)
    _checks: list = field(default_factory=list)

    def __post_init__(self):
        self.arrays = sensor_arrays(self.loading)
        self.channels = tuple(self.preset.actuators)
        for f in self.faults:
            self._resolve(f)
            f.step = max(0, int(math.ceil(f.time_s / self.dt - 1e-9)))
        self._pending = sorted(self.faults, key=lambda f: f.step)

    # -- resolution ------------------------------------------------------------------
    def _sensor(self, name: str) -> tuple[SensorArray, int]:
        for arr in self.arrays:
            if name in arr.names:
                return arr, arr.names.index(name)
        raise KeyError(name)

    def _resolve(self, f: Fault) -> None:
        lab = self.preset.id
        names = [n for arr in self.arrays for n in arr.names]
        if f.kind.startswith("sensor"):
            if not names:
                raise InputError(f"--fault {f.label}: {lab}'s loading system in this mode has no "
                                 f"transducers to fail")
            ch = f.channel or self.preset.primary_channel
            if ch in names:
                f.target = ch
                return
            if ch in self.channels:
                table = self.preset.kind.feedback_sensors
                for cand in (table.get(ch), f"{ch}.lvdt", f"{ch}.load_cell",
                             *[n for n in names if n.startswith(ch + ".")]):
                    if cand in names:
                        f.target = cand
                        return
            raise InputError(f"--fault {f.label}: no sensor or loading channel {ch!r} on {lab}; "
                             f"sensors: {', '.join(names)}; channels: {', '.join(self.channels)}")
        if f.kind == "supply-loss" and f.channel is None:
            f.target = "*"
        else:
            ch = f.channel or self.preset.primary_channel
            if ch not in self.channels:
                raise InputError(f"--fault {f.label}: no actuator {ch!r} on {lab}; actuators: "
                                 f"{', '.join(self.channels)}")
            f.target = ch
        try:
            for ch in (self.channels if f.target == "*" else (f.target,)):
                self.loading.specimen.actuator_index(ch)
        except Exception:
            raise InputError(f"--fault {f.label}: {lab}'s loading system in this mode has no "
                             f"servo-hydraulic actuator {f.target!r} to fail") from None

    # -- the loop's hook -------------------------------------------------------------
    @property
    def next_step(self) -> int:
        """The next step a fault acts in, or -1."""
        return self._pending[0].step if self._pending else -1

    def fire(self, n: int) -> int:
        """Install every fault due at step ``n``; return the next fault step (-1: none).

        Parameters
        ----------
        n : int
            The step about to run (it starts at ``n·dt``).
        """
        while self._pending and self._pending[0].step <= n:
            f = self._pending.pop(0)
            f.acted_at_s = n * self.dt
            getattr(self, "_" + f.kind.replace("-", "_"))(f)
        return self.next_step

    # -- the faults ------------------------------------------------------------------
    def _sensor_stuck(self, f: Fault) -> None:
        arr, i = self._sensor(f.target)
        frozen = float(arr.true_values[i])
        q = arr._res[i]
        noise = arr._noise
        read = arr.read

        def stuck_read(n: int):
            vals = read(n)
            v = frozen + noise[n, i]
            vals[i] = q * math.floor(v / q + 0.5) if q > 0.0 else v
            return vals
        arr.read = stuck_read

    def _sensor_dropout(self, f: Fault) -> None:
        arr, i = self._sensor(f.target)
        held = float(arr.values[i])
        read = arr.read

        def dropped_read(n: int):
            vals = read(n)
            vals[i] = held
            return vals
        arr.read = dropped_read

    def _valve_stuck(self, f: Fault) -> None:
        specimen = self.loading.specimen
        ctrl = specimen.data.ctrl
        i = specimen.actuator_index(f.target)
        held = float(ctrl[i])

        def hold(n: int, t: float) -> None:
            ctrl[i] = held
        self._add_after_drive(hold)

    def _supply_loss(self, f: Fault) -> None:
        specimen = self.loading.specimen
        ctrl, force = specimen.data.ctrl, specimen.data.actuator_force
        chans = self.channels if f.target == "*" else (f.target,)
        items = [(specimen.actuator_index(ch), 1.0 / self.specs[ch].force_capacity_n) for ch in chans]
        t0, tau = f.acted_at_s, SUPPLY_BLEED_S
        p_nominal = self.specs[chans[0]].supply_pressure_pa

        def bleed(n: int, t: float) -> None:
            ratio = math.exp(-max(0.0, t - self.dt - t0) / tau)
            for i, inv_cap in items:
                q = ctrl[i]
                load = force[i] * inv_cap if q >= 0.0 else -force[i] * inv_cap
                nominal, now = 1.0 - load, ratio - load
                ctrl[i] = q * math.sqrt(now / nominal) if nominal > 0.0 and now > 0.0 else 0.0

        def low_pressure(t: float) -> Optional[str]:
            ratio = math.exp(-max(0.0, t - t0) / tau)
            if ratio < SUPPLY_LOW_FRACTION:
                return (f"interlock: hydraulic supply pressure fell below the low-pressure limit "
                        f"{SUPPLY_LOW_FRACTION * p_nominal / 1e6:.3g} MPa ({100 * SUPPLY_LOW_FRACTION:.0f} % "
                        f"of {p_nominal / 1e6:.3g} MPa; {f.what}) at t={t:.3f} s")
            return None
        self._add_after_drive(bleed)
        self._add_check(low_pressure)

    def _add_after_drive(self, fn) -> None:
        if not self._after_drive:
            loading, hooks = self.loading, self._after_drive
            drive = loading.drive

            def faulted_drive(n: int, t: float, targets) -> None:
                drive(n, t, targets)
                for h in hooks:
                    h(n, t)
            loading.drive = faulted_drive
        self._after_drive.append(fn)

    def _add_check(self, fn) -> None:
        if not self._checks:
            loading, checks = self.loading, self._checks
            check = loading.check

            def faulted_check(t: float) -> Optional[str]:
                reason = check(t)
                for c in checks:
                    if reason is not None:
                        break
                    reason = c(t)
                return reason
            loading.check = faulted_check
        self._checks.append(fn)

    # -- the report ------------------------------------------------------------------
    def account(self, status: str, reason: Optional[str], t_end: float) -> list[dict]:
        """``report.json``'s ``"faults"``: each fault, when it acted and what it led to.

        Parameters
        ----------
        status : str
            How the run ended (``completed``, ``aborted``, ``interrupted``).
        reason : str or None
            The interlock's or watchdog's reason, for an aborted run.
        t_end : float
            Simulated time reached, s.
        """
        out = []
        reason = getattr(self, "stop_reason", None) or reason
        for f in self.faults:
            entry = {"kind": f.kind, "channel": f.channel, "target": f.target, "what": f.what,
                     "time_s": f.time_s, "acted_at_s": f.acted_at_s}
            if f.acted_at_s is None:
                entry["led_to"] = f"not reached: the run ended at t={t_end:.3f} s"
            elif status == "aborted":
                entry["led_to"] = (f"the test stopped {t_end - f.acted_at_s:.3f} s later: {reason}")
            elif status == "interrupted":
                entry["led_to"] = (f"nothing had stopped the test when it was interrupted "
                                   f"{t_end - f.acted_at_s:.3f} s later")
            else:
                entry["led_to"] = (f"the test rode through it: no interlock or watchdog tripped "
                                   f"in the {t_end - f.acted_at_s:.3f} s to the end")
            out.append(entry)
        return out

    def attribute(self, reason: str, t_end: float) -> str:
        """An abort reason followed by the injected fault that preceded it, if any.

        Parameters
        ----------
        reason : str
            The interlock's or watchdog's reason.
        t_end : float
            When the test stopped, s.
        """
        self.stop_reason = reason
        hit = [f for f in self.faults if f.acted_at_s is not None]
        if not hit:
            return reason
        f = max(hit, key=lambda f: f.acted_at_s)
        return (f"{reason} — {t_end - f.acted_at_s:.3f} s after the injected fault {f.kind} "
                f"on the {f.what} at t={f.acted_at_s:.3f} s")
