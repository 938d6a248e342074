"""vlab.table_fidelity against closed forms: a known band, a known delay, a known gain."""

import numpy as np
import pytest

from vlab.identification import band_limited_noise
from vlab.table_fidelity import band_tracking, motion_band, spectrum_ratio, table_fidelity

DT = 1e-3


def _noise(f_lo, f_hi, seconds=20.0, seed=1):
    return band_limited_noise(int(seconds / DT), DT, f_hi, rms=1.0, f_lo=f_lo, seed=seed)


def test_the_band_of_flat_noise_is_its_own_band_cut_at_one_and_95_per_cent():
    """Flat 1–21 Hz noise: 1 % of its energy lies below 1.2 Hz, 95 % below 20 Hz (to the
    0.05 Hz periodogram step and the noise's random spread: 0.3 Hz)."""
    lo, hi = motion_band(_noise(1.0, 21.0), DT)
    assert lo == pytest.approx(1.2, abs=0.3)
    assert hi == pytest.approx(20.0, abs=0.3)


def test_a_delayed_copy_shows_its_delay_and_a_scaled_one_its_gain():
    """5 ms late: delay 5 ms (to 0.05 ms: the cross-correlation's parabola), RMS error
    2·sin(π f τ) averaged over the band with the zero-phase low-pass's power weight
    1/(1 + (f/f_c)⁸)² (to 3 %: the noise's random spectrum); 1.1×: RMS error 10 % and every spectrum ratio 1.1
    (the spectra are linear in the record: to round-off)."""
    a = _noise(0.5, 20.0)
    late = np.r_[np.zeros(5), a[:-5]]
    b = band_tracking(late, a, DT, 20.0)
    assert b["delay_ms"] == pytest.approx(5.0, abs=0.05)
    f = np.linspace(0.5, 20.0, 2000)
    w = 1.0 / (1.0 + (f / 20.0) ** 8) ** 2
    expected = 100 * np.sqrt(np.sum(w * (2 * np.sin(np.pi * f * 5e-3)) ** 2) / np.sum(w))
    assert b["rms_error_pct"] == pytest.approx(expected, rel=0.03)
    g = band_tracking(1.1 * a, a, DT, 20.0)
    assert g["rms_error_pct"] == pytest.approx(10.0, abs=1e-6)
    assert g["peak_error_pct"] == pytest.approx(10.0, abs=1e-6)
    s = spectrum_ratio(1.1 * a, a, DT, (0.5, 20.0))
    assert s["min"] == pytest.approx(1.1, abs=1e-4) and s["max"] == pytest.approx(1.1, abs=1e-4)


def test_noise_above_the_band_is_not_a_tracking_error():
    """White noise at 100–400 Hz added to a 0.5–20 Hz record: under 0.5 % in the band
    (the 4th-order low-pass at the band's top takes it down by > 40 dB), the whole of it
    unfiltered."""
    a = _noise(0.5, 20.0)
    m = a + 0.2 * _noise(100.0, 400.0, seed=9)
    b = band_tracking(m, a, DT, 20.0)
    assert b["rms_error_pct"] < 0.5
    assert b["unfiltered_rms_error_pct"] == pytest.approx(20.0, rel=0.02)


def test_the_report_entry_has_both_targets_and_the_spectrum_ratio():
    a = _noise(0.5, 20.0)
    e = table_fidelity(a, a, 1.2 * a, DT)
    assert e["vs_table_target"]["rms_error_pct"] == 0.0
    assert e["vs_target_motion"]["rms_error_pct"] == pytest.approx(100 / 6, rel=1e-3)
    assert e["spectrum_ratio"]["max"] == pytest.approx(1 / 1.2, abs=1e-3)


def test_a_run_stopped_in_its_first_steps_reports_no_table_fidelity():
    """An interlock after a few steps: the rehearsal's report simply has no table_fidelity."""
    import time

    import vlab

    class Slow:                         # overruns the loop's budget: stopped after 5 steps
        def step(self, t, target, measured):
            time.sleep(0.002)
            return target
    r = vlab.load_lab("jhu-4story").rehearse(duration=1, seed=1, compensator=Slow())
    assert r.status == "aborted" and r.record.n < 64
    assert "table_fidelity" not in r.report
    assert table_fidelity(np.zeros(10), np.zeros(10), np.zeros(10), 1e-3) is None


def test_a_computed_support_target_is_differentiated_without_lag():
    """following_support of a displacement target x = A sin(ωt): its central second difference is
    −ω²x to O((ωΔt)²) (here 4e-4 relative), with no shift (it is centred)."""
    from vlab.table_fidelity import following_support
    t = np.arange(1, 2001) * DT
    w = 2 * np.pi * 3.0
    x = 0.01 * np.sin(w * t)
    measured, target, follows_motion = following_support(np.zeros_like(t), x, DT,
                                                         target_is_displacement=True)
    assert not follows_motion and len(target) == len(t) + 1
    exact = -w ** 2 * np.r_[0.0, x]
    assert np.max(np.abs(target[1:-1] - exact[1:-1])) < 4e-4 * w ** 2 * 0.01 + 1e-12


@pytest.mark.parametrize("lab", ["berkeley-insulator", "ub-3story"])
def test_a_table_under_a_computed_support_is_judged_against_that_support(lab):
    """berkeley's and ub's tables follow the computed support (not the ground motion): the
    report's table fidelity says so and compares the accelerometer with that target, so its
    figures are those of a working table (berkeley ~19 %, ub ~2 % RMS over the band; asked
    under 40 %: before, the ground-motion reference and berkeley's LVDT read 101 % and 202 %)."""
    import vlab
    r = vlab.load_lab(lab).rehearse(duration=4, seed=1)
    tf = r.report["table_fidelity"]
    assert tf["target"] == "the computed support" and "vs_target_motion" not in tf
    assert tf["vs_table_target"]["rms_error_pct"] < 40
    assert 0.7 < tf["spectrum_ratio"]["min"] <= tf["spectrum_ratio"]["max"] < 1.4
    from vlab.report import format_report
    assert "vs the computed support;" in format_report(r.report)
