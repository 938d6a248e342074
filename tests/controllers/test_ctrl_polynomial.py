"""Polynomial extrapolation (Horiuchi et al. 1999): closed-form truths."""

import numpy as np
import pytest

from vlab.controllers.base import PlantModel
from vlab.controllers.polynomial import PolynomialExtrapolation, lagrange_weights
from vlab.errors import InputError


@pytest.mark.parametrize("x", [0.3, 1.0, 2.37, 9.5])
def test_weights_match_the_methods_formulas(x):
    s1, s2, s3 = 1.7, -0.4, 2.2
    w1 = lagrange_weights(1, x)
    assert w1 @ [s1, s2] == pytest.approx(s1 * (1 + x) - s2 * x, rel=1e-13)
    w2 = lagrange_weights(2, x)
    expect = s1 * (1 + x) * (2 + x) / 2 - s2 * x * (2 + x) + s3 * x * (1 + x) / 2
    assert w2 @ [s1, s2, s3] == pytest.approx(expect, rel=1e-13)


def test_order3_at_one_step_is_4_6_4_1():
    np.testing.assert_allclose(lagrange_weights(3, 1.0), [4, -6, 4, -1], atol=1e-13)


@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.parametrize("tau_steps", [1.0, 2.6, 17.25])
def test_extrapolation_of_degree_n_is_exact_for_a_polynomial_of_degree_n(order, tau_steps):
    dt = 1e-3
    tau = tau_steps * dt
    rng = np.random.default_rng(order)
    coef = rng.normal(size=order + 1)
    def p(t):
        return np.polyval(coef, t)
    comp = PolynomialExtrapolation(order=order, delay_s=tau)
    comp.reset(PlantModel(dt=dt))
    t = np.arange(50) * dt
    out = np.array([comp.step(tk, p(tk), 0.0) for tk in t])
    # from the (order+1)-th step on, the history is real and the prediction exact
    np.testing.assert_allclose(out[order:], p(t[order:] + tau), rtol=0, atol=1e-10)


def test_degree_n_is_not_exact_for_degree_n_plus_1():
    dt = 1e-3
    comp = PolynomialExtrapolation(order=1, delay_s=5 * dt)
    comp.reset(PlantModel(dt=dt))
    t = np.arange(10) * dt
    out = [comp.step(tk, tk ** 2, 0.0) for tk in t]
    assert abs(out[-1] - (t[-1] + 5 * dt) ** 2) > 1e-6


def test_delay_taken_from_the_plant_and_no_start_jump():
    comp = PolynomialExtrapolation(order=3)
    comp.reset(PlantModel(dt=0.001, delay_s=0.0042))
    assert comp.x == pytest.approx(4.2)
    assert comp.step(0.0, 0.25, 0.0) == pytest.approx(0.25)   # history primed with the first target


@pytest.mark.parametrize("kw", [dict(order=0), dict(order=4), dict(order=2.0), dict(delay_s=-1e-3),
                                dict(delay_s=float("nan"))])
def test_bad_parameters(kw):
    with pytest.raises(InputError):
        PolynomialExtrapolation(**kw)
