"""The whole-structure reference response against closed forms."""

import dataclasses


import numpy as np
import pytest

from vlab.errors import InputError
from vlab.hybrid.reference import simulate_linear
from vlab.hybrid.structure import LinearStructure, modal_analysis, rayleigh_damping, shear_building


def sdof(m, k, zeta):
    w = np.sqrt(k / m)
    return LinearStructure([[m]], [[2 * zeta * m * w]], [[k]])


def sdof_sine_from_rest(w, zeta, p0_over_m, Om, t):
    """ẍ + 2ζωẋ + ω²x = (p0/m) sin Ωt from rest (Chopra, Dynamics of Structures, §3.2)."""
    r = Om / w
    den = (1 - r ** 2) ** 2 + (2 * zeta * r) ** 2
    st = p0_over_m / w ** 2
    Cs, Dc = st * (1 - r ** 2) / den, st * (-2 * zeta * r) / den
    wd = w * np.sqrt(1 - zeta ** 2)
    A = -Dc
    B = (zeta * w * A - Om * Cs) / wd
    x = np.exp(-zeta * w * t) * (A * np.cos(wd * t) + B * np.sin(wd * t)) + Cs * np.sin(Om * t) + Dc * np.cos(Om * t)
    v = (np.exp(-zeta * w * t) * ((-zeta * w * A + wd * B) * np.cos(wd * t) + (-zeta * w * B - wd * A) * np.sin(wd * t))
         + Om * Cs * np.cos(Om * t) - Om * Dc * np.sin(Om * t))
    return x, v


@pytest.mark.parametrize("dt", [0.01, 0.005])
def test_harmonic_ground_motion_sdof(dt):
    # ü_g = A sin Ωt, so p/m = −A sin Ωt. The simulation is exact for the piecewise-linear
    # interpolation of the samples; linear interpolation scales the low-frequency content of a
    # sine by ≈ 1 + (ΩΔt)²/12 (plus harmonics near the sampling rate, filtered by the
    # structure). Tolerance: 1.5·(ΩΔt)²/12 of the peak response — the error must then also
    # fall as Δt² between the two parametrised steps (checked against the bound).
    m, k, zeta = 50.0, 5e4, 0.05
    w = np.sqrt(k / m)
    A, Om = 2.0, 2 * np.pi * 3.0
    t = np.arange(0, 8.0, dt)
    x, v, abs_acc = simulate_linear(sdof(m, k, zeta), A * np.sin(Om * t), dt)
    xr, vr = sdof_sine_from_rest(w, zeta, -A, Om, t)
    tol = 1.5 * (Om * dt) ** 2 / 12
    assert np.max(np.abs(x[:, 0] - xr)) <= tol * np.max(np.abs(xr))
    assert np.max(np.abs(v[:, 0] - vr)) <= tol * np.max(np.abs(vr))
    # Absolute acceleration = ẍ + ü_g = −(k x + c ẋ)/m.
    np.testing.assert_allclose(abs_acc[:, 0], -(k * x[:, 0] + 2 * zeta * m * w * v[:, 0]) / m, rtol=1e-12, atol=1e-12)
    # Steady-state amplitude of the absolute acceleration, transmissibility
    # √(1 + (2ζr)²)/√((1 − r²)² + (2ζr)²) · A, fitted (sin and cos at Ω, least squares) after
    # the transient has decayed (e^{−ζω·6 s} ≈ 1e-13).
    r = Om / w
    tr = np.sqrt((1 + (2 * zeta * r) ** 2) / ((1 - r ** 2) ** 2 + (2 * zeta * r) ** 2))
    late = t > 6.0
    basis = np.column_stack([np.sin(Om * t[late]), np.cos(Om * t[late])])
    amp = np.hypot(*np.linalg.lstsq(basis, abs_acc[late, 0], rcond=None)[0])
    assert amp == pytest.approx(tr * A, rel=tol)


def test_ramp_ground_motion_is_exact():
    # ü_g = r t is linear, so the first-order hold is exact and so is the result (round-off):
    # x = x_p + e^{−ζωt}(a cos ω_d t + b sin ω_d t), x_p = −(r/ω²)(t − 2ζ/ω), at rest at t = 0.
    m, k, zeta, rate = 2.0, 800.0, 0.1, 3.0  # rate m/s³
    w = np.sqrt(k / m)
    wd = w * np.sqrt(1 - zeta ** 2)
    dt = 0.02
    t = np.arange(0, 5.0, dt)
    x, v, abs_acc = simulate_linear(sdof(m, k, zeta), rate * t, dt)
    a = -(2 * zeta * rate / w ** 3)
    b = (rate / w ** 2 + zeta * w * a) / wd
    xr = -(rate / w ** 2) * (t - 2 * zeta / w) + np.exp(-zeta * w * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))
    np.testing.assert_allclose(x[:, 0], xr, rtol=0, atol=1e-12 * np.max(np.abs(xr)))
    # The particular solution has ẍ_p = 0, so the absolute acceleration ẍ + ü_g tends to r t
    # once the transient has decayed.
    # At t > 4.5 s the transient acceleration is below ω² |b| e^{−ζω·4.5} ≈ 2e-5 m/s².
    late = t > 4.5
    np.testing.assert_allclose(abs_acc[late, 0], rate * t[late], rtol=0, atol=1e-4)


def modal_ramp_response(s, rate, t):
    """x(t) of a classically damped structure from rest under ü_g = r t, by modal superposition.

    Mode j: q̈ + 2ζ_jω_j q̇ + ω_j² q = −Γ_j r t with Γ = Φᵀ M ι, whose closed form is
    q = −(Γ_j r/ω²)(t − 2ζ/ω) + e^{−ζωt}(a cos ω_d t + b sin ω_d t), at rest at t = 0.
    """
    f, phi = modal_analysis(s.M, s.K)
    gam = phi.T @ s.M @ s.iota
    x = np.zeros((t.size, s.n_dof))
    for j in range(s.n_dof):
        w = 2 * np.pi * f[j]
        zeta = phi[:, j] @ s.C @ phi[:, j] / (2 * w)
        wd = w * np.sqrt(1 - zeta ** 2)
        r = gam[j] * rate
        a = -(2 * zeta * r / w ** 3)
        b = (r / w ** 2 + zeta * w * a) / wd
        q = -(r / w ** 2) * (t - 2 * zeta / w) + np.exp(-zeta * w * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))
        x += np.outer(q, phi[:, j])
    return x


def test_mdof_matches_modal_closed_form():
    # A 3-storey building with classical (Rayleigh) damping under a ramp ü_g = r t: each mode
    # responds as an SDOF, exactly (a ramp is reproduced exactly by the FOH). Round-off.
    s = shear_building([1000.0, 900.0, 800.0], [2e6, 1.6e6, 1.2e6])
    s = dataclasses.replace(s, C=rayleigh_damping(s.M, s.K, 0.05))
    dt, rate = 0.002, 1.5
    t = np.arange(0, 1.0, dt)
    x, v, _ = simulate_linear(s, rate * t, dt)
    xr = modal_ramp_response(s, rate, t)
    np.testing.assert_allclose(x, xr, rtol=0, atol=1e-11 * np.max(np.abs(xr)))


def test_extra_load_equivalent_to_ground_motion():
    # −M ι ü_g as an extra load gives the same relative motion; the absolute acceleration then
    # lacks the ι ü_g term (there is no ground motion). Linearity, to round-off.
    s = shear_building([10.0, 8.0], [4e4, 3e4], [20.0, 15.0])
    rng = np.random.default_rng(3)
    ug = rng.normal(size=500)
    x1, v1, a1 = simulate_linear(s, ug, 0.002)
    x2, v2, a2 = simulate_linear(s, np.zeros(500), 0.002, extra_load=-np.outer(ug, s.M @ s.iota))
    np.testing.assert_allclose(x2, x1, rtol=0, atol=1e-12 * np.max(np.abs(x1)))
    np.testing.assert_allclose(v2, v1, rtol=0, atol=1e-12 * np.max(np.abs(v1)))
    np.testing.assert_allclose(a2 + np.outer(ug, s.iota), a1, rtol=0, atol=1e-9 * np.max(np.abs(a1)))


def test_long_record_stays_exact():
    # The blocked recursion must not drift: a 20 000-step ramp on a 10-DOF building matches
    # the modal closed form over the whole record (round-off, 1e-9 of the peak). Its speed is
    # timed in benchmarks/components.py, not here (no wall-clock bound in the tests).
    rng = np.random.default_rng(1)
    s = shear_building(rng.uniform(1e3, 2e3, 10), rng.uniform(1e6, 3e6, 10))
    s = dataclasses.replace(s, C=rayleigh_damping(s.M, s.K, 0.05))
    dt, N = 1e-3, 20000
    ug = rng.normal(size=N)
    x, v, a = simulate_linear(s, ug, dt)
    assert x.shape == v.shape == a.shape == (N, 10)
    t = np.arange(N) * dt
    rate = 0.5
    x, v, _ = simulate_linear(s, rate * t, dt)
    xr = modal_ramp_response(s, rate, t)
    np.testing.assert_allclose(x, xr, rtol=0, atol=1e-9 * np.max(np.abs(xr)))


def test_bad_inputs():
    s = shear_building([1.0, 1.0], [10.0, 10.0])
    with pytest.raises(InputError, match="ground_acc must be a non-empty 1-D array"):
        simulate_linear(s, np.zeros((3, 2)), 0.01)
    with pytest.raises(InputError, match="NaN"):
        simulate_linear(s, [0.0, np.nan], 0.01)
    with pytest.raises(InputError, match=r"extra_load must have shape \(3, 2\)"):
        simulate_linear(s, np.zeros(3), 0.01, extra_load=np.zeros((3, 3)))
    with pytest.raises(InputError, match="dt must be a sample interval > 0 s"):
        simulate_linear(s, np.zeros(3), -1.0)
    with pytest.raises(InputError, match="structure must be a LinearStructure"):
        simulate_linear(np.eye(2), np.zeros(3), 0.01)
