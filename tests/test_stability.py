"""Tests of vlab.stability: closed forms, the general interface search and time-domain checks."""

import warnings

import numpy as np
import pytest

from vlab.errors import InputError
from vlab.stability import (
    critical_delay_interface,
    critical_delay_sdof,
    growth_rate,
    impedance,
    loop_gain,
    modal_damping_matrix,
    monte_carlo,
    normal,
    simulate_delayed_interface,
)

# --- vRTHS benchmark, Case 1 (LABS.md) ------------------------------------
K_REF = np.array([[26054883.88, -23133938.88, 5937035.46],
                  [-23133938.88, 32560774.19, -14419970.78],
                  [5937035.46, -14419970.78, 9267275.51]])      # N/m
M_REF = 1000.0 * np.eye(3)                                      # kg
ME, KE, ZE = 29.13, 1190e3, 0.0097                              # kg, N/m, –
CE = 2 * ZE * np.sqrt(KE * ME)                                  # N·s/m


def case1_partition():
    C = modal_damping_matrix(M_REF, K_REF, 0.05)
    MN, CN, KN = M_REF.copy(), C.copy(), K_REF.copy()
    MN[0, 0] -= ME
    CN[0, 0] -= CE
    KN[0, 0] -= KE
    return MN, CN, KN


# --- an independent SDOF delay-equation integrator ------------------------
def rk4_dde_sdof(m, c, kn, ke, tau, x0, t_end, n_per_delay=8):
    """RK4 for m x'' + c x' + kn x + ke x(t−τ) = 0, history buffer, linear interpolation.

    Rest at x0 before t = 0. The step divides τ so stage times fall on the grid
    or midway between two stored samples.
    """
    h = tau / n_per_delay
    nt = int(np.ceil(t_end / h)) + 1
    x = np.empty(nt)
    v = np.empty(nt)
    x[0], v[0] = x0, 0.0

    def xd(j_half):                       # delayed displacement at grid index j_half/2
        j2 = j_half - 2 * n_per_delay
        if j2 <= 0:
            return x0
        j, odd = divmod(j2, 2)
        return x[j] if not odd else 0.5 * (x[j] + x[j + 1])

    def f(xx, vv, xdel):
        return vv, -(c * vv + kn * xx + ke * xdel) / m

    for i in range(nt - 1):
        d0, d1, d2 = xd(2 * i), xd(2 * i + 1), xd(2 * i + 2)
        k1x, k1v = f(x[i], v[i], d0)
        k2x, k2v = f(x[i] + 0.5 * h * k1x, v[i] + 0.5 * h * k1v, d1)
        k3x, k3v = f(x[i] + 0.5 * h * k2x, v[i] + 0.5 * h * k2v, d1)
        k4x, k4v = f(x[i] + h * k3x, v[i] + h * k3v, d2)
        x[i + 1] = x[i] + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v[i + 1] = v[i] + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return np.arange(nt) * h, x


SDOF = dict(m=100.0, c=200.0, k_num=1.0e5, k_exp=4.0e4)   # kg, N·s/m, N/m, N/m


def test_sdof_closed_form_values():
    tau, w = critical_delay_sdof(**SDOF)
    m, c, kn, ke = SDOF.values()
    # w solves the quartic, tau the arccos form of METHODS.md.
    assert m ** 2 * w ** 4 + (c ** 2 - 2 * m * kn) * w ** 2 + kn ** 2 - ke ** 2 == \
        pytest.approx(0, abs=1e-6 * kn ** 2)
    assert tau == pytest.approx(np.arccos((m * w ** 2 - kn) / ke) / w, rel=1e-12)
    # Horiuchi's small-delay view: the delay is a negative damping ke·τ, τ_cr ≈ c/ke.
    assert tau == pytest.approx(c / ke, rel=0.02)
    # No crossing when |k_E| < k_N and the quartic has no positive root.
    assert critical_delay_sdof(1.0, 1.0, 1.0, 0.5) == (np.inf, pytest.approx(np.nan,
                                                                            nan_ok=True))
    assert critical_delay_sdof(1.0, 0.1, 1.0, 0.0)[0] == np.inf
    # Unstable without delay.
    with pytest.warns(RuntimeWarning):
        assert critical_delay_sdof(1.0, 0.1, 1.0, -2.0)[0] == 0.0
    with pytest.raises(InputError):
        critical_delay_sdof(0.0, 1.0, 1.0, 1.0)


@pytest.mark.parametrize("factor, grows", [(0.8, False), (1.2, True)])
def test_sdof_closed_form_against_rk4_delay_equation(factor, grows):
    tau_cr, w_cr = critical_delay_sdof(**SDOF)
    m, c, kn, ke = SDOF.values()
    t, x = rk4_dde_sdof(m, c, kn, ke, factor * tau_cr, 1e-3, 12.0)
    sigma = growth_rate(t, x)
    assert (sigma > 0) == grows
    assert abs(sigma) > 0.05                  # clearly, not marginally (1/s)
    # The method-of-steps simulator agrees on the rate.
    t2, x2 = simulate_delayed_interface([[m]], [[c]], [[kn]], 0, 0.0, 0.0, ke,
                                        factor * tau_cr, 12.0, x0=[1e-3])
    assert growth_rate(t2, x2) == pytest.approx(sigma, rel=0.05, abs=0.01)


def test_sdof_rk4_marginal_at_critical_delay():
    tau_cr, w_cr = critical_delay_sdof(**SDOF)
    m, c, kn, ke = SDOF.values()
    t, x = rk4_dde_sdof(m, c, kn, ke, tau_cr, 1e-3, 12.0)
    assert abs(growth_rate(t, x)) < 0.01
    # …and it oscillates at the crossing frequency.
    tail = x[t > 6.0]
    zc = np.nonzero(np.diff(np.sign(tail)))[0]
    period = 2 * np.mean(np.diff(zc)) * (t[1] - t[0])
    assert 2 * np.pi / period == pytest.approx(w_cr, rel=0.01)


@pytest.mark.parametrize("m, c, kn, ke", [
    (100.0, 200.0, 1e5, 4e4),
    (1.0, 0.3, 1.0, 1.5),        # k_E > k_N
    (2.0, 0.05, 3.0, -2.5),      # negative delayed stiffness
    (10.0, 50.0, 1e4, 9e3),
])
def test_interface_form_equals_sdof_for_one_dof(m, c, kn, ke):
    tau_s, w_s = critical_delay_sdof(m, c, kn, ke)
    for z in (ke, (0.0, 0.0, ke), impedance(k=ke), lambda s: ke + 0 * s,
              lambda s: complex(ke)):
        tau_i, f_i = critical_delay_interface([[m]], [[c]], [[kn]], 0, z)
        assert tau_i == pytest.approx(tau_s, rel=1e-9)
        assert 2 * np.pi * f_i == pytest.approx(w_s, rel=1e-9)
    # The multi-interface path with one DOF gives the same.
    tau_m, f_m = critical_delay_interface([[m]], [[c]], [[kn]], [0], [ke])
    assert tau_m == pytest.approx(tau_s, rel=1e-9)


def test_interface_no_crossing_is_inf():
    assert critical_delay_interface([[1.0]], [[1.0]], [[1.0]], 0, 0.5) == \
        (np.inf, pytest.approx(np.nan, nan_ok=True))


def test_vrths_case1_critical_delay():
    MN, CN, KN = case1_partition()
    tau, f_cr, crossings = critical_delay_interface(MN, CN, KN, 0, (ME, CE, KE),
                                                    return_all=True)
    # LABS.md: ≈ 14.6 ms. Measured 14.64 ms at 3.587 Hz (the first mode, 3.61 Hz).
    assert tau == pytest.approx(0.0146, abs=1e-3)
    assert tau == pytest.approx(0.014640, abs=2e-5)
    assert f_cr == pytest.approx(3.587, abs=0.005)
    assert crossings[0] == (tau, f_cr) and len(crossings) >= 2
    # At the crossing: |zH| = 1 and 1 + zH e^{−jωτ} = 0.
    L = loop_gain(MN, CN, KN, 0, (ME, CE, KE), [f_cr])[0]
    assert abs(L) == pytest.approx(1.0, abs=1e-9)
    assert abs(1 + L * np.exp(-2j * np.pi * f_cr * tau)) < 1e-8
    # A callable impedance goes through the argument-principle check; same answer.
    tau2, f2 = critical_delay_interface(MN, CN, KN, 0, lambda s: ME * s ** 2 + CE * s + KE)
    assert tau2 == pytest.approx(tau, rel=1e-10) and f2 == pytest.approx(f_cr, rel=1e-10)
    # Ignoring the specimen's inertia and damping moves it only slightly (14.38 ms).
    tau_k, _ = critical_delay_interface(MN, CN, KN, 0, KE)
    assert tau_k == pytest.approx(0.01438, abs=5e-5)


@pytest.mark.parametrize("factor, grows", [(0.8, False), (1.2, True)])
def test_vrths_case1_time_domain(factor, grows):
    MN, CN, KN = case1_partition()
    tau, _ = critical_delay_interface(MN, CN, KN, 0, (ME, CE, KE))
    t, x = simulate_delayed_interface(MN, CN, KN, 0, ME, CE, KE, factor * tau, 10.0)
    sigma = growth_rate(t, x)
    assert (sigma > 0) == grows
    assert abs(sigma) > 0.1


@pytest.mark.slow
def test_vrths_case1_time_domain_near_critical():
    MN, CN, KN = case1_partition()
    tau, _ = critical_delay_interface(MN, CN, KN, 0, (ME, CE, KE))
    rates = []
    for factor in (0.98, 1.02):
        t, x = simulate_delayed_interface(MN, CN, KN, 0, ME, CE, KE, factor * tau, 20.0)
        rates.append(growth_rate(t, x))
    assert rates[0] < 0 < rates[1]


def test_delay_on_force_or_displacement_same_loop():
    # The specimen is linear and time-invariant: delaying the displacement
    # imposed on it or the force measured from it gives the same force history,
    # hence the same loop gain z·H·e^{−sτ}. Check on the frequency response:
    MN, CN, KN = case1_partition()
    f = np.linspace(0.5, 40, 200)
    s = 2j * np.pi * f
    tau = 0.01
    z = impedance(ME, CE, KE)
    L = loop_gain(MN, CN, KN, 0, z, f)
    on_disp = z(s) * (L / z(s) * np.exp(-s * tau))         # z (H x e^{−sτ})
    on_force = (z(s) * np.exp(-s * tau)) * (L / z(s))      # (z x) e^{−sτ} through H
    np.testing.assert_allclose(on_disp, on_force, rtol=1e-12)


def two_interface_partition():
    MN, CN, KN = case1_partition()
    me2, ke2 = 20.0, 1.0e6
    ce2 = 2 * 0.01 * np.sqrt(ke2 * me2)
    MN[2, 2] -= me2
    CN[2, 2] -= ce2
    KN[2, 2] -= ke2
    return MN, CN, KN, [(ME, CE, KE), (me2, ce2, ke2)]


def test_multi_interface_critical_delay_and_time_domain():
    MN, CN, KN, zs = two_interface_partition()
    tau, f_cr = critical_delay_interface(MN, CN, KN, [0, 2], zs)
    assert 0 < tau < np.inf
    # det(I + Z H e^{−jωτ}) vanishes at the reported crossing.
    G = loop_gain(MN, CN, KN, [0, 2], zs, [f_cr])[0]
    d = np.linalg.det(np.eye(2) + G * np.exp(-2j * np.pi * f_cr * tau))
    assert abs(d) < 1e-8
    # A callable per DOF and a matrix-valued callable give the same.
    z_list = [impedance(*zs[0]), lambda s: zs[1][0] * s ** 2 + zs[1][1] * s + zs[1][2]]

    def zmat(s):
        s = np.atleast_1d(s)
        out = np.zeros((s.size, 2, 2), complex)
        for i, (m, c, k) in enumerate(zs):
            out[:, i, i] = m * s ** 2 + c * s + k
        return out

    for z in (z_list, zmat):
        t2, f2 = critical_delay_interface(MN, CN, KN, [0, 2], z)
        assert t2 == pytest.approx(tau, rel=1e-9) and f2 == pytest.approx(f_cr, rel=1e-9)
    # Time domain with the same delay on both channels.
    me, ce, ke = np.array(zs).T
    for factor, grows in ((0.8, False), (1.2, True)):
        t, x = simulate_delayed_interface(MN, CN, KN, [0, 2], me, ce, ke, factor * tau, 8.0)
        assert (growth_rate(t, x) > 0) == grows


def test_multi_interface_with_a_null_channel_reduces_to_single():
    MN, CN, KN = case1_partition()
    tau1, f1 = critical_delay_interface(MN, CN, KN, 0, (ME, CE, KE))
    tau2, f2 = critical_delay_interface(MN, CN, KN, [0, 2], [(ME, CE, KE), 0.0])
    assert tau2 == pytest.approx(tau1, rel=1e-9) and f2 == pytest.approx(f1, rel=1e-9)


def test_unstable_without_delay_and_heavy_specimen_warn():
    MN, CN, KN = case1_partition()
    for z in ((0.0, 0.0, -3e7), lambda s: -3e7 + 0 * s):
        with pytest.warns(RuntimeWarning, match="zero delay"):
            assert critical_delay_interface(MN, CN, KN, 0, z)[0] == 0.0
    # Physical mass above the numerical one at the interface: the neutral loop
    # |zH| → m_e/(M_N)_11 > 1 at high frequency is unstable for any delay.
    with pytest.warns(RuntimeWarning, match="high frequency"):
        assert critical_delay_interface(MN, CN, KN, 0, (2000.0, 0.0, KE))[0] == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        critical_delay_interface(MN, CN, KN, 0, (ME, CE, KE))    # the nominal case is quiet


def test_bad_inputs():
    MN, CN, KN = case1_partition()
    with pytest.raises(InputError):
        critical_delay_interface(MN, CN, KN, 3, KE)
    with pytest.raises(InputError):
        critical_delay_interface(MN, CN[:2, :2], KN, 0, KE)
    with pytest.raises(InputError):
        critical_delay_interface(MN, CN, KN, [0, 1], KE)
    with pytest.raises(InputError):
        simulate_delayed_interface(MN, CN, KN, 0, ME, CE, KE, 0.0, 1.0)


def test_modal_damping_matrix():
    C = modal_damping_matrix(M_REF, K_REF, 0.05)
    from scipy.linalg import eigh
    w2, phi = eigh(K_REF, M_REF)
    zeta = np.diag(phi.T @ C @ phi) / (2 * np.sqrt(w2))
    np.testing.assert_allclose(zeta, 0.05, rtol=1e-10)
    np.testing.assert_allclose(np.sqrt(w2) / (2 * np.pi), [3.61, 16.0, 38.1], atol=0.02)


def test_monte_carlo_helper_and_case1_spread():
    summ = monte_carlo(lambda a, b: a + b, {"a": normal(1.0, 0.1), "b": 2.0}, 2000, seed=3)
    assert summ.n == 2000 and summ.n_infinite == 0
    assert summ.mean == pytest.approx(3.0, abs=0.01)
    assert summ.std == pytest.approx(0.1, rel=0.05)
    assert summ.p5 == pytest.approx(3 - 1.645 * 0.1, abs=0.01)
    assert summ.p95 == pytest.approx(3 + 1.645 * 0.1, abs=0.01)
    again = monte_carlo(lambda a, b: a + b, {"a": normal(1.0, 0.1), "b": 2.0}, 2000, seed=3)
    np.testing.assert_array_equal(summ.samples, again.samples)
    from scipy import stats
    s2 = monte_carlo(lambda x: x, {"x": stats.uniform(0, 1)}, 500, seed=1)
    assert 0 <= s2.p5 < s2.p95 <= 1
    # Case 1 with the benchmark's specimen-stiffness uncertainty (σ = 50 kN/m):
    # the numerical model keeps the nominal k_e, the specimen varies.
    MN, CN, KN = case1_partition()

    def tau_cr(k_e):
        return critical_delay_interface(MN, CN, KN, 0, (ME, CE, k_e), n_grid=4000)[0]

    mc = monte_carlo(tau_cr, {"k_e": normal(KE, 50e3)}, 30, seed=0)
    assert mc.mean == pytest.approx(0.0146, abs=1e-3)
    assert 0 < mc.p5 < mc.mean < mc.p95
    assert mc.std < 2e-3
    # The plant's ≈ 24 ms lag is beyond every sampled critical delay: a rehearsal
    # must flag the uncompensated test as unstable.
    assert mc.probability_below(0.024) == 1.0
    assert mc.probability_below(0.005) == 0.0
