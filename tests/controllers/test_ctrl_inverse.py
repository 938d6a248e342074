"""Inverse compensation (Chen & Ricles 2009) and its adaptive form (2010)."""

import numpy as np
import pytest

from ctrl_harness import DiscretePlant, run_loop, smooth_target
from vlab.controllers.base import PlantModel
from vlab.controllers.inverse import AdaptiveInverseCompensation, InverseCompensation
from vlab.errors import InputError

DT = 1 / 2048


def discrete_lag(alpha):
    """The plant Chen & Ricles assume: x_m(k) = x_c(k)/α + (1 − 1/α) x_m(k−1)."""
    return DiscretePlant([[1 - 1 / alpha]], [1 / alpha], [1.0])


@pytest.mark.parametrize("alpha", [1.0, 3.0, 7.3, 40.0])
def test_inverse_exactly_cancels_the_discrete_lag_it_assumes(alpha):
    target = smooth_target(DT, duration_s=3.0)
    run = run_loop(InverseCompensation(alpha=alpha), discrete_lag(alpha), PlantModel(dt=DT),
                   target)
    np.testing.assert_allclose(run.measured, target, rtol=0, atol=1e-15 + 1e-12 * np.max(np.abs(target)))


def test_alpha_from_plant_delay():
    comp = InverseCompensation()
    comp.reset(PlantModel(dt=DT, delay_s=12 * DT))
    assert comp.alpha == pytest.approx(12.0)
    run = run_loop(comp, discrete_lag(12.0), PlantModel(dt=DT, delay_s=12 * DT),
                   smooth_target(DT, duration_s=2.0))
    np.testing.assert_allclose(run.measured, run.target, atol=1e-12)


def test_inverse_is_linear_extrapolation_by_alpha_minus_one_steps():
    comp = InverseCompensation(alpha=5.0)
    comp.reset(PlantModel(dt=DT))
    comp.step(0.0, 1.0, 0.0)
    assert comp.step(DT, 1.5, 0.0) == pytest.approx(1.5 + 4 * 0.5)


def test_tracking_indicator_grows_when_measurement_lags():
    comp = AdaptiveInverseCompensation(alpha0=1.0, k_p=0.0, k_i=0.0)
    comp.reset(PlantModel(dt=DT))
    t = np.arange(4096) * DT
    xt = np.sin(2 * np.pi * 2 * t)
    lag = 10
    for k in range(len(t)):
        comp.step(t[k], xt[k], xt[k - 1 - lag] if k > lag else 0.0)
    # normalised TI integrates the residual delay: ≈ lag·dt over the 2 s (less start-up)
    assert comp.tracking_indicator == pytest.approx(lag * DT * 2.0, rel=0.1)
    assert comp.area_a - comp.area_b > 0


@pytest.mark.parametrize("alpha_true", [12.0, 40.0])
@pytest.mark.parametrize("start", [0.1, 2.0])
def test_adaptive_alpha_converges_to_the_plant_lag(alpha_true, start):
    """From α0 = 0.1·α (clipped to 1) or 2·α, α ends within 0.5 % of the plant's (12 s run).

    With the default gains (k_p = 3/s, k_i = 2/s²) the adaptation settles in
    about 5 s; the residual delay is measured over the last 6 s.
    """
    target = smooth_target(DT, duration_s=12.0)
    comp = AdaptiveInverseCompensation(alpha0=max(1.0, start * alpha_true))
    run = run_loop(comp, discrete_lag(alpha_true), PlantModel(dt=DT), target, t0=6.0)
    assert comp.alpha == pytest.approx(alpha_true, rel=0.005)
    assert abs(run.delay_ms) < 0.1
    assert run.rms_pct < 1.0


def test_adaptive_respects_its_bounds():
    comp = AdaptiveInverseCompensation(alpha0=5.0, max_delay_s=10 * DT)
    run = run_loop(comp, discrete_lag(40.0), PlantModel(dt=DT), smooth_target(DT, 4.0))
    assert comp.alpha == pytest.approx(10.0)
    assert run.bounded


def test_adaptive_does_nothing_at_rest():
    comp = AdaptiveInverseCompensation(alpha0=3.0)
    comp.reset(PlantModel(dt=DT))
    for k in range(1000):
        assert comp.step(k * DT, 0.0, 0.0) == 0.0
    assert comp.alpha == 3.0


@pytest.mark.parametrize("cls,kw", [(InverseCompensation, dict(alpha=0.5)),
                                    (AdaptiveInverseCompensation, dict(alpha0=0.2)),
                                    (AdaptiveInverseCompensation, dict(k_p=-1.0)),
                                    (AdaptiveInverseCompensation, dict(max_delay_s=0.0))])
def test_bad_parameters(cls, kw):
    with pytest.raises(InputError):
        cls(**kw)
