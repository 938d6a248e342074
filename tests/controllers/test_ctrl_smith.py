"""Smith predictor in outer-loop form."""

import math

import control as ct
import numpy as np
import pytest

from ctrl_harness import (DiscretePlant, benchmark_split_closed_form, benchmark_tf, run_loop,
                          smooth_target)
from vlab.controllers.base import PlantModel
from vlab.controllers.smith import SmithPredictor, split_delay
from vlab.errors import InputError

DT = 1 / 2048
T_LAG = 0.010
LAG = ct.tf([1.0], [T_LAG, 1.0])


def test_exact_model_output_is_the_delay_free_loop_delayed():
    """With G0 e^{−sτ} exact, the measurement is the delay-free closed loop shifted by τ, to round-off.

    This is the defining property of the Smith predictor: the delay leaves the
    characteristic equation (the commands are identical with and without it).
    """
    d = 25
    target = smooth_target(DT, 3.0)
    free = run_loop(SmithPredictor(delay_s=0.0), DiscretePlant.from_tf(LAG, DT, 0),
                    PlantModel(dt=DT, tf=LAG, delay_s=T_LAG), target)
    late = run_loop(SmithPredictor(delay_s=d * DT), DiscretePlant.from_tf(LAG, DT, d),
                    PlantModel(dt=DT, tf=LAG, delay_s=T_LAG + d * DT), target)
    np.testing.assert_allclose(late.command, free.command, rtol=0, atol=1e-14)
    np.testing.assert_allclose(late.measured[d:], free.measured[:-d], rtol=0, atol=1e-14)


def test_delay_free_loop_is_the_designed_first_order_lag():
    """Pole cancellation: target → y0 is y0(k) = p y0(k−1) + (1 − p) x_t(k), p = e^{−2π f Δt}."""
    f_bw = 25.0
    target = smooth_target(DT, 2.0)
    run = run_loop(SmithPredictor(bandwidth_hz=f_bw, delay_s=0.0), DiscretePlant.from_tf(LAG, DT),
                   PlantModel(dt=DT, tf=LAG, delay_s=T_LAG), target)
    p = math.exp(-2 * math.pi * f_bw * DT)
    y = np.zeros_like(target)
    prev = 0.0
    for k, xt in enumerate(target):
        prev = p * prev + (1 - p) * xt
        y[k] = prev
    np.testing.assert_allclose(run.measured, y, rtol=0, atol=1e-12)


def test_split_of_the_benchmark_plant():
    """Dominant real pole 48.21 rad/s is G0; the 47 Hz and 67 Hz pairs become τ̂ = 4.33 ms."""
    g = benchmark_tf()
    gain, lag, tau = split_delay(PlantModel(dt=1 / 4096, tf=g, delay_s=0.023))
    # the truth: G(0), the slow pole and the rest of the group delay, read off the frequency
    # response without vlab (ctrl_harness); equal to round-off (the same quantities, other
    # arithmetic). The delay given (23 ms) is below the plant's group delay, so adds nothing.
    k0, t0, tau0 = benchmark_split_closed_form()
    assert (gain, lag, tau) == pytest.approx((k0, t0, tau0), rel=1e-6)
    # and the docstring's figures, to their printed digits
    assert (gain, 1 / lag, 1e3 * tau) == pytest.approx((1.0075, 48.21, 4.33), abs=0.005)


def test_split_adds_the_delay_missing_from_tf_and_handles_no_tf():
    gain, lag, tau = split_delay(PlantModel(dt=DT, tf=LAG, delay_s=0.025))
    assert (gain, lag, tau) == pytest.approx((1.0, T_LAG, 0.015))
    assert split_delay(PlantModel(dt=DT, delay_s=0.02)) == pytest.approx((1.0, 0.01, 0.01))
    assert split_delay(PlantModel(dt=DT, delay_s=0.02), lag_s=0.005) == pytest.approx((1.0, 0.005, 0.015))


def test_integral_action_removes_a_static_gain_error():
    plant = DiscretePlant.from_tf(0.8 * LAG, DT, 10)
    target = np.full(4096, 1e-3)
    target[:200] = np.linspace(0, 1e-3, 200)
    run = run_loop(SmithPredictor(), plant, PlantModel(dt=DT, tf=LAG, delay_s=T_LAG + 10 * DT),
                   target)
    assert run.measured[-1] == pytest.approx(1e-3, rel=1e-4)


@pytest.mark.parametrize("kw", [dict(bandwidth_hz=0.0), dict(kp=1.0), dict(kp=-1.0, ki=1.0),
                                dict(delay_s=-0.01), dict(split_hz=0.0)])
def test_bad_parameters(kw):
    with pytest.raises(InputError):
        SmithPredictor(**kw)


def test_explicit_gains():
    comp = SmithPredictor(kp=2.0, ki=50.0)
    comp.reset(PlantModel(dt=DT, tf=LAG, delay_s=0.02))
    assert (comp.kp, comp.ki) == (2.0, 50.0)
