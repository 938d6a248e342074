"""Synthetic motions: PSDs against closed forms, seeds, the spec parser, IEEE 693 matching."""

import numpy as np
import pytest
from scipy import signal

from vlab.errors import InputError
from vlab.motion import (band_limited_white_noise, clough_penzien, ieee693, kanai_tajimi,
                         load_motion, parse_synthetic, response_spectrum)
from vlab.motion.synthetic import jennings_envelope

G = 9.80665


# --------------------------------------------------------------- closed-form densities
def kt_two_sided(w, s0, wg, zg):
    """Kanai–Tajimi (1960) density, written here from the textbook formula."""
    num = wg ** 4 + 4 * zg ** 2 * wg ** 2 * w ** 2
    return s0 * num / ((wg ** 2 - w ** 2) ** 2 + 4 * zg ** 2 * wg ** 2 * w ** 2)


def cp_two_sided(w, s0, wg, zg, wf, zf):
    hp = w ** 4 / ((wf ** 2 - w ** 2) ** 2 + 4 * zf ** 2 * wf ** 2 * w ** 2)
    return kt_two_sided(w, s0, wg, zg) * hp


def one_sided_sampled(S, f, dt):
    """One-sided PSD per Hz of the process sampled every dt: 4π Σ_k S(2πf + k·2π/dt)."""
    ws = 2 * np.pi / dt
    return 4 * np.pi * sum(S(2 * np.pi * f + k * ws) for k in range(-400, 401))


def band_ratios(f, measured, expected, bands):
    """Mean measured / mean expected density in each band (f_lo, f_hi), Hz."""
    out = []
    for lo, hi in bands:
        sel = (f >= lo) & (f < hi)
        out.append(measured[sel].mean() / expected[sel].mean())
    return np.array(out)


BANDS = [(0.2, 0.4), (0.4, 1), (1, 2), (2, 3), (3, 5), (5, 10), (10, 20), (20, 45)]


def test_kanai_tajimi_psd_matches_closed_form():
    # 8 × 400 s in 10 s Welch segments: the per-bin scatter is ≈ 4 %, no band has < 2 bins
    dt, s0, wg, zg = 0.01, 0.02, 15.6, 0.6
    psd, var = [], []
    for seed in range(8):
        m = kanai_tajimi(duration=400, dt=dt, envelope=None, s0=s0, seed=seed)
        f, p = signal.welch(m.acc, fs=1 / dt, nperseg=1024)
        psd.append(p)
        var.append(np.var(m.acc))
    expected = one_sided_sampled(lambda w: kt_two_sided(w, s0, wg, zg), f, dt)
    r = band_ratios(f, np.mean(psd, axis=0), expected, BANDS)
    assert np.all(np.abs(r - 1) < 0.06), r
    # the shape is really tested: the density falls by > 10× from the soil peak to 20–45 Hz
    assert expected[(f >= 20) & (f < 45)].mean() < 0.1 * expected[(f >= 2) & (f < 3)].mean()
    # the variance of the stationary process: π S0 ω_g (1 + 4ζ²) / (2ζ)
    assert np.mean(var) == pytest.approx(np.pi * s0 * wg * (1 + 4 * zg ** 2) / (2 * zg), rel=0.05)


def test_clough_penzien_psd_matches_closed_form_and_kills_low_frequencies():
    # 8 × 400 s in 41 s segments (per-bin scatter ≈ 8 %); below 0.2 Hz the steep f⁴ rise
    # biases Welch's estimate upwards through the window's leakage, so bands start there
    dt, s0 = 0.01, 0.02
    wg, zg, wf, zf = 15.6, 0.6, 1.56, 0.6
    psd = []
    for seed in range(8):
        m = clough_penzien(duration=400, dt=dt, envelope=None, s0=s0, seed=seed)
        f, p = signal.welch(m.acc, fs=1 / dt, nperseg=4096)
        psd.append(p)
    expected = one_sided_sampled(lambda w: cp_two_sided(w, s0, wg, zg, wf, zf), f, dt)
    r = band_ratios(f, np.mean(psd, axis=0), expected, BANDS)
    assert np.all(np.abs(r - 1) < 0.10), r
    # the Kanai–Tajimi motion drifts, the Clough–Penzien one does not
    kt = kanai_tajimi(duration=60, seed=1)
    cp = clough_penzien(duration=60, seed=1)
    assert np.max(np.abs(cp.displacement())) < 0.2 * np.max(np.abs(kt.displacement()))


def test_band_limited_white_noise_is_flat_in_band_and_empty_outside():
    m = band_limited_white_noise(duration=100, dt=0.005, f_low=1.0, f_high=20.0, rms_g=0.1,
                                 taper=0.0, seed=5)
    assert np.sqrt(np.mean(m.acc ** 2)) == pytest.approx(0.1 * G, rel=1e-12)
    X = np.abs(np.fft.rfft(m.acc))
    f = np.fft.rfftfreq(len(m), m.dt)
    inband = (f >= 1.0) & (f <= 20.0)
    assert np.max(X[~inband]) < 1e-9 * np.max(X)
    # flat: the mean power in four sub-bands agrees within sampling scatter
    bands = [np.mean(X[(f >= a) & (f < b)] ** 2) for a, b in ((1, 5), (5, 10), (10, 15), (15, 20))]
    assert max(bands) / min(bands) < 1.2
    p = band_limited_white_noise(duration=20, pga_g=0.3, seed=5)
    assert p.pga_g == pytest.approx(0.3)
    assert p.acc[0] == 0.0 and abs(p.acc[-1]) < 1e-12     # tapered ends
    with pytest.raises(InputError, match="not both"):
        band_limited_white_noise(rms_g=0.1, pga_g=0.2)
    with pytest.raises(InputError, match="f_high"):
        band_limited_white_noise(dt=0.01, f_high=60.0)


def test_jennings_envelope_values():
    t = np.array([0.0, 1.0, 2.0, 5.0, 10.0, 12.0])
    e = jennings_envelope(t, 2.0, 10.0, 0.5)
    np.testing.assert_allclose(e, [0.0, 0.25, 1.0, 1.0, 1.0, np.exp(-1.0)])
    with pytest.raises(InputError, match="t2"):
        jennings_envelope(t, 5.0, 2.0, 0.5)


@pytest.mark.parametrize("gen", [kanai_tajimi, clough_penzien, band_limited_white_noise])
def test_generators_are_seeded(gen):
    a = gen(duration=5.0, seed=11).acc
    np.testing.assert_array_equal(a, gen(duration=5.0, seed=11).acc)
    assert not np.allclose(a, gen(duration=5.0, seed=12).acc)


def test_kanai_tajimi_envelope_and_pga():
    m = kanai_tajimi(duration=20.0, dt=0.005, pga_g=0.4, seed=2)
    assert m.pga_g == pytest.approx(0.4)
    assert len(m) == 4001 and m.dt == 0.005
    assert m.acc[0] == 0.0                                  # the envelope starts at zero
    early = np.max(np.abs(m.acc[m.time < 0.5]))
    assert early < 0.1 * m.pga


# ----------------------------------------------------------------------------- parser
def test_parse_synthetic_keys_and_seed_override():
    a = parse_synthetic("synthetic:kanai-tajimi?duration=5&pga_g=0.2", seed=3)
    b = kanai_tajimi(duration=5, pga_g=0.2, seed=3)
    np.testing.assert_array_equal(a.acc, b.acc)
    assert "seed=3" in a.name
    c = parse_synthetic("synthetic:kanai-tajimi?duration=5&seed=9", seed=3)     # query wins
    np.testing.assert_array_equal(c.acc, kanai_tajimi(duration=5, seed=9).acc)
    d = load_motion("synthetic:clough-penzien?duration=5&t1=0.5&t2=3&c=1&omega_f=2")
    np.testing.assert_array_equal(
        d.acc, clough_penzien(duration=5, envelope=(0.5, 3.0, 1.0), omega_f=2.0, seed=0).acc)
    e = parse_synthetic("synthetic:white-noise?duration=4&f_high=10&rms_g=0.02", seed=None)
    assert np.sqrt(np.mean(e.acc ** 2)) == pytest.approx(0.02 * G)


@pytest.mark.parametrize("spec,needles", [
    ("synthetic:bogus", ["'bogus'", "kanai-tajimi", "clough-penzien", "white-noise", "ieee693"]),
    ("synthetic:kanai-tajimi?omega=3", ["'omega'", "omega_g", "zeta_g", "duration"]),
    ("synthetic:white-noise?f_high=abc", ["f_high", "'abc'", "not a number"]),
    ("synthetic:ieee693?level=extreme", ["level", "'extreme'", "high", "moderate", "performance"]),
    ("synthetic:kanai-tajimi?duration", ["'duration'", "key=value"]),
    ("synthetic:kanai-tajimi?dt=0.01&dt=0.02", ["'dt'", "twice"]),
    ("synthetic:kanai-tajimi?seed=1.5", ["seed", "whole number"]),
    ("synthetic:kanai-tajimi?duration=-3", ["duration", "-3"]),
    ("synthetic:kanai-tajimi?envelope=boxcar", ["envelope", "jennings", "none"]),
])
def test_parse_synthetic_errors(spec, needles):
    with pytest.raises(InputError) as ei:
        parse_synthetic(spec)
    msg = str(ei.value)
    assert "\n" not in msg
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"


# --------------------------------------------------------------------------- IEEE 693
def rrs_high_2pct(f):
    """IEEE 693-2005 High level at 2 % damping, from LABS.md."""
    beta = (3.21 - 0.68 * np.log(2.0)) / 2.1156
    return np.where(f < 1.1, 1.144 * beta * f,
                    np.where(f < 8, 1.25 * beta,
                             np.where(f < 33, (13.2 * beta - 5.28) / f - 0.4 * beta + 0.66, 0.5)))


@pytest.fixture(scope="module")
def ieee_high():
    return ieee693(level="high", damping=0.02, seed=0)


def test_ieee693_envelops_the_rrs(ieee_high):
    m = ieee_high
    f = np.geomspace(1.0, 33.0, 600)
    ratio = response_spectrum(m.acc, m.dt, f, 0.02) / G / rrs_high_2pct(f)
    assert ratio.min() >= 0.90, ratio.min()
    assert ratio.max() <= 1.35, ratio.max()


def test_ieee693_pga_strong_part_and_baseline(ieee_high):
    m = ieee_high
    assert m.pga_g == pytest.approx(0.5, rel=0.05)           # ZPA of the High level
    assert m.bracketed_duration(0.25) >= 20.0
    assert m.significant_duration(0.05, 0.95) >= 20.0
    assert abs(m.velocity()[-1]) < 1e-6 and abs(m.displacement()[-1]) < 1e-6
    np.testing.assert_array_equal(load_motion("synthetic:ieee693").acc, m.acc)


@pytest.mark.slow
@pytest.mark.parametrize("level,zpa,seed", [("moderate", 0.25, 1), ("performance", 1.0, 2)])
def test_ieee693_other_levels_and_seeds(level, zpa, seed):
    m = ieee693(level=level, seed=seed)
    f = np.geomspace(1.0, 33.0, 400)
    ratio = response_spectrum(m.acc, m.dt, f, 0.02) / G / (zpa / 0.5 * rrs_high_2pct(f))
    assert ratio.min() >= 0.90
    assert m.pga_g == pytest.approx(zpa, rel=0.05)
    assert not np.allclose(m.acc / zpa, ieee693(level="high", seed=seed + 1).acc / 0.5)
