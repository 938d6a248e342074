"""The compiled SDOF peaks equal scipy.signal.lfilter's, bit for bit."""

import numpy as np
import pytest
from scipy import signal

from vlab.motion.spectrum import _sdof_peaks_kernel, sdof_filters, sdof_peaks


@pytest.mark.parametrize("dt,zeta", [(0.005, 0.02), (0.001, 0.05), (0.01, 0.0)])
def test_sdof_peaks_are_lfilters_to_the_bit(dt, zeta):
    rng = np.random.default_rng(5)
    f = np.geomspace(0.3, 50.0, 97)
    b, a, zi = sdof_filters(f, dt, zeta)
    x = rng.standard_normal(3000) * np.linspace(0.0, 2.0, 3000) + 0.3   # x[0] ≠ 0: zi matters
    want = np.array([np.max(np.abs(signal.lfilter(b[i], a[i], x, zi=zi[i] * x[0])[0]))
                     for i in range(f.size)])
    for run in (sdof_peaks, _sdof_peaks_kernel):
        got = np.empty(f.size)
        run(b, a, zi, x, got)
        assert np.array_equal(got, want)
    got = np.empty(3)                                   # the interpreted source, a few oscillators
    _sdof_peaks_kernel.py_func(b[::40], a[::40], zi[::40], x[:500], got)
    assert np.array_equal(got, [np.max(np.abs(signal.lfilter(b[i], a[i], x[:500],
                                                             zi=zi[i] * x[0])[0]))
                                for i in range(0, f.size, 40)])


def test_sdof_peaks_propagate_a_nan():
    b, a, zi = sdof_filters([1.0, 5.0], 0.01, 0.05)
    x = np.ones(200)
    x[50] = np.nan
    got = np.zeros(2)
    _sdof_peaks_kernel(b, a, zi, x, got)
    assert np.all(np.isnan(got))
