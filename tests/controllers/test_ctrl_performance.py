"""Residual delay and tracking error of every compensator on two plants of known dynamics.

Plants (stepped by the harness, command → measurement):

* ``delay+lag``: 2048 Hz, a transport delay of 20 steps (9.77 ms) then a
  first-order lag T = 10 ms; the compensators get ``tf = 1/(1 + T s)`` (the
  delay-free part), the delay measured on the bare plant, and its simulator.
* ``benchmark``: the vRTHS benchmark plant G(s) of LABS.md at its nominal
  parameters, discretised (zero-order hold) at 4096 Hz; ``tf = G``.

Target: equal sines at 0.5, 0.9, 1.4, 2.1, 3.0, 3.8 and 5 Hz, 2 mm peak, 8 s;
figures over t ≥ 2 s (after every adaptation has settled).

Run ``python -m pytest tests/controllers -q -k table`` to print the table.
"""

import functools

import control as ct
import numpy as np
import pytest

from ctrl_harness import (DiscretePlant, benchmark_split_closed_form, benchmark_tf, plant_model,
                          run_loop, smooth_target)
from vlab.controllers.library import COMPENSATORS, make_compensator
from vlab.metrics import delay_by_xcorr

T_LAG = 0.010
K_DELAY = 20
DT_A = 1 / 2048
DT_B = 1 / 4096


@functools.lru_cache(maxsize=None)
def setup(plant_name):
    """(plant, plant model, target, pure transport delay in s) for a plant name."""
    if plant_name == "delay+lag":
        tf = ct.tf([1.0], [T_LAG, 1.0])
        plant = DiscretePlant.from_tf(tf, DT_A, K_DELAY)
        target = smooth_target(DT_A)
        return plant, plant_model(plant, DT_A, tf, target), target, K_DELAY * DT_A
    tf = benchmark_tf()
    plant = DiscretePlant.from_tf(tf, DT_B)
    target = smooth_target(DT_B)
    return plant, plant_model(plant, DT_B, tf, target), target, 0.0


@functools.lru_cache(maxsize=None)
def run(plant_name, comp_name):
    plant, model, target, _ = setup(plant_name)
    return run_loop(make_compensator(comp_name), plant, model, target)


PLANTS = ["delay+lag", "benchmark"]
# |residual delay| and RMS error as fractions of the uncompensated ones, and why:
LIMITS = {
    # identify or invert the dynamics themselves: nearly all of the lag and of the error go
    "ats": (0.05, 0.05),
    "model-based": (0.05, 0.05),
    # predict the target ≈ 20 ms ahead: the lag goes; at 5 Hz (ωτ ≈ 0.65) the
    # prediction's amplitude error (linear: |1 + jωτ| ≈ 1.2) leaves an RMS error
    "polynomial": (0.10, 0.30),
    "adaptive-inverse": (0.10, 0.30),
    # linear prediction with a fixed lead a little short of the lag: α = τ/Δt
    # leads by τ − Δt (Chen & Ricles' convention), the velocity regression of
    # feed-forward-error by less than τ (it absorbs the delay's jerk term)
    "inverse": (0.15, 0.30),
    "feedforward-error": (0.20, 0.30),
}


def test_xcorr_reads_a_known_delay_on_this_target():
    """The metric is trustworthy here: a pure delay δ of the target reads δ within 0.05 ms.

    (With 1/f amplitudes, dominated by 0.5 Hz, the same 6 s window reads 1 ms as
    0.1 ms: ``delay_by_xcorr`` is biased towards zero lag for targets with few
    cycles of their main component.)
    """
    dt = DT_B
    target = smooth_target(dt, 10.0)
    sl = slice(int(2 / dt), int(8 / dt))
    for steps in (2, 4, 8, 41, 98):
        shifted = np.roll(target, steps)
        assert 1e3 * delay_by_xcorr(target[sl], shifted[sl], dt) == pytest.approx(
            1e3 * steps * dt, abs=0.05)


@pytest.mark.parametrize("plant_name", PLANTS)
def test_uncompensated_delay(plant_name):
    """Bare plants: 9.77 ms + the lag's ≈ 9.5 ms; the benchmark's ≈ 24 ms of LABS.md."""
    r = run(plant_name, "none")
    expect = (19.3, 0.5) if plant_name == "delay+lag" else (23.4, 1.0)
    assert r.delay_ms == pytest.approx(expect[0], abs=expect[1])
    assert r.delay_ms == pytest.approx(1e3 * setup(plant_name)[1].delay_s, abs=1e-6)
    assert r.rms_pct > 30


@pytest.mark.parametrize("plant_name", PLANTS)
@pytest.mark.parametrize("comp_name", list(LIMITS))
def test_compensator_removes_most_of_the_delay(plant_name, comp_name):
    base, r = run(plant_name, "none"), run(plant_name, comp_name)
    delay_frac, rms_frac = LIMITS[comp_name]
    assert r.bounded
    assert abs(r.delay_ms) <= delay_frac * base.delay_ms
    assert r.rms_pct <= rms_frac * base.rms_pct
    _assert_no_growth(r)


@pytest.mark.parametrize("plant_name", PLANTS)
def test_smith_removes_the_lag_but_not_the_transport_delay(plant_name):
    """Exact-model theory: residual ≈ τ̂ + 1/(2π·25 Hz) (the delay-free loop's lag).

    τ̂ is the transport delay (delay+lag: 9.77 ms) or the benchmark's fast poles
    (4.33 ms: the rest of its group delay, ctrl_harness.benchmark_split_closed_form); it can never go below the transport delay.
    """
    _, model, _, transport = setup(plant_name)
    base, r = run(plant_name, "none"), run(plant_name, "smith")
    tau_hat = transport if transport > 0 else benchmark_split_closed_form()[2]
    assert r.bounded
    # measured 0.7 ms (delay+lag) and 0.2 ms (benchmark) short of the theory: a lag is not a
    # pure delay, and the cross-correlation reads the delay to a loop step; bound 1.5 ms
    assert r.delay_ms == pytest.approx(1e3 * (tau_hat + 1 / (2 * np.pi * 25.0)), abs=1.5)
    assert r.delay_ms >= 1e3 * transport - 0.5
    assert r.delay_ms <= base.delay_ms - 3.0
    assert r.rms_pct < 0.85 * base.rms_pct
    _assert_no_growth(r)


def _assert_no_growth(r):
    """The error over the last second is not larger than over seconds 2–7 (no slow divergence)."""
    n1 = int(round(1.0 / r.dt))
    e = r.measured - r.target
    late = np.sqrt(np.mean(e[-n1:] ** 2))
    early = np.sqrt(np.mean(e[int(2 / r.dt):-n1] ** 2))
    assert late <= 1.5 * early + 1e-9


def figures():
    """Rows (plant, compensator, residual delay ms, RMS error %) for every compensator."""
    rows = []
    for plant_name in PLANTS:
        for comp_name in COMPENSATORS:
            r = run(plant_name, comp_name)
            rows.append((plant_name, comp_name, r.delay_ms, r.rms_pct))
    return rows


@pytest.mark.slow
def test_table_of_residual_delay_and_error(capsys):
    """Print the table (plant, compensator, residual delay, RMS error) for the lead to copy."""
    rows = figures()
    lines = ["", "| plant | compensator | residual delay (ms) | RMS error (%) |",
             "|---|---|---:|---:|"]
    lines += [f"| {p} | {c} | {d:.3f} | {e:.3f} |" for p, c, d, e in rows]
    with capsys.disabled():
        print("\n".join(lines))
    for p, c, d, e in rows:
        assert np.isfinite(d) and np.isfinite(e)
    # the benchmark's nominal plant is the 24 ms actuator of LABS.md; every compensator helps
    bench = {c: (d, e) for p, c, d, e in rows if p == "benchmark"}
    assert all(bench[c][1] < bench["none"][1] for c in bench if c != "none")
