"""MIMO model-based actuator control (Phillips & Spencer 2013) on a coupled 3-actuator plant."""

import control as ct
import numpy as np
import pytest

from vlab.controllers.mimo_model_based import (DiagonalModelBased, MatrixAllPoleModel,
                                               MimoModelBased, fit_matrix_all_pole)
from vlab.errors import InputError

DT = 1 / 1024
# per channel 1/((1 + s/60)(1 + 1.2 s/300 + s²/300²)); coupled through the "specimen" in C0
# and C1 (a stiffness and a damping matrix seen by the servo-loops)
POLY = np.polymul([1 / 60, 1], [1 / 300 ** 2, 1.2 / 300, 1])[::-1]     # c0 … c3
COUPLING0 = np.array([[0.10, -0.08, 0.02], [-0.08, 0.12, -0.06], [0.02, -0.06, 0.05]])
COUPLING1 = 2e-3 * np.array([[1.0, -0.6, 0.1], [-0.6, 1.0, -0.5], [0.1, -0.5, 0.8]])


def true_coefficients(gain_error=1.0):
    c = np.array([POLY[k] * np.eye(3) for k in range(4)])
    c[0] = c[0] + COUPLING0
    c[1] = c[1] + COUPLING1
    c[0] *= gain_error
    return c


def sampled_plant(coef):
    """ZOH plant with the loop's indexing: y[k] is measured at the end of the step of u[k]."""
    a, b, c = MatrixAllPoleModel(coef).state_space()
    d = ct.c2d(ct.ss(a, b, c, np.zeros((3, 3))), DT)
    return np.asarray(d.A), np.asarray(d.B), np.asarray(d.C)


def sampled_frf(coef, f):
    ad, bd, cd = sampled_plant(coef)
    out = np.empty((f.size, 3, 3), complex)
    for i, fi in enumerate(f):
        z = np.exp(2j * np.pi * fi * DT)
        out[i] = cd @ (z * np.linalg.solve(z * np.eye(ad.shape[0]) - ad, bd))
    return out


def target(n):
    t = np.arange(n) * DT
    env = np.minimum(1.0, t / 0.5) ** 3
    r = np.column_stack([0.010 * np.sin(2 * np.pi * 1.1 * t) + 0.004 * np.sin(2 * np.pi * 3.7 * t),
                         0.014 * np.sin(2 * np.pi * 0.9 * t + 0.5) + 0.003 * np.sin(2 * np.pi * 4.9 * t),
                         0.018 * np.sin(2 * np.pi * 0.8 * t + 1.0)])
    return r * env[:, None]


def run(ctrl, coef, seconds=6.0):
    ad, bd, cd = sampled_plant(coef)
    n = int(seconds / DT)
    r = target(n)
    x = np.zeros(ad.shape[0])
    y = np.zeros(3)
    u = np.zeros(3)
    ys = np.zeros((n, 3))
    for k in range(n):
        ctrl.step(k * DT, r[k], y, u)
        x = ad @ x + bd @ u
        y = cd @ x
        ys[k] = y
    sel = slice(int(1.0 / DT), None)
    err = 100 * np.sqrt(np.mean((ys[sel] - r[sel]) ** 2, axis=0)) / np.sqrt(np.mean(r[sel] ** 2, axis=0))
    return err


F = np.linspace(0.25, 60.0, 240)


def test_fit_recovers_a_coupled_matrix_all_pole_model():
    coef = true_coefficients()
    h = MatrixAllPoleModel(coef).frequency_response(F)
    model = fit_matrix_all_pole(F, h, 3, 0.25, 40.0)
    np.testing.assert_allclose(model.coefficients, coef, rtol=1e-6, atol=1e-9)
    assert np.all(model.poles().real < 0)
    np.testing.assert_allclose(model.static_gain, np.linalg.inv(coef[0]), rtol=1e-9)


def test_diagonal_fit_has_no_coupling_terms():
    h = MatrixAllPoleModel(true_coefficients()).frequency_response(F)
    model = fit_matrix_all_pole(F, h, 3, 0.25, 40.0, coupled=False)
    off = model.coefficients - np.array([np.diag(np.diag(c)) for c in model.coefficients])
    assert np.all(off == 0.0)


def test_feedforward_inverts_the_coupled_plant_and_the_diagonal_design_pays_for_the_coupling():
    coef = true_coefficients()
    h = sampled_frf(coef, F)
    mimo = MimoModelBased(feedback=False, fit_hz=30.0)
    mimo.design(F, h, DT)
    diag = DiagonalModelBased(feedback=False, fit_hz=30.0)
    diag.design(F, h, DT)
    e_mimo = run(mimo, coef)
    e_diag = run(diag, coef)
    assert np.all(e_mimo < 0.5)            # % RMS: the exact inverse of the coupled model
    assert np.all(e_diag > 3.0)            # the coupling left as a disturbance
    assert mimo.fit_error_pct < 1.0 < diag.fit_error_pct


def test_lqg_feedback_is_stable_and_removes_a_model_error():
    coef = true_coefficients()
    h = sampled_frf(coef, F)
    plant = true_coefficients(gain_error=1.15)      # the specimen stiffened by 15 %
    ff = MimoModelBased(feedback=False, fit_hz=30.0)
    ff.design(F, h, DT)
    fb = MimoModelBased(feedback=True, fit_hz=30.0)
    fb.design(F, h, DT)
    assert np.max(np.abs(fb.closed_loop_poles)) < 1.0
    e_ff, e_fb = run(ff, plant), run(fb, plant)
    assert np.all(e_fb < 0.5 * e_ff)
    # feedback on the diagonal design cuts its coupling error too, but less than MIMO
    dg = DiagonalModelBased(feedback=True, fit_hz=30.0)
    dg.design(F, h, DT)
    assert np.all(run(dg, plant) > e_fb)


def test_design_refuses_bad_settings():
    h = sampled_frf(true_coefficients(), F)
    with pytest.raises(InputError, match="Nyquist"):
        MimoModelBased(fit_hz=600.0).design(F, h, DT)
    with pytest.raises(InputError, match="ff_order"):
        MimoModelBased(ff_order=0)
    with pytest.raises(InputError, match="frequencies"):
        fit_matrix_all_pole(F, h, 3, 10.0, 10.5)
    with pytest.raises(InputError, match="design"):
        MimoModelBased().reset()


def test_an_order_too_high_falls_back_to_a_stable_lower_one():
    # a first-order plant per channel: a 5-pole fit is ill-posed; the fit must come back stable
    coef = np.array([np.eye(3) + COUPLING0, 0.01 * np.eye(3)])
    h = MatrixAllPoleModel(coef).frequency_response(F)
    model = fit_matrix_all_pole(F, h + 1e-4 * np.random.default_rng(0).standard_normal(h.shape), 5,
                                0.25, 40.0)
    assert np.all(model.poles().real < 0)
    assert model.order < 5                                  # it fell back
    # and the order it fell back to is the plant's: (C0 + C1 s)⁻¹ has the poles −C1⁻¹C0 =
    # −100·eig(I + COUPLING0) rad/s (closed form); 1e-4: the added noise's level (measured 2e-5)
    want = np.sort(-100 * np.linalg.eigvalsh(np.eye(3) + COUPLING0))
    got = model.poles()
    assert np.max(np.abs(got.imag)) < 1e-6
    np.testing.assert_allclose(np.sort(got.real), want, rtol=1e-4)
