"""Delay and error measures against signals of known delay and error."""

import numpy as np
import pytest
from scipy import signal

from vlab import metrics


@pytest.mark.parametrize("delay_steps", [1, 4, 12, 40])
def test_delay_of_a_low_frequency_record_is_unbiased(delay_steps):
    # an earthquake-like record: band 0.3–3 Hz, dominated by its lowest frequencies
    rng = np.random.default_rng(0)
    b, a = signal.butter(2, [0.3, 3.0], btype="band", fs=1000)
    x = signal.lfilter(b, a, rng.standard_normal(20000))
    y = np.r_[np.zeros(delay_steps), x[:-delay_steps]]
    assert metrics.delay_by_xcorr(x, y, 1e-3) == pytest.approx(delay_steps * 1e-3, abs=2e-5)
    assert metrics.delay_by_xcorr(y, x, 1e-3) == pytest.approx(-delay_steps * 1e-3, abs=2e-5)


def test_subsample_delay_is_interpolated():
    t = np.arange(0, 10, 1e-3)
    x = np.sin(2 * np.pi * 1.3 * t) + 0.5 * np.sin(2 * np.pi * 3.1 * t)
    y = np.sin(2 * np.pi * 1.3 * (t - 2.5e-3)) + 0.5 * np.sin(2 * np.pi * 3.1 * (t - 2.5e-3))
    assert metrics.delay_by_xcorr(x, y, 1e-3) == pytest.approx(2.5e-3, abs=1e-4)


@pytest.mark.parametrize("scale", [1.0, 1.0 + 1e-13, 1.0 - 1e-13])
def test_a_tie_between_two_lags_goes_to_the_positive_one_whatever_the_rounding(scale):
    # measured = −target of a cosine of whole periods: its correlation at ±half a period is the
    # same sum term by term, so only rounding (here a 1e-13 change of scale) could decide it
    period = 20
    t = np.arange(50 * period)
    x = np.cos(2 * np.pi * t / period)
    y = -scale * x
    for a, b in ((x, y), (y, x)):
        assert metrics.delay_by_xcorr(a, b, 1e-3, max_delay_s=0.015) == pytest.approx(10e-3,
                                                                                       abs=1e-5)


def test_rms_and_peak_errors_follow_their_definitions():
    ref = np.array([1.0, -2.0, 1.0, 0.0])
    res = 1.1 * ref
    assert metrics.rms_error_pct(res, ref) == pytest.approx(10.0)
    assert metrics.peak_error_pct(res, ref) == pytest.approx(10.0)
    assert metrics.peak_error_pct(-ref, ref) == 0.0  # peaks of |x| only
    assert metrics.rms_error_pct(ref, np.zeros(4)) == 0.0
