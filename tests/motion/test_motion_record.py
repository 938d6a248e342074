"""Motion: validation, scaling, time scaling, truncation, padding, resampling, baseline."""

import numpy as np
import pytest

from vlab.errors import InputError
from vlab.motion import Motion

G = 9.80665


def test_construction_and_properties():
    m = Motion("x", 0.01, [0.0, 1.0, -2.0, 0.5])
    assert m.pga == 2.0
    assert m.pga_g == pytest.approx(2.0 / G)
    assert m.duration == pytest.approx(0.03)
    np.testing.assert_allclose(m.time, [0.0, 0.01, 0.02, 0.03])
    assert len(m) == 4
    with pytest.raises(ValueError):
        m.acc[0] = 5.0                       # read-only: a Motion never changes
    assert m.summary() == {"name": "x", "pga_g": m.pga_g, "dt_s": 0.01, "duration_s": m.duration}
    assert Motion.from_g("x", 0.01, [0.0, 1.0]).acc[1] == G


@pytest.mark.parametrize("dt,acc,needle", [
    (0.0, [1.0], "time step"),
    (-0.01, [1.0], "time step"),
    (float("nan"), [1.0], "time step"),
    (0.01, [], "no samples"),
    (0.01, [[1.0, 2.0]], "one-dimensional"),
    (0.01, [1.0, float("inf")], "sample 1"),
])
def test_invalid_motion_rejected(dt, acc, needle):
    with pytest.raises(InputError, match=needle):
        Motion("bad", dt, acc)


def test_scaled_to_pga_keeps_shape():
    a = np.array([0.0, 1.0, -2.0, 0.5])
    m = Motion("x", 0.01, a).scaled_to_pga(0.5)
    assert m.pga == pytest.approx(0.5 * G, rel=1e-15)
    np.testing.assert_allclose(m.acc, a * (0.5 * G / 2.0), rtol=1e-15)
    np.testing.assert_allclose(Motion("x", 0.01, a).scaled(-3.0).acc, -3.0 * a)
    with pytest.raises(InputError, match="all zeros"):
        Motion("z", 0.01, [0.0, 0.0]).scaled_to_pga(0.3)
    for bad in (0.0, -1.0, "abc", float("inf")):
        with pytest.raises(InputError, match="PGA"):
            Motion("x", 0.01, a).scaled_to_pga(bad)


def test_time_scaling_multiplies_time_only():
    a = np.sin(np.arange(100) * 0.1)
    m = Motion("x", 0.01, a).time_scaled(np.sqrt(0.6))
    assert m.dt == pytest.approx(0.01 * np.sqrt(0.6))
    assert m.duration == pytest.approx(0.99 * np.sqrt(0.6))
    np.testing.assert_array_equal(m.acc, a)
    with pytest.raises(InputError, match="time scale"):
        Motion("x", 0.01, a).time_scaled(0.0)


def test_truncated_and_padded():
    m = Motion("x", 0.01, np.ones(101))            # 1 s
    t = m.truncated(0.5)
    assert len(t) == 51 and t.duration == pytest.approx(0.5)
    assert len(m.truncated(0.505)) == 51
    assert len(m.truncated(10.0)) == 101           # longer than the record: whole record
    p = m.padded(0.2)
    assert len(p) == 121 and np.all(p.acc[101:] == 0.0) and np.all(p.acc[:101] == 1.0)
    with pytest.raises(InputError):
        m.truncated(-1.0)
    with pytest.raises(InputError):
        m.padded(-0.1)


def test_velocity_and_displacement_exact_for_constant_acceleration():
    m = Motion("c", 0.01, np.full(201, 2.0))
    t = m.time
    np.testing.assert_allclose(m.velocity(), 2.0 * t, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(m.displacement(), t ** 2, rtol=1e-12, atol=1e-14)


def test_durations_of_a_constant_amplitude_record():
    m = Motion("c", 0.01, np.r_[np.zeros(100), np.ones(1001), np.zeros(100)])   # 1..11 s at 1
    assert m.bracketed_duration(0.25) == pytest.approx(10.0)
    assert m.significant_duration(0.05, 0.95) == pytest.approx(9.0, abs=0.02)
    assert m.arias_intensity() == pytest.approx(np.pi / (2 * G) * 10.0, rel=2e-3)


# ------------------------------------------------------------------------ resampling
def sine(dt, f, duration, phase=0.3):
    t = np.arange(int(round(duration / dt)) + 1) * dt
    return t, np.sin(2 * np.pi * f * t + phase)


@pytest.mark.parametrize("dt_new", [0.001, 0.002, 0.01 / 3.0, np.pi * 1e-3])
def test_upsampling_preserves_a_sine(dt_new):
    _, a = sine(0.01, 2.0, 10.0)
    m = Motion("s", 0.01, a).resampled(dt_new)
    assert m.dt == dt_new
    assert m.duration <= 10.0 + 1e-12 and m.duration > 10.0 - dt_new
    t = m.time
    inner = (t > 1.0) & (t < 9.0)                  # the ends see the record's edges
    np.testing.assert_allclose(m.acc[inner], np.sin(2 * np.pi * 2.0 * t[inner] + 0.3), atol=5e-4)


@pytest.mark.parametrize("dt_new", [0.02, 0.0213, 0.01 * np.sqrt(2)])   # 2 polyphase, 1 spline
def test_downsampling_keeps_the_band_and_removes_what_would_alias(dt_new):
    dt = 0.005
    t, low = sine(dt, 3.0, 40.0)
    high = np.sin(2 * np.pi * 40.0 * t)                # above the new Nyquist (≤ 35 Hz)
    m = Motion("s", dt, low + high).resampled(dt_new)
    tn = m.time
    inner = (tn > 2.0) & (tn < 38.0)
    expected = np.sin(2 * np.pi * 3.0 * tn + 0.3)
    err = m.acc[inner] - expected[inner]
    # without an anti-alias filter the 40 Hz sine would fold to ~10 Hz with amplitude 1
    assert np.sqrt(np.mean(err ** 2)) < 0.01
    assert np.max(np.abs(err)) < 0.03


def test_resampling_to_the_same_step_is_identity():
    _, a = sine(0.01, 2.0, 1.0)
    np.testing.assert_array_equal(Motion("s", 0.01, a).resampled(0.01).acc, a)


# --------------------------------------------------------------------- baseline correction
def test_baseline_correction_removes_drift_of_an_offset_record():
    dt = 0.01
    t = np.arange(3001) * dt                            # 30 s
    # a true motion whose displacement returns to zero: d = D sin²(πt/T) sin(2π t)
    T = t[-1]
    D = 0.05
    d_true = D * np.sin(np.pi * t / T) ** 2 * np.sin(2 * np.pi * t)
    a_true = np.gradient(np.gradient(d_true, dt), dt)
    m = Motion("o", dt, a_true + 0.02)                  # 0.02 m/s² offset: 9 m drift in 30 s
    assert abs(m.displacement()[-1]) > 5.0
    c = m.baseline_corrected()
    assert abs(c.velocity()[-1]) < 1e-10
    assert abs(c.displacement()[-1]) < 1e-10
    assert np.max(np.abs(c.displacement())) < 1.3 * D
