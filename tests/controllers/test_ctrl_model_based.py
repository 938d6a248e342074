"""Model-based feed-forward + LQG (Carrion & Spencer 2007; Phillips & Spencer 2013)."""

import control as ct
import numpy as np
import pytest

from ctrl_harness import DiscretePlant, benchmark_tf, run_loop, smooth_target
from vlab.controllers.base import PlantModel
from vlab.controllers.model_based import (ModelBased, channel_frequency_response, dc_group_delay,
                                          fit_all_pole)
from vlab.errors import InputError

DT = 1 / 4096
# an all-pole servo-hydraulic-like model: 1/((1 + s/60)(1 + 2·0.6 s/300 + s²/300²)), gain 0.98
POLY = np.polymul([1 / 60, 1], [1 / 300 ** 2, 1.2 / 300, 1]) / 0.98
G3 = ct.tf([1.0], list(POLY))


def test_dc_group_delay_closed_forms():
    assert dc_group_delay(ct.tf([1], [0.01, 1])) == pytest.approx(0.01)
    num, den = ct.pade(0.02, 3)
    assert dc_group_delay(ct.tf(num, den)) == pytest.approx(0.02, rel=1e-9)
    assert dc_group_delay(G3) == pytest.approx(1 / 60 + 1.2 / 300)


def test_frequency_response_adds_the_missing_delay():
    lag = ct.tf([1], [0.01, 1])
    w = np.array([2.0, 20.0])
    h = channel_frequency_response(PlantModel(dt=DT, tf=lag, delay_s=0.025), w)
    np.testing.assert_allclose(h, 1 / (1 + 0.01j * w) * np.exp(-0.015j * w))
    h0 = channel_frequency_response(PlantModel(dt=DT, delay_s=0.01), w)
    np.testing.assert_allclose(h0, np.exp(-0.01j * w))


def test_fit_recovers_an_all_pole_model():
    coef = fit_all_pole(PlantModel(dt=DT, tf=G3, delay_s=dc_group_delay(G3)), 3, 20.0)
    np.testing.assert_allclose(coef, POLY[::-1], rtol=1e-6)


def test_feedforward_alone_tracks_an_all_pole_plant():
    """The exact inverse of the plant from backward differences: error ≪ 0.1 %."""
    plant = DiscretePlant.from_tf(G3, DT)
    target = smooth_target(DT, 4.0)
    model = PlantModel(dt=DT, tf=G3, delay_s=dc_group_delay(G3))
    run = run_loop(ModelBased(feedback=False), plant, model, target, t0=1.0)
    assert run.rms_pct < 0.02
    assert abs(run.delay_ms) < 0.01


def test_lqg_design_is_stable_and_rejects_a_model_error():
    """Plant gain 10 % off the model: feedback (integral action) halves the error of feed-forward alone."""
    model = PlantModel(dt=DT, tf=G3, delay_s=dc_group_delay(G3))
    comp = ModelBased()
    comp.reset(model)
    assert np.all(np.abs(comp.closed_loop_poles) < 1)
    plant = DiscretePlant.from_tf(1.1 * G3, DT)
    target = smooth_target(DT, 4.0)
    ff = run_loop(ModelBased(feedback=False), plant, model, target, t0=1.0)
    fb = run_loop(ModelBased(), plant, model, target, t0=1.0)
    assert ff.rms_pct == pytest.approx(10.0, rel=0.05)
    assert fb.rms_pct < 0.5 * ff.rms_pct
    assert fb.bounded


def test_derivative_filter_variant_lags_by_about_n_over_omega():
    """The proper inverse P(s)·F(s): F = ω³/(s + ω)³ at 200 Hz lags ≈ 3/ω = 2.39 ms.

    Less half a step (0.12 ms): the Tustin filter's output is held over the step.
    """
    plant = DiscretePlant.from_tf(G3, DT)
    target = smooth_target(DT, 8.0)
    model = PlantModel(dt=DT, tf=G3, delay_s=dc_group_delay(G3))
    run = run_loop(ModelBased(feedback=False, deriv_filter_hz=200.0), plant, model, target)
    assert run.delay_ms == pytest.approx(3e3 / (2 * np.pi * 200) - 0.5e3 * DT, abs=0.1)


def test_benchmark_model_is_stable():
    g = benchmark_tf()
    coef = fit_all_pole(PlantModel(dt=DT, tf=g, delay_s=0.024), 3, 20.0)
    assert np.all(np.roots(coef[::-1]).real < 0)


@pytest.mark.parametrize("kw", [dict(ff_order=0), dict(ff_order=7), dict(fit_hz=0.0),
                                dict(q_error=-1.0), dict(sensor_noise=0.0),
                                dict(deriv_filter_hz=-5.0)])
def test_bad_parameters(kw):
    with pytest.raises(InputError):
        ModelBased(**kw)


def test_fit_band_above_nyquist_is_refused():
    with pytest.raises(InputError, match="Nyquist"):
        ModelBased(fit_hz=600.0).reset(PlantModel(dt=1e-3, tf=G3, delay_s=0.02))


def test_a_channel_without_dynamics_is_refused_with_its_cause():
    # a pure delay of 0 ms (a unit gain): nothing to invert, and the message says so
    with pytest.raises(InputError, match="static gain 1 .*no lag.*--compensator none"):
        ModelBased().reset(PlantModel(dt=1e-3, tf=ct.tf([1.0], [1.0]), delay_s=0.0))
