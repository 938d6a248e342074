"""Adaptive time series compensator (Chae, Kazemibidokhti & Ricles 2013)."""

import math

import control as ct
import numpy as np
import pytest

from ctrl_harness import DiscretePlant, plant_model, run_loop, smooth_target
from vlab.controllers.ats import AdaptiveTimeSeries, SosFilter
from vlab.controllers.base import PlantModel
from vlab.errors import InputError

DT = 1 / 2048   # the published loop rate


def test_identifies_the_plant_that_is_its_own_model():
    """Plant G = 1/(a2 s² + a1 s + a0): the inverse relation is exactly ATS's model.

    The zero-order hold plus end-of-step sampling advance the measurement by
    half a step, so the fitted a1 is a1 − a0·Δt/2 (0.25 ms here): tolerance 2 %.
    """
    a0, a1, a2 = 1.05, 0.030, 0.0004
    g = ct.tf([1.0], [a2, a1, a0])
    plant = DiscretePlant.from_tf(g, DT)
    target = smooth_target(DT, 8.0)
    comp = AdaptiveTimeSeries()                 # starts at the published 1, 0.020, 0.0002
    run = run_loop(comp, plant, plant_model(plant, DT, g, target), target)
    assert comp.a0 == pytest.approx(a0, rel=0.005)
    assert comp.a1 == pytest.approx(a1 - a0 * DT / 2, rel=0.02)
    assert comp.a2 == pytest.approx(a2, rel=0.05)
    assert abs(run.delay_ms) < 0.05
    assert run.rms_pct < 0.2


def test_pure_delay_gives_a1_equal_to_the_delay():
    k = 30
    plant = DiscretePlant([[0.0]], [1.0], [1.0], delay_samples=k)   # y(k) = u(k − 30)
    target = smooth_target(DT, 8.0)
    comp = AdaptiveTimeSeries()
    run = run_loop(comp, plant, PlantModel(dt=DT), target)
    assert comp.a0 == pytest.approx(1.0, abs=0.005)
    assert comp.a1 == pytest.approx(k * DT, rel=0.03)
    assert comp.a2 == pytest.approx(0.5 * (k * DT) ** 2, rel=0.3)
    assert abs(run.delay_ms) < 0.2


def test_bounds_and_rate_limits():
    """A 50 ms delay with a1 bounded to 30 ms: a1 climbs by at most 0.005 s per update and stops at 0.03 s."""
    plant = DiscretePlant([[0.0]], [1.0], [1.0], delay_samples=int(0.05 / DT))
    target = smooth_target(DT, 4.0)
    comp = AdaptiveTimeSeries(update_every=16, a1=0.0,
                              bounds=((0.9, 1.1), (0.0, 0.03), (0.0, 0.0032)))
    comp.reset(PlantModel(dt=DT))
    plant.reset()
    y, last, steps = 0.0, comp.a1, []
    for k, xt in enumerate(target):
        u = comp.step(k * DT, float(xt), y)
        y = plant.step(u)
        steps.append(abs(comp.a1 - last))
        last = comp.a1
        assert 0.9 <= comp.a0 <= 1.1 and 0.0 <= comp.a1 <= 0.03 and 0.0 <= comp.a2 <= 0.0032
    assert max(steps) <= 0.005 + 1e-15
    assert max(steps) > 0.004             # the rate limit was what held it back
    assert comp.a1 == pytest.approx(0.03)


def test_no_adaptation_below_the_threshold():
    target = smooth_target(DT, 2.0, amplitude=1e-4)    # peak below 0.01 in
    comp = AdaptiveTimeSeries()
    run_loop(comp, DiscretePlant([[0.0]], [1.0], [1.0], 20), PlantModel(dt=DT), target)
    assert comp.updates == 0
    assert (comp.a0, comp.a1, comp.a2) == (1.0, 0.020, 0.0002)


@pytest.mark.parametrize("order,fc", [(6, 20.0), (4, 10.0)])
def test_butterworth_gain(order, fc):
    """Unit gain at DC, −3 dB at the cutoff, −(order·20) dB/decade well above."""
    dt = 1 / 4096
    def gain(f):
        filt = SosFilter(order, fc, dt)
        t = np.arange(int(8 / dt)) * dt
        y = np.array([filt.step(v) for v in np.sin(2 * np.pi * f * t)])
        return np.max(np.abs(y[len(y) // 2:]))
    assert gain(0.5) == pytest.approx(1.0, abs=1e-3)
    assert gain(fc) == pytest.approx(1 / math.sqrt(2), abs=0.01)
    # well above: the bilinear-transformed Butterworth's closed form
    # 1/√(1 + (tan(πf·dt)/tan(πfc·dt))^(2·order)) (measured within 5e-5; the peak is read off a
    # sampled sine, hence 2e-4), and so −20·order dB per decade (2 %: the prewarping at 10 fc)
    def closed_form(f):
        return 1 / math.sqrt(1 + (math.tan(math.pi * f * dt) / math.tan(math.pi * fc * dt)) ** (2 * order))
    g4, g10 = gain(4 * fc), gain(10 * fc)
    assert g4 == pytest.approx(closed_form(4 * fc), rel=2e-4)
    assert g10 == pytest.approx(closed_form(10 * fc), rel=2e-4)
    assert 20 * math.log10(g10 / g4) / math.log10(2.5) == pytest.approx(-20 * order, rel=0.02)
    filt = SosFilter(order, fc, dt)
    filt.reset(2.5)
    assert filt.step(2.5) == pytest.approx(2.5)


@pytest.mark.parametrize("kw", [dict(channel="velocity"), dict(window_s=0.0), dict(update_every=0),
                                dict(bounds=((1, 0), (0, 1), (0, 1))), dict(rate_limits=(1, 1))])
def test_bad_parameters(kw):
    with pytest.raises(InputError):
        AdaptiveTimeSeries(**kw)


def test_force_channel_defaults():
    comp = AdaptiveTimeSeries(channel="force")
    assert (comp.filter_order, comp.filter_hz) == (4, 10.0)
    comp.reset(PlantModel(dt=DT))
