"""Integrators against closed forms, measured from the predict/commit time response."""



import numpy as np
import pytest
import scipy.linalg

from vlab.errors import InputError
from vlab.hybrid.integrators import (
    INTEGRATORS,
    CentralDifference,
    ChenRicles,
    ExactStateSpace,
    KRAlpha,
    RK4,
    make_integrator,
)
from vlab.hybrid.structure import rayleigh_damping, shear_building

W = 2 * np.pi  # SDOF of 1 Hz, 1 kg


def free_response(name, Om, n_steps, zeta=0.0, x0=1.0, v0=0.0, w=W, **opts):
    """Displacements x_0 … x_N of an SDOF in free vibration, ωΔt = Om, through predict/commit."""
    dt = Om / w
    it = make_integrator(name, [[1.0]], [[2 * zeta * w]], [[w * w]], dt, **opts)
    it.reset(x0=[x0], v0=[v0])
    x = np.empty(n_steps + 1)
    x[0] = it.x[0]
    for k in range(1, n_steps + 1):
        x[k] = it.predict()[0]
        it.commit([0.0])
        assert it.x[0] == x[k]  # the committed displacement is the predicted one
    return x, dt


def prony_roots(x, order):
    """Roots of the linear recurrence x_{k+order} = Σ c_j x_{k+j} fitted to a sequence."""
    rows = np.column_stack([x[order - 1 - j : len(x) - 1 - j] for j in range(order)])
    c = np.linalg.lstsq(rows, x[order:], rcond=None)[0]
    return np.roots(np.concatenate([[1.0], -c]))


# --- period elongation ----------------------------------------------------------------------

@pytest.mark.parametrize("Om", [0.05, 0.5, 1.0, 1.5, 1.9, 2.0])
def test_central_difference_free_vibration_closed_form(Om):
    # x_{n+1} − 2x_n + x_{n−1} = −(ωΔt)² x_n and x_1 = x_0 (1 − Ω²/2): the whole sequence is
    # x_n = x_0 cos(n ω̄Δt) with cos(ω̄Δt) = 1 − (ωΔt)²/2. At Ω = 2 (the limit) ω̄Δt = π.
    # Tolerance: accumulated round-off over 400 steps (1e-10 of the amplitude).
    x, _ = free_response("central-difference", Om, 400)
    th = np.arccos(1 - Om ** 2 / 2)
    np.testing.assert_allclose(x, np.cos(th * np.arange(x.size)), rtol=0, atol=1e-10)
    # The period shortens: T̄/T = Ω/θ < 1.
    assert Om / th < 1.0


@pytest.mark.parametrize("Om", [0.05, 0.5, 1.0, 2.0, 5.0, 10.0])
def test_cr_free_vibration_closed_form(Om):
    # CR has the poles of average-acceleration Newmark: tan(ω̄Δt/2) = ωΔt/2, no amplitude decay.
    # Its eigenvectors differ: with v_0 = 0, a_0 = −ω² x_0 the first step gives
    # x_1 = x_0 (1 − 4Ω²/(4+Ω²)), and the sequence is x_n = x_0 [cos nθ − (Ω/2) sin nθ]
    # (derived from the 2×2 amplification on (x, Δt v)): bounded, but the displacement
    # overshoots to √(1 + Ω²/4) x_0 at large ωΔt. Tolerance: round-off over 400 steps.
    x, _ = free_response("cr", Om, 400)
    th = 2 * np.arctan(Om / 2)
    n = np.arange(x.size)
    np.testing.assert_allclose(x, np.cos(n * th) - (Om / 2) * np.sin(n * th), rtol=0, atol=1e-10 * (1 + Om))
    # Period elongation measured from the sequence's own recurrence roots.
    r = prony_roots(x, 2)
    assert np.allclose(np.abs(r), 1.0, atol=1e-10)  # no numerical damping
    assert abs(np.angle(r[0])) == pytest.approx(th, rel=1e-9)


def test_period_errors_by_zero_crossings():
    # An independent reading of the period: linear interpolation of the zero crossings of
    # the free response over ≈ 30 cycles. Interpolating a sampled sinusoid at a crossing errs by
    # O(θ³) of a step, negligible over 30 cycles: tolerance 1e-3 on T̄/T.
    for name, Om, closed in [
        ("central-difference", 0.5, 0.5 / np.arccos(1 - 0.5 ** 2 / 2)),
        ("cr", 0.5, 0.5 / (2 * np.arctan(0.25))),
        ("exact", 0.5, 1.0),
    ]:
        x, dt = free_response(name, Om, 400)
        i = np.nonzero(np.sign(x[:-1]) != np.sign(x[1:]))[0]
        tc = (i + x[i] / (x[i] - x[i + 1])) * dt
        T_bar = 2 * (tc[-1] - tc[0]) / (tc.size - 1)
        assert T_bar / 1.0 == pytest.approx(closed, abs=1e-3), name  # T = 1 s


def test_exact_integrator_damped_free_vibration_closed_form():
    # x(t) = e^{−ζωt} [x0 cos ω_d t + (v0 + ζω x0)/ω_d sin ω_d t]: no period error, no
    # numerical damping, for any step (ωΔt = 3 here). Tolerance: round-off (1e-12).
    zeta, x0, v0 = 0.05, 0.01, -0.2
    x, dt = free_response("exact", 3.0, 200, zeta=zeta, x0=x0, v0=v0)
    t = np.arange(x.size) * dt
    wd = W * np.sqrt(1 - zeta ** 2)
    ref = np.exp(-zeta * W * t) * (x0 * np.cos(wd * t) + (v0 + zeta * W * x0) / wd * np.sin(wd * t))
    np.testing.assert_allclose(x, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("Om", [0.1, 0.5, 1.0, 2.0, 2.8])
def test_rk4_amplification_closed_form(Om):
    # On an undamped mode RK4 multiplies by T(iΩ) = 1 + iΩ − Ω²/2 − iΩ³/6 + Ω⁴/24:
    # |T|² = 1 − Ω⁶/72 + Ω⁸/576 (slight numerical damping up to Ω = 2√2) and ω̄Δt = arg T.
    # Measured from the recurrence roots of the free response. Round-off tolerance.
    x, _ = free_response("rk4", Om, 200)
    r = prony_roots(x, 2)
    T = 1 + 1j * Om - Om ** 2 / 2 - 1j * Om ** 3 / 6 + Om ** 4 / 24
    assert np.abs(r[0]) == pytest.approx(np.sqrt(1 - Om ** 6 / 72 + Om ** 8 / 576), rel=1e-9)
    assert abs(np.angle(r[0])) == pytest.approx(abs(np.angle(T)), rel=1e-8)


# --- forced MDOF: convergence against the exact solution -------------------------------------

def _three_storey():
    s = shear_building([1000.0, 900.0, 800.0], [2e6, 1.6e6, 1.2e6])
    return s.M, rayleigh_damping(s.M, s.K, 0.05), s.K


def _harmonic_exact(M, C, K, b, Om, t):
    """Closed form from rest of M ẍ + C ẋ + K x = b sin(Ωt): x(t), by the state space.

    z = z_p + e^{At}(−z_p(0)) with the steady state z_p(t) = Im[(iΩI − A)⁻¹ B e^{iΩt}].
    """
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    B = np.concatenate([np.zeros(n), np.linalg.solve(M, b)])
    Zc = np.linalg.solve(1j * Om * np.eye(2 * n) - A, B)
    zp = np.imag(np.outer(np.exp(1j * Om * t), Zc))
    Phi = scipy.linalg.expm(A * (t[1] - t[0]))
    zh = np.empty_like(zp)
    zh[0] = -np.imag(Zc)
    for k in range(1, t.size):
        zh[k] = Phi @ zh[k - 1]
    return (zp + zh)[:, :n]


def _forced_error(name, dt, T=2.0, **opts):
    M, C, K = _three_storey()
    b = np.array([1.0, -0.5, 2.0]) * 1e3  # N
    Om = 2 * np.pi * 3.0
    N = int(round(T / dt))
    t = np.arange(N + 1) * dt
    it = make_integrator(name, M, C, K, dt, **opts)
    X = np.zeros((N + 1, 3))
    for k in range(1, N + 1):
        X[k] = it.predict()
        it.commit(b * np.sin(Om * t[k]))
    ref = _harmonic_exact(M, C, K, b, Om, t)
    return np.max(np.abs(X - ref)) / np.max(np.abs(ref))


@pytest.mark.parametrize(
    "name, opts, order",
    [
        ("central-difference", {}, 2),
        ("cr", {}, 2),
        ("kr-alpha", {"rho_inf": 0.5}, 2),
        ("kr-alpha", {"rho_inf": 0.0}, 2),
        ("exact", {"hold": "linear"}, 2),
        # The load held over the step lags a smooth load by Δt/2: first order, as documented.
        ("exact", {}, 1),
        ("rk4", {}, 1),
    ],
)
def test_convergence_order_on_forced_mdof(name, opts, order):
    # 3-storey shear building, 5 % Rayleigh damping, harmonic load at 3 Hz from rest, 2 s;
    # peak error over the record against the closed form, at Δt = 4, 2, 1 ms (ω_max Δt ≤ 0.5).
    # The observed order log2(e(Δt)/e(Δt/2)) is within 0.1 of the theoretical one (measured:
    # 1.99–2.003 and 1.000–1.001), and the 1 ms error is below 1 % (measured ≤ 0.95 %).
    errs = [_forced_error(name, dt, **opts) for dt in (4e-3, 2e-3, 1e-3)]
    observed = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    np.testing.assert_allclose(observed, order, atol=0.1)
    assert errs[-1] < 1e-2


def test_exact_zero_order_hold_step_response_closed_form():
    # A step load F held from t = 0 (load0 = F, every commit F): the ZOH is exact, so the
    # samples equal x(t) = (F/k)[1 − e^{−ζωt}(cos ω_d t + ζ/√(1−ζ²) sin ω_d t)].
    # Tolerance: round-off (1e-12 of F/k).
    m, k, zeta, F = 2.0, 5e3, 0.03, 10.0
    w = np.sqrt(k / m)
    it = ExactStateSpace([[m]], [[2 * zeta * m * w]], [[k]], 2e-3)
    it.reset(load0=[F])
    N = 1500
    x = np.empty(N + 1)
    x[0] = 0.0
    for j in range(1, N + 1):
        x[j] = it.predict()[0]
        it.commit([F])
    t = np.arange(N + 1) * 2e-3
    wd = w * np.sqrt(1 - zeta ** 2)
    ref = F / k * (1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta ** 2) * np.sin(wd * t)))
    np.testing.assert_allclose(x, ref, rtol=0, atol=1e-12 * F / k)
    assert it.a[0] == pytest.approx((F - k * x[-1] - 2 * zeta * m * w * it.v[0]) / m, rel=1e-12)


# --- stability --------------------------------------------------------------------------------

def test_cr_bounded_at_large_step_mdof():
    # ω_max Δt = 10 on the 3-storey building: CR is unconditionally stable for linear systems.
    # From an initial displacement, the damped response must not grow: the energy at the end
    # of 2000 steps is below the initial one (physically it decays; the numerical response
    # may overshoot transiently by at most √(1 + (ωΔt)²/4) ≈ 5.1 in displacement).
    M, C, K = _three_storey()
    w_max = np.sqrt(np.max(scipy.linalg.eigvalsh(K, M)))
    it = ChenRicles(M, C, K, 10.0 / w_max)
    x0 = np.array([0.01, 0.02, 0.03])
    it.reset(x0=x0)
    peak = 0.0
    for _ in range(2000):
        peak = max(peak, float(np.max(np.abs(it.predict()))))
        it.commit(np.zeros(3))
    energy = lambda x, v: 0.5 * (x @ K @ x + v @ M @ v)
    assert energy(it.x, it.v) < energy(x0, np.zeros(3))
    assert peak < 5.2 * np.max(np.abs(x0))
    A, _ = it.transition()
    assert np.max(np.abs(np.linalg.eigvals(A))) <= 1.0 + 1e-12


def test_central_difference_rejected_beyond_its_limit():
    M, C, K = _three_storey()
    w_max = np.sqrt(np.max(scipy.linalg.eigvalsh(K, M)))
    make_integrator("central-difference", M, C, K, 1.99 / w_max)  # accepted
    with pytest.raises(InputError) as err:
        make_integrator("central-difference", M, C, K, 2.01 / w_max)
    msg = str(err.value)
    assert f"dt = {2.01 / w_max:.6g} s" in msg
    assert f"ω_max = {w_max:.6g} rad/s" in msg
    assert f"dt ≤ 2/ω_max = {2 / w_max:.6g} s" in msg
    with pytest.raises(InputError):  # the class itself checks too
        CentralDifference(M, C, K, 2.01 / w_max)


def test_rk4_rejected_beyond_its_limit():
    # RK4's stability boundary on the imaginary axis is ωΔt = 2√2.
    make_integrator("rk4", [[1.0]], [[0.0]], [[W * W]], 2.82 / W)
    with pytest.raises(InputError, match=r"rk4 is unstable.*2√2"):
        make_integrator("rk4", [[1.0]], [[0.0]], [[W * W]], 2.85 / W)


@pytest.mark.parametrize("rho", [0.0, 0.3, 0.5, 0.8, 1.0])
def test_kr_alpha_spectral_radius_at_high_frequency(rho):
    # ωΔt = 1e6: the spectral radius of KR-α tends to ρ∞. Read from the time response by the
    # roots of the order-3 recurrence of the displacement sequence (state x, v, a). The
    # finite-ωΔt offset is ≈ 8e-5 (it falls as (ωΔt)^(−2/3), three roots merging at −ρ∞);
    # tolerance 2e-3.
    x, _ = free_response("kr-alpha", 1e6, 60, w=1.0, rho_inf=rho)
    radius = np.max(np.abs(prony_roots(x, 3)))
    assert radius == pytest.approx(rho, abs=2e-3)


@pytest.mark.parametrize("rho", [0.0, 0.5, 1.0])
def test_kr_alpha_unconditionally_stable_and_dissipative(rho):
    # Spectral radius of the amplification matrix ≤ 1 over ωΔt from 1e-2 to 1e4, decreasing
    # from 1 at low frequency towards ρ∞ (exactly 1 everywhere for ρ∞ = 1).
    radii = []
    for Om in np.logspace(-2, 4, 25):
        A, _ = KRAlpha([[1.0]], [[0.0]], [[W * W]], Om / W, rho_inf=rho).transition()
        radii.append(np.max(np.abs(np.linalg.eigvals(A))))
    radii = np.array(radii)
    # 1e-7: the eigen-solver's error on three nearly merged roots (≈ 4e-9 measured at ρ∞ = 1).
    assert np.all(radii <= 1.0 + 1e-7)
    assert radii[0] == pytest.approx(1.0, abs=1e-5)
    if rho < 1:
        assert np.all(np.diff(radii) <= 1e-12) and radii[-1] < rho + 0.05


def test_kr_alpha_with_rho_one_is_cr():
    # ρ∞ = 1: α_f = α_m = γ = ½, β = ¼, α₃ = I/2, α₂ = α₁ = CR's α; with a consistent a₀ the
    # equilibrium at n+½ gives back CR's a_{n+1}. Same response to round-off.
    M, C, K = _three_storey()
    kr, cr = KRAlpha(M, C, K, 5e-3, rho_inf=1.0), ChenRicles(M, C, K, 5e-3)
    rng = np.random.default_rng(0)
    for _ in range(500):
        P = rng.normal(size=3) * 1e3
        np.testing.assert_allclose(kr.predict(), cr.predict(), rtol=1e-9, atol=1e-14)
        kr.commit(P)
        cr.commit(P)
    np.testing.assert_allclose(kr.v, cr.v, rtol=1e-9, atol=1e-12)


def test_kr_alpha_equations_of_methods_md():
    # One step against the equations of METHODS.md written out here: the predicted x, v from
    # α₁, α₂ and the weighted equilibrium M[(I − α₃)a₁ + α₃a₀] = P_{n+1−α_f} − C v_{n+1−α_f}
    # − K x_{n+1−α_f}. Round-off tolerance.
    M, C, K = _three_storey()
    dt, rho = 4e-3, 0.6
    af, am = rho / (1 + rho), (2 * rho - 1) / (1 + rho)
    g, b = 0.5 - am + af, 0.25 * (1 - am + af) ** 2
    D = M + g * dt * C + b * dt ** 2 * K
    a1 = np.linalg.solve(D, M)
    a2 = (0.5 + g) * a1
    a3 = np.linalg.solve(D, am * M + af * g * dt * C + af * b * dt ** 2 * K)
    it = KRAlpha(M, C, K, dt, rho_inf=rho)
    P0, P1 = np.array([5.0, -3.0, 8.0]), np.array([1.0, 2.0, -4.0])
    it.reset(x0=[1e-3, -2e-3, 3e-3], v0=[0.01, 0.0, -0.02], load0=P0)
    x0, v0, acc0 = it.x.copy(), it.v.copy(), it.a.copy()
    x1 = it.predict().copy()
    np.testing.assert_allclose(x1, x0 + dt * v0 + dt ** 2 * a2 @ acc0, rtol=1e-12)
    np.testing.assert_allclose(it.v_pred, v0 + dt * a1 @ acc0, rtol=1e-12)
    it.commit(P1)
    lhs = M @ ((np.eye(3) - a3) @ it.a + a3 @ acc0)
    rhs = (1 - af) * (P1 - C @ it.v - K @ it.x) + af * (P0 - C @ v0 - K @ x0)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-9 * np.max(np.abs(rhs)))


# --- the predict/commit protocol ---------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(INTEGRATORS))
def test_protocol(name):
    M, C, K = _three_storey()
    it = make_integrator(name, M, C, K, 1e-3)
    x_view, v_view, a_view = it.x, it.v, it.a
    it.reset(x0=[1e-3, 0, 0], v0=[0, 1e-2, 0], load0=[0, 0, 100.0])
    # a0 from equilibrium
    np.testing.assert_allclose(
        M @ it.a, np.array([0, 0, 100.0]) - C @ it.v - K @ it.x, rtol=1e-12, atol=1e-9)
    x_before = it.x.copy()
    p1 = it.predict().copy()
    p2 = it.predict().copy()
    np.testing.assert_array_equal(p1, p2)  # idempotent
    np.testing.assert_array_equal(it.x, x_before)  # predict does not touch the committed state
    it.commit([10.0, 0.0, 0.0])
    np.testing.assert_array_equal(it.x, p1)
    assert it.x is x_view and it.v is v_view and it.a is a_view  # the same views all along
    if name != "kr-alpha":  # equilibrium at t_{n+1} (KR-α's is at t_{n+1−α_f}: its own test)
        np.testing.assert_allclose(M @ it.a, [10.0, 0, 0] - C @ it.v - K @ it.x, rtol=1e-9, atol=1e-9)
    # commit without predict predicts first
    other = make_integrator(name, M, C, K, 1e-3)
    other.reset(x0=[1e-3, 0, 0], v0=[0, 1e-2, 0], load0=[0, 0, 100.0])
    other.commit([10.0, 0.0, 0.0])
    np.testing.assert_array_equal(other.x, it.x)
    if name != "central-difference":  # explicit velocity: v_pred is the committed velocity
        it.predict()
        vp = it.v_pred.copy()
        it.commit([0.0, 0.0, 0.0])
        np.testing.assert_array_equal(it.v, vp)
    else:  # estimate v_n + Δt a_n
        v, a = it.v.copy(), it.a.copy()
        it.predict()
        np.testing.assert_allclose(it.v_pred, v + 1e-3 * a, rtol=1e-12, atol=1e-15)



def test_registry_and_option_errors():
    assert set(INTEGRATORS) == {"central-difference", "cr", "kr-alpha", "exact", "rk4"}
    with pytest.raises(InputError, match="unknown integrator 'newmark': expected one of central-difference, cr, kr-alpha, exact, rk4"):
        make_integrator("newmark", [[1.0]], [[0.0]], [[1.0]], 0.01)
    with pytest.raises(InputError, match=r"takes no option 'rho'.*rho_inf"):
        make_integrator("kr-alpha", [[1.0]], [[0.0]], [[1.0]], 0.01, rho=0.5)
    with pytest.raises(InputError, match=r"takes no option 'rho_inf' \(options: none\)"):
        make_integrator("cr", [[1.0]], [[0.0]], [[1.0]], 0.01, rho_inf=0.5)
    with pytest.raises(InputError, match=r"rho_inf must be in \[0, 1\]"):
        make_integrator("kr-alpha", [[1.0]], [[0.0]], [[1.0]], 0.01, rho_inf=1.5)
    with pytest.raises(InputError, match="hold must be 'zero'"):
        make_integrator("exact", [[1.0]], [[0.0]], [[1.0]], 0.01, hold="first")
    with pytest.raises(InputError, match="dt must be a time step > 0 s"):
        make_integrator("cr", [[1.0]], [[0.0]], [[1.0]], 0.0)
    with pytest.raises(InputError, match="M is singular"):
        make_integrator("cr", np.diag([1.0, 0.0]), np.zeros((2, 2)), np.eye(2), 0.01)
    with pytest.raises(InputError, match=r"C \(N·s/m\): expected a square matrix of shape \(2, 2\)"):
        make_integrator("cr", np.eye(2), np.zeros((3, 3)), np.eye(2), 0.01)
    it = make_integrator("cr", np.eye(2), np.zeros((2, 2)), np.eye(2), 0.01)
    with pytest.raises(InputError, match=r"x0 must have 2 entries"):
        it.reset(x0=[1.0])
