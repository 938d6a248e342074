"""Tests of vlab.identification against systems whose truth is known in closed form."""

import csv
import warnings

import control as ct
import numpy as np
import pytest
from scipy import signal

from vlab.errors import InputError
from vlab.identification import (
    DelayModel,
    FrequencyResponse,
    band_limited_noise,
    bode_plot,
    equivalent_delay,
    fit_delay_model,
    fit_discrete_transfer_function,
    fit_error_pct,
    fit_transfer_function,
    frequency_response,
    h1_frf,
    identify,
    periodic_frf,
    phase_delay,
)

DT = 1e-3                      # s (1 kHz)
WN = 2 * np.pi * 8.0           # rad/s
ZETA = 0.05
WZ = 2 * np.pi * 20.0          # rad/s, real zero at −WZ
G_TRUE = ct.tf([WN ** 2 / WZ, WN ** 2], [1, 2 * ZETA * WN, WN ** 2])


def simulate(u, tf=G_TRUE, dt=DT):
    """Discrete simulation of a continuous TF (bilinear/Tustin map, scipy lfilter).

    The bilinear map keeps the response exact up to the frequency warping
    f → (fs/π)·tan(πf/fs), 2e-4 relative at 8 Hz and 1 kHz: negligible here.
    """
    bz, az = signal.bilinear(tf.num[0][0], tf.den[0][0], fs=1 / dt)
    return signal.lfilter(bz, az, u)


def upper(p):
    """The poles/zeros with non-negative imaginary part, sorted by magnitude."""
    p = np.asarray(p)
    p = p[p.imag >= -1e-12]
    return p[np.argsort(np.abs(p))]


def rel_err(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)) / np.abs(np.asarray(b))


@pytest.fixture(scope="module")
def record():
    rng = np.random.default_rng(1)
    u = rng.standard_normal(2 ** 19)           # 524 s of white noise
    return u, simulate(u)


@pytest.fixture(scope="module")
def frf_clean(record):
    u, y = record
    return h1_frf(u, y, DT, nperseg=32768, fmax=100.0)


def test_h1_matches_closed_form(frf_clean):
    frf = frf_clean
    truth = frequency_response(G_TRUE, frf.freq_hz).H
    good = frf.coherence > 0.95
    assert good.mean() > 0.99
    err = np.abs(frf.H / truth - 1)
    assert err[good].max() < 0.05            # within a few % everywhere coherent
    dphase = np.degrees(np.angle(frf.H / truth))
    assert np.abs(dphase[good]).max() < 3.0
    # Against the exact response of the simulated (bilinear) system, i.e. the
    # closed form at the warped frequency, the estimate is much closer still.
    w_warp = 2 / DT * np.tan(np.pi * frf.freq_hz * DT)
    exact = frequency_response(G_TRUE, w_warp / (2 * np.pi)).H
    err_x = np.abs(frf.H / exact - 1)
    assert np.median(err_x[good]) < 0.005
    assert err_x[good].max() < 0.03           # the worst bins are at the resonance
    assert frf.H.shape == frf.freq_hz.shape == frf.coherence.shape
    assert frf.freq_hz[-1] <= 100.0
    np.testing.assert_allclose(np.diff(frf.freq_hz), 1 / (32768 * DT))


def test_sk_fit_recovers_poles_and_zero_from_noise_record(frf_clean):
    model = fit_transfer_function(frf_clean, 1, 2, fmax=50.0)
    p, pt = upper(model.poles()), upper(G_TRUE.poles())
    assert rel_err(p, pt).max() < 0.01
    wn_fit = np.abs(p[0])
    zeta_fit = -p[0].real / wn_fit
    assert abs(wn_fit / WN - 1) < 0.01
    assert abs(zeta_fit / ZETA - 1) < 0.01
    assert rel_err(model.zeros(), G_TRUE.zeros()).max() < 0.01
    assert fit_error_pct(frf_clean, model, fmax=50.0) < 2.0


def test_sk_fit_exact_two_modes_wide_band():
    # Modes at 2 Hz and 40 Hz, a complex zero pair at 12 Hz: 4.5 decades of |H|.
    w1, w2, wz = 2 * np.pi * 2, 2 * np.pi * 40, 2 * np.pi * 12
    G = ct.tf(np.polymul([1, 2 * 0.02 * wz, wz ** 2], [3e3]),
              np.polymul([1, 2 * 0.03 * w1, w1 ** 2], [1, 2 * 0.01 * w2, w2 ** 2]))
    frf = frequency_response(G, np.geomspace(0.05, 200, 800))
    model = fit_transfer_function(frf, 2, 4, weight="relative")
    assert rel_err(upper(model.poles()), upper(G.poles())).max() < 1e-6
    assert rel_err(upper(model.zeros()), upper(G.zeros())).max() < 1e-6
    assert fit_error_pct(frf, model, weight="relative") < 1e-6


def test_output_noise_lowers_coherence_and_h1_stays_unbiased(record):
    u, y = record
    rng = np.random.default_rng(7)
    yn = y + rng.standard_normal(y.size) * np.std(y)       # SNR 0 dB
    frf = h1_frf(u, yn, DT, nperseg=4096, fmax=50.0)
    band = (frf.freq_hz > 1.0) & (frf.freq_hz < 30.0)
    assert frf.coherence[band].mean() < 0.8                # noise shows in coherence
    truth = frequency_response(G_TRUE, frf.freq_hz).H
    # Unbiased: the ratio to the noise-free estimate (same segments, so the
    # same leakage) averages to 1 within its random scatter (standard error
    # ≈ 1.2 % here; bins overlap, hence the margin).
    clean = h1_frf(u, y, DT, nperseg=4096, fmax=50.0)
    ratio = frf.H[band] / clean.H[band]
    se = np.std(ratio) / np.sqrt(ratio.size)
    assert abs(np.mean(ratio) - 1) < max(4 * se, 0.01)
    assert abs(np.mean(frf.H[band] / truth[band]) - 1) < 0.04
    # The H2 estimator (G_yy/G_yu) is biased by the same noise, upwards.
    f, Pyy = signal.welch(yn, fs=1 / DT, window="hann", nperseg=4096)
    _, Puy = signal.csd(u, yn, fs=1 / DT, window="hann", nperseg=4096)
    h2 = (Pyy / np.conj(Puy))[: frf.freq_hz.size]
    assert np.mean(np.abs(h2[band] / truth[band])) > 1.2
    # And a fit on the noisy H1 still finds the system.
    model = fit_transfer_function(frf, 1, 2, fmax=30.0)
    assert rel_err(upper(model.poles()), upper(G_TRUE.poles())).max() < 0.03


def test_multi_output():
    rng = np.random.default_rng(2)
    u = rng.standard_normal(2 ** 15)
    y1 = simulate(u)
    Y = np.column_stack([y1, -2 * y1 + 0.0])
    frf = h1_frf(u, Y, DT, nperseg=2048)
    assert frf.H.shape == (frf.freq_hz.size, 2) and frf.n_outputs == 2
    np.testing.assert_allclose(frf.output(1).H, -2 * frf.output(0).H, rtol=1e-9)
    # Noise-free: coherence ≈ 1 except where the window leaks (the resonance,
    # 0.8 Hz wide against 0.49 Hz bins) and at DC/Nyquist.
    f = frf.freq_hz
    away = (f > 0.5) & (f < 100) & (np.abs(f - 8.0) > 3.0)
    np.testing.assert_allclose(frf.coherence[away], 1.0, atol=0.01)
    with pytest.raises(InputError):
        fit_transfer_function(frf, 1, 2)


def test_equivalent_delay_of_pure_delay():
    tau = 0.012
    f = np.linspace(0.1, 50, 500)
    frf = FrequencyResponse(f, np.exp(-2j * np.pi * f * tau))
    assert equivalent_delay(frf, 0.1, 50) == pytest.approx(tau, abs=1e-12)
    # The same delay measured from a record (12 samples at 1 kHz).
    u = np.random.default_rng(3).standard_normal(2 ** 16)
    y = np.concatenate([np.zeros(12), u[:-12]])
    est = h1_frf(u, y, DT, nperseg=2048)
    assert equivalent_delay(est, 1.0, 200.0) == pytest.approx(tau, abs=2e-5)
    # A DelayModel with unit rational part: equivalent and phase delay both τ.
    dm = DelayModel(ct.tf([1], [1]), tau)
    assert equivalent_delay(dm, 0.5, 30) == pytest.approx(tau, rel=1e-9)
    assert phase_delay(dm, 10.0) == pytest.approx(tau, rel=1e-9)


def test_equivalent_delay_of_first_order_lag():
    a = 50.0                                  # rad/s; phase −atan(ω/a), slope −1/a at 0
    lag = ct.tf([a], [1, a])
    fhi = 0.02 * a / (2 * np.pi)
    assert equivalent_delay(lag, 0.0, fhi) * a == pytest.approx(1.0, abs=1e-3)
    frf = frequency_response(lag, np.linspace(0, fhi, 50))
    assert equivalent_delay(frf, 0.0, fhi) * a == pytest.approx(1.0, abs=1e-3)
    # Phase delay at one frequency: atan(ω/a)/ω.
    w = 2 * np.pi * 5.0
    assert phase_delay(lag, 5.0) == pytest.approx(np.arctan(w / a) / w, rel=1e-9)


def test_fit_delay_model_exact_and_from_record():
    wn, z, tau = 2 * np.pi * 15, 0.3, 0.010
    G = ct.tf([wn ** 2], [1, 2 * z * wn, wn ** 2])
    exact = DelayModel(G, tau).frequency_response(np.linspace(0.1, 50, 500))
    dm = fit_delay_model(exact, 2)
    assert dm.delay_s == pytest.approx(tau, abs=1e-6)
    assert rel_err(upper(dm.poles()), upper(G.poles())).max() < 1e-4
    # From a simulated record with a 10-sample transport delay and output noise.
    rng = np.random.default_rng(4)
    u = band_limited_noise(2 ** 17, DT, 100.0, seed=5)
    y = simulate(u, G)
    y = np.concatenate([np.zeros(10), y[:-10]]) + 0.05 * np.std(y) * rng.standard_normal(u.size)
    est = h1_frf(u, y, DT, nperseg=4096, fmax=60.0)
    dm2 = fit_delay_model(est, 2, fmin=0.5, fmax=50.0)
    assert dm2.delay_s == pytest.approx(tau, abs=5e-4)
    assert rel_err(upper(dm2.poles()), upper(G.poles())).max() < 0.02
    # The Padé form is a proper rational TF with the same low-frequency phase.
    pade = dm2.pade(3)
    assert phase_delay(pade, 2.0) == pytest.approx(phase_delay(dm2, 2.0), rel=1e-3)


def test_unstable_fit_is_reflected_with_warning():
    U = ct.tf([100.0], [1, -2, 100])              # poles 1 ± 9.95j rad/s
    frf = frequency_response(U, np.linspace(0.01, 10, 300))
    with pytest.warns(RuntimeWarning, match="reflected"):
        model = fit_transfer_function(frf, 0, 2)
    np.testing.assert_allclose(np.sort_complex(model.poles()),
                               np.sort_complex(-np.conj(U.poles())), rtol=1e-8)
    # Magnitude is kept by the reflection.
    np.testing.assert_allclose(frequency_response(model, frf.freq_hz).magnitude,
                               frf.magnitude, rtol=1e-8)


def _closed_loop_experiment(r, plants, gains):
    """y = Σ G_i u_i (discrete state space), u_i = r_i − k_i·y of the previous sample."""
    ss = [ct.tf2ss(g) for g in plants]
    mats = [(np.asarray(s.A), np.asarray(s.B)[:, 0], np.asarray(s.C)[0], float(s.D[0, 0]))
            for s in ss]
    x = [np.zeros(s.nstates) for s in ss]
    n = len(r)
    u = np.zeros((n, len(plants)))
    y = np.zeros((n, 1))
    y_prev = 0.0
    for k in range(n):
        u[k] = r[k] - np.asarray(gains) * y_prev
        out = 0.0
        for i, (a, b, c, d) in enumerate(mats):
            out += c @ x[i] + d * u[k, i]
            x[i] = a @ x[i] + b * u[k, i]
        y[k] = y_prev = out
    return u, y


def test_periodic_frf_is_exact_for_a_plant_in_closed_loop():
    # With periodic excitation and the transient periods skipped, the DFT of every
    # later period is exact (no leakage), and using the measured inputs removes the
    # feedback: the estimate equals G(e^{jωΔt}) to the decay of the transient.
    g1 = ct.c2d(G_TRUE, DT, "zoh")
    g2 = ct.c2d(ct.tf([30.0], [1, 30.0]), DT, "zoh")
    period, n_per = 2048, 5
    runs = []
    for j in range(2):
        r = np.zeros((period * n_per, 2))
        r[:, j] = np.tile(band_limited_noise(period, DT, 300.0, seed=j), n_per)
        runs.append(_closed_loop_experiment(r, (g1, g2), (0.3, 0.1)))
    # the closed loop's slowest mode (≈ 8 Hz, ≈ 5 %) decays by e^(−ζω·t) ≈ 6e-3 per period
    f, h = periodic_frf([u for u, _ in runs], [y for _, y in runs], period, DT, skip=2)
    assert f[0] == pytest.approx(1 / (period * DT)) and h.shape == (len(f), 1, 2)
    band = f <= 300.0
    for i, g in enumerate((g1, g2)):
        exact = ct.frequency_response(g, 2 * np.pi * f[band]).complex.ravel()
        assert rel_err(h[band, 0, i], exact).max() < 1e-3
    with pytest.raises(InputError, match="experiments"):
        periodic_frf([runs[0][0]], [runs[0][1]], period, DT)
    with pytest.raises(InputError, match="no period"):
        periodic_frf([u for u, _ in runs], [y for _, y in runs], period, DT, skip=n_per)


def test_discrete_fit_recovers_a_sampled_model_and_reflects_unstable_poles():
    gz = ct.c2d(G_TRUE, DT, "zoh")
    f = np.linspace(0.2, 450.0, 400)
    frf = frequency_response(gz, f)
    model = fit_discrete_transfer_function(frf, DT, 2, 2)
    assert model.dt == DT
    np.testing.assert_allclose(np.sort_complex(model.poles()), np.sort_complex(gz.poles()),
                               rtol=1e-8)
    assert fit_error_pct(frf, model) < 1e-6
    unstable = ct.tf([0.05], [1.0, -1.9, 1.0201], DT)  # 0.05 z⁻²/(1 − 1.9 z⁻¹ + 1.0201 z⁻²): |p| = 1.01
    with pytest.warns(RuntimeWarning, match="reflected"):
        reflected = fit_discrete_transfer_function(frequency_response(unstable, f), DT, 2, 2)
    np.testing.assert_allclose(np.abs(reflected.poles()), 1 / 1.01, rtol=1e-8)
    np.testing.assert_allclose(frequency_response(reflected, f).magnitude,
                               frequency_response(unstable, f).magnitude, rtol=1e-7)
    with pytest.raises(InputError, match="Nyquist"):
        fit_discrete_transfer_function(frf, 0.01, 2, 2)


def test_identify_end_to_end():
    u = band_limited_noise(2 ** 18, DT, 200.0, rms=1.0, seed=11)
    res = identify(u, simulate, DT, n_num=1, n_den=2, nperseg=32768, fmax=50.0)
    assert rel_err(upper(res.model.poles()), upper(G_TRUE.poles())).max() < 0.01
    assert res.fit_error_pct < 2.0
    assert res.equivalent_delay_s == pytest.approx(
        equivalent_delay(G_TRUE, res.frf.freq_hz[1], 50.0), abs=5e-4)
    res2 = identify(u, simulate, DT, n_den=2, n_num=1, delay=True, nperseg=32768, fmax=50.0)
    assert isinstance(res2.model, DelayModel)
    assert res2.model.delay_s < 1e-3


def test_band_limited_noise():
    x = band_limited_noise(4096, DT, 50.0, rms=2.0, f_lo=5.0, seed=0)
    assert np.sqrt(np.mean(x ** 2)) == pytest.approx(2.0)
    spec = np.abs(np.fft.rfft(x))
    f = np.fft.rfftfreq(4096, DT)
    assert spec[(f > 55) | (f < 4.9)].max() < 1e-9 * spec.max()


def test_to_csv_and_bode_plot(tmp_path, frf_clean):
    frf = frf_clean.band(0.5, 40.0)
    p = frf.to_csv(tmp_path / "frf.csv")
    with open(p) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["freq_hz", "magnitude", "phase_deg", "coherence"]
    assert len(rows) == frf.freq_hz.size + 1
    np.testing.assert_allclose([float(v) for v in rows[1]],
                               [frf.freq_hz[0], frf.magnitude[0], frf.phase_deg[0],
                                frf.coherence[0]], rtol=1e-8)
    # Phase unwrapped: monotone decrease through the resonance, no 360° jump.
    assert np.abs(np.diff(frf.phase_deg)).max() < 20
    model = fit_transfer_function(frf, 1, 2)
    png = bode_plot(frf, [model, G_TRUE], tmp_path / "bode.png", title="test",
                    labels=["fit", "truth"])
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    png2 = bode_plot(None, DelayModel(G_TRUE, 0.01), tmp_path / "m.png", fmin=0.1, fmax=50)
    assert png2.exists()
    # Several outputs get suffixed columns.
    two = FrequencyResponse(frf.freq_hz, np.column_stack([frf.H, 2 * frf.H]),
                            np.column_stack([frf.coherence, frf.coherence]))
    with open(two.to_csv(tmp_path / "two.csv")) as fh:
        head = next(csv.reader(fh))
    assert head == ["freq_hz", "magnitude_0", "phase_deg_0", "coherence_0",
                    "magnitude_1", "phase_deg_1", "coherence_1"]
    with pytest.raises(InputError):
        bode_plot(frf, model)


def test_input_errors():
    with pytest.raises(InputError):
        h1_frf(np.ones(100), np.ones(99), DT)
    with pytest.raises(InputError):
        h1_frf(np.ones(100), np.ones(100), 0.0)
    frf = frequency_response(G_TRUE, np.linspace(0, 20, 50))
    with pytest.raises(InputError):
        fit_transfer_function(frf, 1, 2, weight="bogus")
    with pytest.raises(InputError):
        fit_transfer_function(frf, 1, 2, fmin=1.0, fmax=1.5)   # one frequency, 4 unknowns
    with pytest.raises(InputError):
        fit_transfer_function(frf, -1, 2)
    with pytest.raises(InputError):
        equivalent_delay(frf, 5.0, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit_transfer_function(frf, 1, 2)         # a clean fit raises no warning


def test_bode_grid_draws_every_pair_with_its_coherence(tmp_path):
    """vlab identify's bode.png for several pairs: one cell (magnitude, phase, coherence) per
    input–output pair, rows the outputs and columns the inputs: a 3 × 2 grid is twice as wide
    and three times as tall as one cell."""
    from matplotlib.image import imread

    from vlab import identification as ident
    f = np.linspace(0.0, 50.0, 201)
    g = ct.tf([100.0], [1.0, 100.0])
    pairs = {f"u{i}->y{j}": ident.FrequencyResponse(f, ident._evaluate(g, f) * (1 + i + j),
                                                     np.full(f.size, 0.9))
             for i in range(2) for j in range(3)}
    one = ident.bode_grid({"u0->y0": pairs["u0->y0"]}, tmp_path / "one.png", g)
    grid = ident.bode_grid(pairs, tmp_path / "grid.png", g, "u0->y0", fmin=0.5, fmax=40.0)
    h1, w1 = imread(one).shape[:2]
    h, w = imread(grid).shape[:2]
    assert (w, h) == (2 * w1, 3 * h1)
