"""The MR damper against the Spencer model's known behaviour and an independent tight integration;
the damper command laws."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vlab.devices.damper_control import (AccelerationPrefilter, ClippedOptimalLaw,
                                         ControlledStructure, OverdrivenClippedOptimalLaw,
                                         design_lqg_regulator, lqr_band_limited_check,
                                         make_damper_law)
from vlab.devices.mr_damper import (CurrentDriver, MRDamper, SpencerParameters, bouc_wen_increment,
                                    simulate_prescribed)
from vlab.errors import InputError

P = SpencerParameters()
X, FREQ = 0.01, 1.0                      # ±10 mm at 1 Hz: 63 mm/s peak
W = 2 * math.pi * FREQ


def damper_at(current):
    """A damper held at a constant current (driver and coil settled)."""
    d = MRDamper()
    d.set_command(current)
    d.current = d.driver_current = current
    d.refresh()
    return d


def sine_loop(current, dt, cycles=3.0):
    d = damper_at(current)
    t = np.arange(0.0, cycles / FREQ + dt / 2, dt)
    x, v = X * np.sin(W * t), X * W * np.cos(W * t)
    f, _ = simulate_prescribed(d, t, x, v, command_v=current)
    return t, x, v, f


def last_cycle_energy(t, f, v):
    sel = t >= t[-1] - 1.0 / FREQ
    return float(np.trapezoid(f[sel] * v[sel], t[sel]))


def spencer_radau(current, cycles=3.0, n_per_s=20000):
    """The model's equations as printed in LABS.md, integrated by Radau (independent of vlab)."""
    al, c0, c1 = P.alpha(current), P.c0(current), P.c1(current)

    def rhs(t, s):
        z, y = s
        x, xd = X * math.sin(W * t), X * W * math.cos(W * t)
        yd = (al * z + c0 * xd + P.k0 * (x - y)) / (c0 + c1)
        r = xd - yd
        zd = -P.gamma * abs(r) * z * abs(z) ** (P.n - 1) - P.beta * r * abs(z) ** P.n + P.a * r
        return [zd, yd]

    T = cycles / FREQ
    t = np.linspace(0.0, T, int(T * n_per_s) + 1)
    sol = solve_ivp(rhs, (0.0, T), [0.0, 0.0], method="Radau", rtol=1e-10, atol=1e-13, t_eval=t)
    z, y = sol.y
    x, xd = X * np.sin(W * t), X * W * np.cos(W * t)
    f = c1 * (al * z + c0 * xd + P.k0 * (x - y)) / (c0 + c1) + P.k1 * (x - P.x0)
    return t, f, xd


def test_current_dependent_parameters_are_the_seeds():
    # LABS.md: α = αA e^(αB i) + αC e^(αD i) etc., kN → N
    for i in (0.0, 1.0, 2.5, 7.5):
        assert P.alpha(i) == pytest.approx(688e3 * math.exp(0.006 * i) - 698e3 * math.exp(-0.9 * i))
        assert P.c0(i) == pytest.approx(201e3 * math.exp(0.1 * i) - 109e3 * math.exp(-2.1 * i))
        assert P.c1(i) == pytest.approx(100e3 * math.sqrt(i) + 15000e3)
    assert P.alpha(-2.5) == P.alpha(2.5)               # the field's magnitude counts
    assert P.z_ultimate == pytest.approx(math.sqrt(337 / 6000))


@pytest.mark.parametrize("current", [0.0, 2.5, 7.5])
def test_peak_force_matches_the_post_yield_closed_form(current):
    # long after yield z → z_ult: F ≈ c1/(c0+c1)·(α z_ult + c0 ẋ) at the peak velocity
    t, x, v, f = sine_loop(current, 1 / 4096)
    sel = t > 1.0
    k = np.argmax(v[sel])
    closed = P.high_velocity_force(current, v[sel][k])
    assert f[sel][k] == pytest.approx(closed, rel=0.01, abs=300.0)


def test_passive_on_is_a_200kN_class_damper_and_far_above_passive_off():
    _, _, _, f_off = sine_loop(0.0, 1 / 2048)
    _, _, _, f_on = sine_loop(2.5, 1 / 2048)
    _, _, _, f_max = sine_loop(7.5, 1 / 2048)
    peak = [float(np.max(np.abs(f))) for f in (f_off, f_on, f_max)]
    assert peak[0] < 10e3                      # passive-off: a few kN of viscous force
    assert 150e3 < peak[1] < 180e3             # passive-on at 63 mm/s
    assert 190e3 < peak[2] < 230e3             # 7.5 A: the 200-kN rating
    assert peak[1] > 20 * peak[0]


def test_force_velocity_loop_is_hysteretic_with_the_low_velocity_roll_off():
    # Spencer's model: the force is not zero at zero velocity (hysteresis) but below the
    # yield force α·z_ult, because the c1 dashpot lets z relax once c1·|ẋ| < α·z
    # (roll-off below ≈ α z_ult / c1 ≈ 10 mm/s); the loop is point-symmetric.
    t, x, v, f = sine_loop(2.5, 1 / 4096)
    sel = t > 1.0
    top, bottom = np.argmax(x[sel]), np.argmin(x[sel])
    fy = P.yield_force(2.5)
    assert 0.6 * fy < f[sel][top] < fy
    assert f[sel][bottom] == pytest.approx(-f[sel][top], rel=0.01)
    # at +30 mm/s: while decelerating (x > 0, long after yield) the force is on the
    # post-yield line α z_ult + c0 ẋ; while accelerating (x < 0, just after the reversal,
    # z still crossing from −z_ult) it is lower: the force–velocity loop is open
    vs, xs, fs = v[sel], x[sel], f[sel]
    accel = np.argmin(np.abs(vs - 0.03) + 1e3 * (xs > 0))
    decel = np.argmin(np.abs(vs - 0.03) + 1e3 * (xs < 0))
    assert fs[decel] == pytest.approx(P.high_velocity_force(2.5, 0.03), rel=0.02)
    assert fs[accel] < 0.9 * fs[decel]
    # and the loop encloses the area 4·F_y·X
    assert last_cycle_energy(t, f, v) > 3.5 * fy * X


def test_energy_per_cycle_is_that_of_an_elastoplastic_plus_viscous_damper():
    # elastic–perfectly-plastic loop with yield force α z_ult and yield stroke z_ult/A (on
    # unloading dz/du = A when β = γ) plus a linear dashpot c0:
    # E = 4 F_y (X − z_ult/A) + π c0 ω X², both scaled by c1/(c0 + c1)
    energies = []
    for i in (0.0, 1.0, 2.5, 7.5):
        t, x, v, f = sine_loop(i, 1 / 2048)
        e = last_cycle_energy(t, f, v)
        energies.append(e)
        r = P.c1(i) / (P.c0(i) + P.c1(i))
        closed = r * (4 * P.yield_force(i) * (X - P.z_ultimate / P.a) + math.pi * P.c0(i) * W * X ** 2)
        assert e == pytest.approx(closed, rel=0.03)
    assert all(e > 0 for e in energies)        # dissipative at seismic velocities, even at 0 A
    assert energies == sorted(energies)        # more current, more dissipation


@pytest.mark.parametrize("current", [0.0, 2.5])
def test_energy_per_cycle_converges_to_a_tight_reference_integration(current):
    t_r, f_r, v_r = spencer_radau(current)
    e_ref = last_cycle_energy(t_r, f_r, v_r)
    errs = []
    for dt in (1 / 256, 1 / 1024, 1 / 4096):
        t, x, v, f = sine_loop(current, dt)
        errs.append(abs(last_cycle_energy(t, f, v) / e_ref - 1.0))
    assert errs[1] < 1e-4                       # at the 1 ms loop step
    assert errs[2] < errs[1] < max(errs[0], 2e-5)
    # the force history too, at the loop step
    t, x, v, f = sine_loop(current, 1 / 1024)
    f_ref_on_grid = np.interp(t, t_r, f_r)
    assert np.max(np.abs(f - f_ref_on_grid)) < 0.005 * np.max(np.abs(f_r)) + 50.0


def test_stable_at_a_coarse_step_where_explicit_integration_blows_up():
    # 1 m/s stroke velocity: the Bouc–Wen relaxation rate ≈ 2800 s⁻¹, i.e. 22 per 1/128-s step
    dt = 1 / 128
    d = damper_at(2.5)
    t = np.arange(0, 2.0, dt)
    x, v = 0.16 * np.sin(2 * math.pi * t), 0.16 * 2 * math.pi * np.cos(2 * math.pi * t)
    f, _ = simulate_prescribed(d, t, x, v, command_v=2.5)
    assert np.all(np.isfinite(f))
    assert abs(d.z) <= P.z_ultimate * (1 + 1e-12)
    assert np.max(np.abs(f)) < 1.05 * abs(P.high_velocity_force(2.5, 1.0))
    # forward Euler on the same equations diverges or leaves the hysteresis bounds
    z = 0.0
    bad = False
    for k in range(len(t)):
        r = v[k]
        z += dt * (-P.gamma * abs(r) * z * abs(z) - P.beta * r * z * z + P.a * r)
        if not math.isfinite(z) or abs(z) > 2 * P.z_ultimate:
            bad = True
            break
    assert bad


def test_bouc_wen_increment_is_exact_on_every_branch():
    def numeric(z, du, a, beta, gamma, n=200000):
        h = du / n
        for _ in range(n):
            z += h * (a - (beta + gamma * np.sign(z * du)) * z * z)
        return z

    for beta, gamma in ((3000.0, 3000.0), (4000.0, 2000.0), (1500.0, 4500.0)):
        for z0, du in ((0.0, 2e-3), (0.2, 1e-3), (0.2, -1e-3), (-0.1, 3e-3), (0.05, -4e-4)):
            assert bouc_wen_increment(z0, du, 337.0, beta, gamma) == pytest.approx(
                numeric(z0, du, 337.0, beta, gamma), abs=2e-6)


def test_driver_and_coil_step_response_is_two_lags_in_series():
    # constant inductance: i(t) = 1 − (τd e^(−t/τd) − τc e^(−t/τc))/(τd − τc) per unit step
    drv = CurrentDriver(saturable_inductance_h=0.0)
    d = MRDamper(driver=drv)
    d.set_command(2.0)
    dt = 1e-3
    td, tc = drv.time_constant_s, drv.inductance_h / drv.resistance_ohm
    for k in range(1, 200):
        d.advance(0.0, 0.0, dt)
        t = k * dt
        closed = 2.0 * (1 - (td * math.exp(-t / td) - tc * math.exp(-t / tc)) / (td - tc))
        assert d.current == pytest.approx(closed, rel=1e-9, abs=1e-12)


def test_coil_slows_down_at_low_current_and_driver_is_limited():
    drv = CurrentDriver()
    assert drv.coil_time_constant(0.0) == pytest.approx(0.05)
    assert drv.coil_time_constant(7.5) < 0.5 * drv.coil_time_constant(0.0)
    d = MRDamper()
    d.set_command(20.0)
    for _ in range(2000):
        d.advance(0.0, 0.0, 1e-3)
    assert d.current == pytest.approx(drv.max_current_a, rel=1e-6)


def test_state_save_and_restore():
    d = damper_at(2.5)
    d.advance(0.05, 0.06, 1e-3)
    s = d.get_state()
    f0 = d.force(0.001, 0.06)
    d.advance(0.06, 0.07, 1e-3)
    d.set_state(s)
    assert d.force(0.001, 0.06) == f0


def test_bad_parameters_are_refused():
    with pytest.raises(InputError, match="beta \\+ gamma"):
        SpencerParameters(beta=-4000.0, gamma=3000.0)
    with pytest.raises(InputError, match="resistance_ohm"):
        CurrentDriver(resistance_ohm=0.0)


# ------------------------------------------------------------------ damper command laws


def two_storey_model():
    m = np.diag([1.0e5, 1.0e5, 300.0])
    k = np.array([[2.0e8, -1.0e8, 0.0], [-1.0e8, 1.0e8 + 4e7, -4e7], [0.0, -4e7, 4e7]])
    c = 2e-3 * k
    gamma = np.array([[0.0], [0.0], [1.0]])
    return ControlledStructure(m, c, k, np.ones(3), gamma, (0, 1))


class FixedRegulator:
    """Stands in for the LQG: a given desired force."""

    def __init__(self, fc):
        self.desired = np.array([fc])

    def step(self, acc, force):
        return self.desired

    def reset(self):
        pass


def test_lqg_regulator_is_stable_and_cuts_the_band_limited_response():
    model = two_storey_model()
    reg = design_lqg_regulator(model, 1 / 1024, q_acc=1e5, sensor_noise=0.3)
    assert np.max(np.abs(reg.closed_loop_poles)) < 1.0
    assert np.max(np.abs(reg.estimator_poles)) < 1.0
    check = lqr_band_limited_check(model, reg, duration_s=10.0)
    assert check["rms_acc_ratio"] < 0.8


@pytest.mark.parametrize("fc, f, expected", [(50e3, 20e3, 2.5), (10e3, 20e3, 0.0),
                                             (-50e3, 20e3, 0.0), (-50e3, -20e3, 2.5)])
def test_clipped_optimal_decision(fc, f, expected):
    law = ClippedOptimalLaw(FixedRegulator(fc), v_max=2.5)
    out = np.zeros(1)
    law.step(np.zeros(2), np.array([f]), np.array([0.0]), out)
    assert out[0] == expected


def test_overdriving_and_backdriving_speed_up_the_current():
    def rise_and_fall(law_name):
        d = MRDamper()
        reg = FixedRegulator(1e6)
        law = make_damper_law(law_name, reg, 2.5, 7.5, -7.5, i_on=2.5)
        law.regulator = reg
        out = np.zeros(1)
        trace = []
        for k in range(700):
            reg.desired[0] = 1e6 if k < 350 else 0.0       # want more force, then less
            law.step(np.zeros(2), np.array([1e3]), np.array([d.current]), out)
            d.set_command(out[0])
            d.advance(0.0, 0.0, 1 / 1024)
            trace.append(d.current)
        tr = np.array(trace)
        t_up = np.argmax(tr > 0.9 * 2.5) / 1024
        t_down = (np.argmax(tr[350:] < 0.25)) / 1024
        return t_up, t_down, tr
    up_c, down_c, _ = rise_and_fall("clipped-optimal")
    up_o, down_o, tr = rise_and_fall("overdriven-clipped-optimal")
    assert up_c > 0.08 and down_c > 0.08
    assert up_o < 0.4 * up_c and down_o < 0.4 * down_c
    assert tr.max() < 2.6 and tr.min() > -0.1          # little overshoot either way
    assert isinstance(make_damper_law("overdriven-clipped-optimal", FixedRegulator(0), 2.5),
                      OverdrivenClippedOptimalLaw)
    with pytest.raises(InputError, match="damper.control"):
        make_damper_law("bang-bang", None, 2.5)


def test_acceleration_prefilter_passes_the_design_band_only():
    dt = 1 / 1024
    for f_hz, lo, hi in ((1.0, 0.99, 1.01), (62.0, 0.0, 0.12)):
        pre = AccelerationPrefilter(1, 20.0, dt)
        t = np.arange(4096) * dt
        y = np.array([pre.step(np.array([math.sin(2 * math.pi * f_hz * tk)]))[0] for tk in t])
        gain = np.sqrt(np.mean(y[2048:] ** 2) * 2)
        assert lo < gain < hi
