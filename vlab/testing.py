"""Helpers for validating controllers on the virtual lab, headless, in pytest.

The pytest plugin (:mod:`vlab.pytest_plugin`, registered through the
``pytest11`` entry point when vlab is installed) provides the fixtures
``vlab_lab`` and ``vlab_motion``; this module provides the checks:

* :func:`check_controller` — conformance of a user controller: it returns a
  float for float inputs (a MIMO controller, one with ``channels``: an array
  of one command per channel), does not turn a NaN measurement into a NaN
  command silently (it may raise), is deterministic for a fixed seed, and
  costs well under the loop's real-time budget per step;
* :func:`assert_tracking` — a readable assertion on a channel's tracking.

A test then reads::

    def test_my_controller(vlab_lab):
        result = vlab_lab.rehearse(compensator=MyController(), duration=10, seed=1)
        assert result.tracking["force"].delay_ms < 2
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from vlab.controllers.base import PlantModel
from vlab.lab import Lab, load_lab


@dataclass
class Conformance:
    """What :func:`check_controller` measured.

    Attributes
    ----------
    channel : str
        The channel the controller was checked on.
    step_cost_us : float
        Median cost of one ``step`` call, µs.
    budget_us : float
        The loop's budget per step (the loop step), µs.
    deterministic : bool
        Two runs with the same seed gave identical commands.
    """

    channel: str
    step_cost_us: float
    budget_us: float
    deterministic: bool


def _fresh(controller: Any) -> Any:
    try:
        return copy.deepcopy(controller)
    except Exception:  # noqa: BLE001 - a controller that cannot be copied is reused
        return controller


def check_controller(controller: Any, lab: Lab | str | None = None, channel: Optional[str] = None,
                     duration: float = 2.0, seed: int = 0,
                     max_budget_fraction: float = 0.25) -> Conformance:
    """Check a user controller against the controller protocol; raise AssertionError if it fails.

    Parameters
    ----------
    controller : object
        Has ``step(t, target, measured) -> float`` (and optionally ``reset(plant)``),
        or is a MIMO controller: ``channels`` (tuple of channel names) and
        ``step(t, targets, measured) -> array`` (:mod:`vlab.controllers.mimo`).
    lab : Lab or str, optional
        The lab (or preset id) to check it on; default ``jhu-4story``, or
        ``lehigh-3story`` for a MIMO controller.
    channel : str, optional
        The channel it drives (default: the preset's primary channel; a MIMO
        controller's channels are its own).
    duration : float
        Length of the two determinism runs, s.
    seed : int
        Seed of both runs.
    max_budget_fraction : float
        Largest allowed share of the loop step that one ``step`` call may take
        (the rest of the loop needs the remainder).

    Returns
    -------
    Conformance
    """
    from vlab.controllers.mimo import is_mimo
    if is_mimo(controller):
        return _check_mimo_controller(controller, lab or "lehigh-3story", duration, seed,
                                      max_budget_fraction)
    lab = load_lab(lab or "jhu-4story") if isinstance(lab, (str, type(None))) else lab
    channel = channel or lab.preset.primary_channel
    name = type(controller).__name__
    dt, _ = lab.preset.kind.loop_steps(lab.params)
    c = _fresh(controller)
    if hasattr(c, "reset"):
        c.reset(PlantModel(dt=dt))
    y = c.step(0.0, 1.0, 0.0)
    if np.size(y) != 1:
        raise AssertionError(f"{name}.step returned shape {np.shape(y)}; expected a float")
    if not math.isfinite(float(np.asarray(y).reshape(()))):
        raise AssertionError(f"{name}.step(0, 1.0, 0.0) returned {y}; expected a finite float")
    try:
        y_nan = c.step(dt, 1.0, float("nan"))
    except Exception:  # noqa: BLE001 - raising on a NaN measurement is acceptable
        y_nan = 0.0
    if not math.isfinite(float(np.asarray(y_nan).reshape(()))):
        raise AssertionError(f"{name}.step turned a NaN measurement into a NaN command silently; "
                             f"raise an exception or hold a finite command instead")
    c = _fresh(controller)
    if hasattr(c, "reset"):
        c.reset(PlantModel(dt=dt))
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(2000)
    costs = np.empty(len(x))
    for k in range(len(x)):
        t0 = time.perf_counter()
        c.step(k * dt, float(x[k]), float(0.9 * x[k - 1] if k else 0.0))
        costs[k] = time.perf_counter() - t0
    cost = float(np.median(costs))
    if cost > max_budget_fraction * dt:
        raise AssertionError(f"{name}.step costs {1e6 * cost:.1f} µs per call, more than "
                             f"{100 * max_budget_fraction:.0f} % of the {1e6 * dt:.0f} µs loop step")
    runs = [lab.rehearse(compensator={channel: _fresh(controller)}, duration=duration, seed=seed)
            for _ in range(2)]
    a, b = (r.record[f"{channel}.command"] for r in runs)
    same = a.shape == b.shape and bool(np.array_equal(a, b))
    if not same:
        raise AssertionError(f"{name} is not deterministic: two runs with seed {seed} gave "
                             f"different commands on channel '{channel}'")
    return Conformance(channel=channel, step_cost_us=1e6 * cost, budget_us=1e6 * dt,
                       deterministic=same)


def _check_mimo_controller(controller: Any, lab: Lab | str, duration: float, seed: int,
                           max_budget_fraction: float) -> Conformance:
    lab = load_lab(lab) if isinstance(lab, str) else lab
    name = type(controller).__name__
    channels = tuple(controller.channels)
    n = len(channels)
    if not set(channels) <= set(lab.mimo_channels or lab.channels):
        raise AssertionError(f"{name}.channels {channels!r}: {lab.id} has channels "
                             f"{', '.join(lab.mimo_channels or lab.channels)}")
    plant = lab.plant_model() if lab.mimo_channels else None
    dt = plant.dt if plant is not None else lab.preset.kind.loop_steps(lab.params)[0]

    def fresh():
        c = _fresh(controller)
        if hasattr(c, "reset") and plant is not None:
            c.reset(plant)
        return c

    c = fresh()
    y = np.asarray(c.step(0.0, np.ones(n), np.zeros(n)), float)
    if y.shape != (n,):
        raise AssertionError(f"{name}.step returned shape {y.shape}; expected ({n},), one command "
                             f"per channel of {channels}")
    if not np.all(np.isfinite(y)):
        raise AssertionError(f"{name}.step(0, ones, zeros) returned {y.tolist()}; expected finite commands")
    try:
        y_nan = np.asarray(c.step(dt, np.ones(n), np.full(n, np.nan)), float)
    except Exception:  # noqa: BLE001 - raising on a NaN measurement is acceptable
        y_nan = np.zeros(n)
    if not np.all(np.isfinite(y_nan)):
        raise AssertionError(f"{name}.step turned a NaN measurement into a NaN command silently; "
                             f"raise an exception or hold finite commands instead")
    c = fresh()
    x = np.random.default_rng(seed).standard_normal((2000, n)) * 1e-3
    costs = np.empty(len(x))
    for k in range(len(x)):
        t0 = time.perf_counter()
        c.step(k * dt, x[k], 0.9 * x[k - 1] if k else np.zeros(n))
        costs[k] = time.perf_counter() - t0
    cost = float(np.median(costs))
    if cost > max_budget_fraction * dt:
        raise AssertionError(f"{name}.step costs {1e6 * cost:.1f} µs per call, more than "
                             f"{100 * max_budget_fraction:.0f} % of the {1e6 * dt:.0f} µs loop step")
    runs = [lab.rehearse(compensator=_fresh(controller), duration=duration, seed=seed)
            for _ in range(2)]
    same = all(np.array_equal(runs[0].record[f"{ch}.command"], runs[1].record[f"{ch}.command"])
               for ch in channels)
    if not same:
        raise AssertionError(f"{name} is not deterministic: two runs with seed {seed} gave "
                             f"different commands on channels {', '.join(channels)}")
    return Conformance(channel=",".join(channels), step_cost_us=1e6 * cost, budget_us=1e6 * dt,
                       deterministic=same)


def assert_tracking(result, channel: str, max_delay_ms: Optional[float] = None,
                    max_rms_error_pct: Optional[float] = None) -> None:
    """Assert a channel's tracking, with a message that gives every figure.

    Parameters
    ----------
    result : vlab.Result
    channel : str
        ``table``, ``force``, ``actuator`` …
    max_delay_ms : float, optional
        Largest allowed |delay|, ms.
    max_rms_error_pct : float, optional
        Largest allowed RMS tracking error, %.
    """
    if result.status != "completed":
        raise AssertionError(f"the rehearsal did not complete: {result.abort_reason}")
    tr = result.tracking[channel]
    problems = []
    if max_delay_ms is not None and abs(tr.delay_ms) > max_delay_ms:
        problems.append(f"delay {tr.delay_ms:.2f} ms exceeds {max_delay_ms:g} ms")
    if max_rms_error_pct is not None and tr.rms_error_pct > max_rms_error_pct:
        problems.append(f"RMS error {tr.rms_error_pct:.2f} % exceeds {max_rms_error_pct:g} %")
    if problems:
        raise AssertionError(f"channel '{channel}': " + "; ".join(problems)
                             + f" (delay {tr.delay_ms:.2f} ms, RMS error {tr.rms_error_pct:.2f} %, "
                               f"peak error {tr.peak_error_pct:.2f} %)")
