"""What a rehearsal arms around its loop: size bounds, faults, watchdogs, and their report.

The glue between :func:`vlab.rehearse` and :mod:`vlab.bounds`,
:mod:`vlab.faults` and :mod:`vlab.watchdogs`, kept here so that the rehearsal
itself only calls one function per concern.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Optional, Sequence

from vlab import bounds
from vlab.errors import InputError
from vlab.faults import Fault, FaultSchedule, parse_faults as _parse, sensor_arrays, valves
from vlab.watchdogs import Watchdogs


def parse_faults(faults: Any, ideal: bool) -> list[Fault]:
    """The ``--fault`` list parsed; refused with ``--ideal`` (nothing to fail there).

    Parameters
    ----------
    faults : str, sequence of str, or None
        ``KIND[:CHANNEL]@T`` specs.
    ideal : bool
        The rehearsal uses the ideal loading system.
    """
    out = _parse(faults)
    if out and ideal:
        raise InputError(f"--fault {out[0].label}: an ideal loading system has no transducers, "
                         f"valves or supply to fail; drop --ideal")
    return out


def check_size(preset: Any, duration_s: float, dt: float) -> int:
    """Refuse, before the motion is resampled, a run too long or with too many steps.

    Parameters
    ----------
    preset : vlab.labs.Preset
        The lab (its sensors and actuators give a lower bound on the history width).
    duration_s : float
        The motion's duration, s.
    dt : float
        Control step, s.
    """
    steps = bounds.check_steps(duration_s, dt)
    # a lower bound on the values kept per step, before the loading system exists
    bounds.check_history(steps, len(preset.sensors) + 3 * len(preset.actuators) + 4, dt)
    return steps


def check_history(columns: Sequence[str], loading: Any, n_steps: int, dt: float) -> int:
    """Refuse histories over the budget, before the record is allocated.

    Parameters
    ----------
    columns : sequence of str
        The record's columns.
    loading : object
        The loading system (its joints are kept per step for the 3D replay).
    n_steps : int
        Control steps.
    dt : float
        Control step, s.
    """
    nq = int(loading.specimen.model.nq)
    return bounds.check_history(n_steps, len(columns) + nq + 8, dt)


def arm(preset: Any, loading: Any, p: Any, dt: float, faults: Sequence[Fault],
        ideal: bool) -> tuple[Optional[FaultSchedule], Optional[Watchdogs]]:
    """The fault schedule (None without faults) and the watchdogs (None when ideal).

    Parameters
    ----------
    preset : vlab.labs.Preset
    loading : object
        The loop's loading system.
    p : vlab.params.ParamSet
    dt : float
        Control step, s.
    faults : sequence of Fault
    ideal : bool
    """
    watch = None
    if not ideal:
        watch = Watchdogs(sensor_arrays(loading), valves(loading, preset.actuators), dt)
        if not watch.arrays and not watch.valves:
            watch = None
    schedule = None
    if faults:
        specs = dict(zip(preset.actuators, preset.kind.actuator_specs(p)))
        schedule = FaultSchedule(list(faults), preset, loading, specs, dt)
    return schedule, watch


def attributed(outcome: Any, schedule: Optional[FaultSchedule], dt: float) -> Any:
    """The run's outcome, its abort reason followed by the injected fault that preceded it.

    Parameters
    ----------
    outcome : vlab.hybrid.loop.RunOutcome
    schedule : FaultSchedule or None
    dt : float
        Control step, s.
    """
    if schedule is None or outcome.status != "aborted" or not outcome.abort_reason:
        return outcome
    return replace(outcome, abort_reason=schedule.attribute(outcome.abort_reason, outcome.steps * dt))


def report_entries(outcome: Any, schedule: Optional[FaultSchedule], dt: float) -> dict:
    """``report.json`` entries: ``"faults"`` (always a list) and ``"interrupted"``.

    Parameters
    ----------
    outcome : vlab.hybrid.loop.RunOutcome
    schedule : FaultSchedule or None
    dt : float
        Control step, s.
    """
    t_end = outcome.steps * dt
    out: dict = {"faults": schedule.account(outcome.status, outcome.abort_reason, t_end)
                 if schedule is not None else []}
    if outcome.status == "interrupted":
        from vlab.interrupt import STOP
        out["interrupted"] = {"signal": STOP.signal_name, "at_s": t_end, "steps": outcome.steps}
    return out
