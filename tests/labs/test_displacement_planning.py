"""The displacement kind before lab time (vlab.labs.displacement.planning, .pure_delay) on
examples/two_actuator_frame: the predicted critical delay (both channels delayed alike) against
a bisection on the full simulation with the pure-delay actuators (``actuator.model=pure-delay``;
tests/bisection.py)."""

import sys
from pathlib import Path

import numpy as np
import pytest

from vlab.planning import stability_lab
from vlab.rehearsal import rehearse

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bisection import bisect_delay, grows, pulse  # noqa: E402

LAB = Path(__file__).resolve().parents[2] / "examples" / "two_actuator_frame" / "two_actuator_frame.toml"


def test_zero_pure_delay_is_the_ideal_loading():
    """actuator.model=pure-delay with 0 ms and noiseless sensors reproduces --ideal to the bit,
    and reports limits (its sensors are the channels' own: noisy by default)."""
    ideal = rehearse(str(LAB), duration=1.0, seed=1, ideal=True)
    pure = rehearse(str(LAB), duration=1.0, seed=1, compensator="none",
                    overrides={"actuator.model": "pure-delay", "sensors.lvdt_noise": 0.0,
                               "sensors.force_noise": 0.0, "channel.act2.force_noise": 0.0})
    assert pure.status == "completed" and set(pure.report["limits"]) == {"act1", "act2"}
    for k in ideal.record.columns:
        if k.startswith("hybrid."):
            np.testing.assert_array_equal(pure.record[k], ideal.record[k])


@pytest.mark.slow
def test_critical_delay_against_bisection_on_the_full_simulation(tmp_path):
    """Predicted 8.17 ms (1.64 Hz) against the delay at which the rehearsal with both actuators a
    pure delay late (a 10 ms pulse, 8 s) first grows near 1.6 Hz: six bisection steps in
    [0.5, 1.5] × the prediction (resolution 1.6 %), within 10 %. Measured: 8.235 ms, +0.8 %."""
    s = stability_lab(str(LAB), compensator="none")
    tau, f_cr = s["critical_delay_ms"], s["critical_frequency_hz"]
    motion = pulse(tmp_path / "pulse.csv", 8.0)
    found, lo, hi = bisect_delay(
        lambda d: grows(str(LAB), motion, {"actuator.model": "pure-delay", "actuator.delay_ms": d},
                        "hybrid.floor2.disp", f_cr, duration=8.0, window=(1.0, 6.0)), tau)
    print(f"two-actuator-frame: critical delay predicted {tau:.3f} ms ({f_cr:.2f} Hz), found "
          f"{found:.3f} ms [{lo:.3f}, {hi:.3f}]")
    assert found == pytest.approx(tau, rel=0.10)


@pytest.mark.slow
def test_identify_against_the_servo_loops_linearisation(tmp_path):
    """Both channels excited at once (independent noise, 1 mm RMS, 0–50 Hz, specimen on): the
    measured 2 × 2 matrix, command → LVDT, against servo_loop_frf at the identification's
    operating point — the specimen linearised at the channels' coordinates, the oil columns, the
    valves' orifices linearised about the spool and load statistics this excitation gives (spool
    RMS 0.19 and 0.17: K_c 7.4e-12 and 6.7e-12 m³/(s·Pa) against a leakage of 1e-12, flow
    gains 0.967 and 0.982), the spool lag, the P controllers and the loop's hold — over the band
    of the fit, 0.5–40 Hz (the whole structure's modes are 1.6–8.3 Hz).

    Diagonal: each channel within 10 % / 5°. Measured: act1 1.0 % / 0.6°, act2 0.5 % / 0.3°
    (at rest, the orifice without its pressure–flow term: 7.2 % / 3.0° and 2.6 % / 2.1°,
    2.5–3 % low already at 1 Hz).

    Cross terms (the coupling through the specimen), judged as MIMO identification is: the
    error of each off-diagonal term against the geometric mean of the two diagonal ones,
    ``|H_ij − M_ij| ≤ 0.1 sqrt(|M_ii| |M_jj|)`` (both channels in m/m, excited alike) — a
    relative error of a term that is ~0 means nothing. Measured: 0.011 and 0.012 (at rest:
    0.046 and 0.045). At 1 Hz, where the coupling is small (0.017 and 0.015 measured), the rest
    linearisation gave 0.0026, "5 × off": the pressure–flow term is what couples the channels
    at low frequency (a valve whose flow gives way under load lets the other actuator push its
    piston through the specimen); at the operating point the model gives 0.014 and 0.013."""
    import csv

    from vlab.labs import get_preset
    from vlab.labs.displacement.planning import IDENT_BAND_HZ, IDENT_RMS_M, servo_loop_frf
    from vlab.params import ParamSet
    from vlab.planning import identify_lab
    pre = get_preset(str(LAB))
    lab, p = pre.kind, ParamSet(pre.params)
    res = lab.identify(p)
    lo, hi = res["fit_band_hz"]
    assert (lo, hi) == (0.5, 40.0)
    assert res["excitation"]["rms_m"] == IDENT_RMS_M
    exc = (IDENT_RMS_M, *res["excitation"]["band_hz"])
    assert exc[1:] == IDENT_BAND_HZ
    chans = lab.ACTUATORS
    f = res["pairs"][f"{chans[0]}.command->{chans[0]}.lvdt"].band(lo, hi).freq_hz
    op = {}
    model = servo_loop_frf(lab, p, f, exc, op)
    ref = np.sqrt(np.abs(model[:, 0, 0]) * np.abs(model[:, 1, 1]))
    for i, a in enumerate(chans):
        for j, b in enumerate(chans):
            h = res["pairs"][f"{a}.command->{b}.lvdt"].band(lo, hi).H
            if i == j:
                r = h / model[:, i, i]
                mag, ph = np.max(np.abs(np.abs(r) - 1)), np.max(np.abs(np.angle(r, deg=True)))
                print(f"two-actuator-frame {a}: |H| within {100 * mag:.2f} %, phase {ph:.2f} deg")
                assert mag < 0.10 and ph < 5.0
            else:
                e = float(np.max(np.abs(h - model[:, j, i]) / ref))
                print(f"two-actuator-frame {a} -> {b}: error / geometric mean of the diagonal "
                      f"{e:.4f}")
                assert e < 0.10
    print(f"operating point: {op}")
    out = identify_lab(str(LAB), tmp_path)
    with open(out["files"]["frf"]) as fh:
        header = next(csv.reader(fh))
    assert len(header) == 1 + 3 * 4 and "act1.command->act2.lvdt.magnitude" in header
    assert "specimen on" in out["assumptions"]
