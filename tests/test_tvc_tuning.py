"""TVC tuning at commissioning (vlab/loading/tvc_tuning.py) against independent truth.

The truth is a table whose discrete response is known exactly: a valve of
velocity gain K and lag τ_v feeding an oil column (ω_h, ζ_h) under the
platform, discretised with a zero-order hold (what MuJoCo and the loop do to
it, without their nonlinearities). The loop algebra of :func:`closed_loop` is
checked against the :class:`~vlab.loading.tvc.ThreeVariableController`
stepped on that table in the time domain (steady-state sine, exact DFT bin):
a linear identity, so 1e-6 relative (the transient after 6 s of a damped loop
is below that). The model fit recovers the table's parameters from its
response (2 % on K_q and f_h, 5 % on ζ_h, 10 % on the lag: the fit model is
the generating one, but continuous, and the ZOH's half step is only
approximately a delay).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from vlab.loading.hydraulics import HydraulicActuatorSpec
from vlab.loading.tvc import TableController, TVCSettings, ThreeVariableController
from vlab.loading.servo import TableServoSettings
from vlab.loading import tvc_tuning as tt

DT = 1e-3
K, TV, FH, ZETA = 0.08, 0.0015, 57.0, 0.04


def _table(k=K, tv=TV, fh=FH, zeta=ZETA, dt=DT):
    """ZOH state space of the table: states (valve velocity, valve position, x, v); outputs x, a."""
    w = 2 * math.pi * fh
    a = np.array([[-1 / tv, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, w * w, -w * w, -2 * zeta * w]])
    b = np.array([[k / tv], [0], [0], [0]])
    c = np.array([[0, 0, 1, 0], [0, w * w, -w * w, -2 * zeta * w]])
    ad, bd, cd, _, _ = signal.cont2discrete((a, b, c, np.zeros((2, 1))), dt, method="zoh")
    return ad, bd, cd


def _frf(f, **kw) -> tt.TableFRF:
    """The table's response as the loop records it: y[n] (after step n) over u[n]."""
    ad, bd, cd = _table(**kw)
    h = []
    for fi in f:
        z = np.exp(2j * math.pi * fi * DT)
        h.append(z * cd @ np.linalg.solve(z * np.eye(4) - ad, bd))
    h = np.array(h)[:, :, 0]
    return tt.TableFRF(np.asarray(f, float), h[:, 0], h[:, 1], DT)


def _spec() -> HydraulicActuatorSpec:
    return HydraulicActuatorSpec(piston_area_m2=7e-3, oil_volume_m3=2.5e-3, bulk_modulus_pa=1.4e9,
                                 supply_pressure_pa=21e6, rated_flow_m3_s=K * 7e-3 * 10,
                                 stroke_m=0.15, valve_time_constant_s=TV, leakage_m3_s_pa=0.0)


def _simulate(settings: TVCSettings, f: float, amplitude: float = 1e-4,
              displacement: bool = False) -> complex:
    """The controller on the table, a sine command: the table acceleration over the reference's
    (``displacement``: the table displacement over the reference)."""
    ad, bd, cd = _table()
    ctl = ThreeVariableController(settings, _spec(), DT)
    n_period = int(round(1.0 / DT))
    n = 6 * n_period
    x_state = np.zeros(4)
    y = np.zeros(2)
    acc, ref = np.zeros(n), np.zeros(n)
    w = 2 * math.pi * f
    for k in range(n):
        r = amplitude * math.sin(w * (k + 1) * DT)          # due at the end of the step
        u = ctl.step(r, y[0], y[1], 0.0)
        x_state = ad @ x_state + bd[:, 0] * u
        y = cd @ x_state
        acc[k], ref[k] = (y[0], r) if displacement else (y[1], -w * w * r)
    a, r = acc[-n_period:], ref[-n_period:]
    return np.fft.rfft(a)[int(round(f))] / np.fft.rfft(r)[int(round(f))]


@pytest.mark.parametrize("settings", [
    TVCSettings(kd=600.0, ka=0.03, kvf=1 / K, kaf=0.016),
    TVCSettings(kd=300.0, kv=2.0, ka=0.03, kvf=0.9 / K, kaf=0.01, velocity_crossover_hz=8.0),
])
def test_closed_loop_is_the_controller_on_the_table(settings):
    freqs = [3.0, 17.0, 41.0, 90.0]
    assert tt._model_stable((K, 0.0, TV, FH, ZETA), settings, DT)
    predicted, _ = tt.closed_loop(_frf(freqs), settings)
    for f, t in zip(freqs, predicted):
        got = _simulate(settings, f)
        assert abs(got - t) <= 1e-6 * abs(t), (f, got, t)


def test_the_displacement_loop_is_the_controller_on_the_table():
    # what a table compensator is given under TVC: x/x_ref, the same linear identity
    settings = TVCSettings(kd=600.0, ka=0.03, kvf=1 / K, kaf=0.016)
    freqs = [3.0, 17.0, 41.0]
    predicted = tt.displacement_loop(_frf(freqs), settings).H
    for f, t in zip(freqs, predicted):
        got = _simulate(settings, f, displacement=True)
        assert abs(got - t) <= 1e-6 * abs(t), (f, got, t)


def test_the_fit_recovers_the_table():
    f = np.arange(1, 1601) * (200.0 / 1600)
    k, tau, tv, fh, zeta, err = tt.fit_table_model(_frf(f))
    assert k == pytest.approx(K, rel=0.02)
    assert fh == pytest.approx(FH, rel=0.02)
    assert zeta == pytest.approx(ZETA, rel=0.05)
    assert tv + tau == pytest.approx(TV, rel=0.1)     # the ZOH's half step booked apart
    assert err < 2.0


def test_the_tuned_loop_tracks_on_the_table_as_predicted():
    f = np.arange(1, 1601) * (200.0 / 1600)
    tuning = tt.tune(_frf(f), (0.5, 30.0))
    assert tuning.peak_sensitivity <= tt.MAX_SENSITIVITY
    assert tuning.candidates > 0
    # about the valve's inverse gain (the displacement feedback supplies the rest at low frequency)
    assert tuning.settings.kvf == pytest.approx(1 / K, rel=0.2)
    # (a 57 Hz oil column with 4 % damping under a 30 Hz band: a few per cent remain)
    assert tuning.predicted_rms_error_pct < 10.0
    # the controller itself on the table: what the tuning predicted
    for fq in (5.0, 20.0):
        i = int(np.argmin(abs(f - fq)))
        t_pred = tt.closed_loop(_frf(f), tuning.settings)[0][i]
        assert abs(_simulate(tuning.settings, fq) - t_pred) <= 1e-6 * abs(t_pred)
        assert abs(t_pred - 1) < 0.1
    rep = tuning.report()
    assert rep["identified"]["oil_column_hz"] == pytest.approx(FH, rel=0.02)
    assert set(rep["gains"]) >= {"kd_v_m", "kv_v_s_m", "ka_v_s2_m", "kvf_v_s_m", "kaf_v_s2_m"}


def test_the_stability_check_is_the_loop_on_the_table():
    """Without acceleration feedback K_d = 600 V/m destabilises the oil column; the check says so."""
    bad, good = TVCSettings(kd=600.0, kvf=1 / K), TVCSettings(kd=600.0, ka=0.03, kvf=1 / K)
    assert not tt._model_stable((K, 0.0, TV, FH, ZETA), bad, DT)
    assert tt._model_stable((K, 0.0, TV, FH, ZETA), good, DT)
    ad, bd, cd = _table()
    for s, grows in ((bad, True), (good, False)):
        ctl = ThreeVariableController(s, _spec(), DT)
        x, y, peak = np.zeros(4), np.zeros(2), []
        for k in range(4000):
            u = ctl.step(1e-6 if k == 0 else 0.0, y[0], y[1], 0.0)
            x = ad @ x + bd[:, 0] * u
            y = cd @ x
            peak.append(abs(y[1]))
        assert (max(peak[-500:]) > max(peak[:500])) == grows


def test_a_table_no_gains_hold_is_refused():
    """A valve wired the wrong way round (the commissioning's classic); a table no gains hold."""
    f = np.arange(1, 1601) * (200.0 / 1600)
    frf = _frf(f)
    with pytest.raises(ValueError, match="check the valve's polarity"):
        tt.tune(tt.TableFRF(f, -frf.h_x, -frf.h_a, DT), (0.5, 30.0))
    # a table the model does not describe: its stability would be checked on a wrong model
    late = np.exp(-2j * math.pi * f * 0.04) * (1 + 0.8 * np.sin(f / 3))
    with pytest.raises(ValueError, match="not one a valve on an oil column describes"):
        tt.tune(tt.TableFRF(f, frf.h_x * late, frf.h_a * late, DT), (0.5, 30.0))
    # one no gains hold: an oil column with 5 % negative damping (an active specimen) behind
    # 2 ms more of delay, where acceleration feedback comes too late to damp it
    frf = _frf(f, zeta=-0.05)
    late = np.exp(-2j * math.pi * f * 0.002)
    with pytest.raises(ValueError, match="no TVC gains hold the identified table"):
        tt.tune(tt.TableFRF(f, frf.h_x * late, frf.h_a * late, DT), (0.5, 30.0))


def test_table_frf_is_the_periodic_estimate_of_one_motion():
    """Noise-free periodic records: the estimate equals the exact response (LVDT low, accelerometer high).

    Each sensor's own band exactly (1e-6); the other derived by (jω)² within 1e-3 up to
    100 Hz, 2 % at 200 Hz (the held input's harmonics above Nyquist alias differently into
    the sampled displacement and acceleration: 1e-4 at 10 Hz, 1.2 % at 200 Hz here).
    """
    ad, bd, cd = _table()
    period = 2048
    from vlab import identification
    u = np.tile(identification.band_limited_noise(period, DT, 200.0, 0.3, seed=1), 3)
    s, y = np.zeros(4), np.zeros((u.size, 2))
    for k in range(u.size):
        s = ad @ s + bd[:, 0] * u[k]
        y[k] = cd @ s
    frf = tt.table_frf(u, y[:, 0], y[:, 1], period, DT, 200.0)
    exact = _frf(frf.freq_hz)
    low = frf.freq_hz < tt.SENSOR_CROSSOVER_HZ
    assert np.allclose(frf.h_x[low], exact.h_x[low], rtol=1e-6, atol=0)
    assert np.allclose(frf.h_a[~low], exact.h_a[~low], rtol=1e-6, atol=0)
    mid = frf.freq_hz <= 100.0
    assert np.allclose(frf.h_a[mid], exact.h_a[mid], rtol=1e-3, atol=0)
    assert np.allclose(frf.h_x[mid], exact.h_x[mid], rtol=1e-3, atol=0)
    assert np.allclose(frf.h_x, exact.h_x, rtol=2e-2, atol=0)


def test_the_table_controller_runs_pid_as_the_servo_and_tvc_as_tvc():
    from vlab.loading.servo import TableServo
    spec = _spec()
    pid = TableServoSettings(kp=1000.0, velocity_feedforward=0.5, dp_gain=6e-5)
    tvc = TVCSettings(kd=600.0, ka=0.02, kvf=1 / K, kaf=0.016)
    a, b = TableController("pid", pid, None, spec, DT), TableServo(pid, spec, DT)
    c, d = TableController("tvc", pid, tvc, spec, DT), ThreeVariableController(tvc, spec, DT)
    rng = np.random.default_rng(0)
    for _ in range(50):
        x, v, xm, am, f = rng.normal(size=5) * (1e-3, 1e-2, 1e-3, 1.0, 100.0)
        assert a.step(x, v, xm, am, f) == b.step(x, v, xm, f)
        assert c.step(x, v, xm, am, f) == d.step(x, xm, am, f)
    with pytest.raises(ValueError, match="table.control"):
        TableController("bogus", pid, tvc, spec, DT)
