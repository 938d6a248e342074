"""Response spectrum against closed-form SDOF responses; the IEEE 693 RRS against LABS.md."""



import numpy as np
import pytest

from vlab.errors import InputError
from vlab.motion import ieee693_rrs, response_spectrum
from vlab.motion.spectrum import ieee693_beta, sdof_displacements


def test_step_input_matches_closed_form_history():
    # ü + 2ζωu̇ + ω²u = −a0 from rest, a_g = a0 for t ≥ 0 (exactly piecewise linear)
    dt, a0, z = 0.01, 1.7, 0.05
    t = np.arange(1001) * dt
    f = np.array([0.5, 3.0, 12.0, 45.0])
    u = sdof_displacements(np.full(t.size, a0), dt, f, z)
    for fi, ui in zip(f, u):
        w = 2 * np.pi * fi
        wd = w * np.sqrt(1 - z * z)
        exact = -(a0 / w ** 2) * (1 - np.exp(-z * w * t) * (np.cos(wd * t)
                                                             + z / np.sqrt(1 - z * z) * np.sin(wd * t)))
        np.testing.assert_allclose(ui, exact, rtol=0, atol=1e-10 * a0 / w ** 2)


def test_triangular_pulse_matches_closed_form_spectrum():
    # undamped; a_g = triangle 0 → A at t1 → 0 at 2·t1, then zero: three ramps superposed
    dt, A, t1 = 0.001, 2.0, 0.05
    n = 3001
    t = np.arange(n) * dt
    acc = np.interp(t, [0.0, t1, 2 * t1, t[-1]], [0.0, A, 0.0, 0.0])
    f = np.array([1.0, 4.0, 10.0, 20.0, 60.0])
    r = A / t1

    def g(tau, w):
        tau = np.clip(tau, 0.0, None)
        return tau - np.sin(w * tau) / w

    sa = response_spectrum(acc, dt, f, damping=0.0)
    for fi, si in zip(f, sa):
        w = 2 * np.pi * fi
        u = -(r / w ** 2) * (g(t, w) - 2 * g(t - t1, w) + g(t - 2 * t1, w))
        assert si == pytest.approx(w ** 2 * np.max(np.abs(u)), rel=1e-9)


def test_harmonic_input_steady_state_amplitude():
    dt, A, z = 0.002, 1.3, 0.05
    t = np.arange(int(80 / dt) + 1) * dt
    Om = 2 * np.pi * 2.0
    acc = A * np.sin(Om * t)
    f = np.array([0.7, 1.5, 2.0, 2.6, 8.0])
    u = sdof_displacements(acc, dt, f, z)
    tail = t > 70.0                                     # transient gone: e^-ζωt < 1e-6
    for fi, ui in zip(f, u):
        w = 2 * np.pi * fi
        amp = A / np.sqrt((w ** 2 - Om ** 2) ** 2 + (2 * z * w * Om) ** 2)
        assert np.max(np.abs(ui[tail])) == pytest.approx(amp, rel=1e-3)
    # at resonance the response builds up monotonically: Sa = ω² max|u| → A / (2ζ)
    sa = response_spectrum(acc, dt, [2.0], z)[0]
    assert sa == pytest.approx(A / (2 * z), rel=1e-3)


def test_stiff_oscillator_follows_the_ground():
    # quasi-static: u = −a/ω² to within (Ω/ω)² = 0.4 % for content at ≤ 3.3 Hz and f = 50 Hz
    dt = 0.001
    t = np.arange(10001) * dt
    acc = np.sin(2 * np.pi * 1.0 * t) + 0.5 * np.sin(2 * np.pi * 3.3 * t + 1.0)
    sa = response_spectrum(acc, dt, [50.0], 0.05)[0]
    assert sa == pytest.approx(np.max(np.abs(acc)), rel=0.01)



@pytest.mark.parametrize("kw,needle", [
    (dict(damping=-0.01), "damping"),
    (dict(damping=1.0), "damping"),
    (dict(freqs_hz=[1.0, 0.0]), "frequenc"),
    (dict(freqs_hz=[np.nan]), "frequenc"),
    (dict(dt=0.0), "time step"),
])
def test_bad_arguments(kw, needle):
    args = dict(acc=np.ones(10), dt=0.01, freqs_hz=[1.0], damping=0.05)
    args.update(kw)
    with pytest.raises(InputError, match=needle):
        response_spectrum(**args)


# ------------------------------------------------------------------- IEEE 693-2005 RRS
def rrs_high_from_labs_md(f, d_pct):
    beta = (3.21 - 0.68 * np.log(d_pct)) / 2.1156
    if f < 1.1:
        return 1.144 * beta * f
    if f < 8.0:
        return 1.25 * beta
    if f < 33.0:
        return (13.2 * beta - 5.28) / f - 0.4 * beta + 0.66
    return 0.5


def test_beta_values_quoted_in_labs_md():
    assert ieee693_beta(0.05) == pytest.approx(1.0, abs=1e-4)
    assert ieee693_beta(0.02) == pytest.approx(1.29, abs=0.005)


@pytest.mark.parametrize("d_pct", [2.0, 5.0])
def test_rrs_matches_the_formula(d_pct):
    f = np.array([0.3, 0.5, 1.0, 1.1, 2.0, 7.9, 8.0, 12.0, 20.0, 32.9, 33.0, 50.0])
    expected = np.array([rrs_high_from_labs_md(x, d_pct) for x in f])
    np.testing.assert_allclose(ieee693_rrs(f, "high", d_pct / 100), expected, rtol=1e-12)
    np.testing.assert_allclose(ieee693_rrs(f, "moderate", d_pct / 100), expected / 2, rtol=1e-12)
    np.testing.assert_allclose(ieee693_rrs(f, "performance", d_pct / 100), 2 * expected, rtol=1e-12)


def test_rrs_is_continuous_and_has_its_zpa():
    for fb in (1.1, 8.0, 33.0):
        lo, hi = ieee693_rrs([fb * (1 - 1e-9), fb], "high", 0.02)
        assert lo == pytest.approx(hi, rel=0.01)
    assert ieee693_rrs([40.0], "high", 0.05)[0] == 0.5
    assert ieee693_rrs([40.0], "performance", 0.05)[0] == 1.0
    with pytest.raises(InputError, match="moderate, high, performance"):
        ieee693_rrs([1.0], "extreme")
