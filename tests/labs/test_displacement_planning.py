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
    """Both channels excited at once (independent noise, specimen on): each channel's measured
    loop, command → its LVDT, against servo_loop_frf — the specimen linearised at the channels'
    coordinates, the oil columns, the valves' flow linearised at zero load, the spool lag, the P
    controllers and the loop's hold — within 10 % / 5° over 0.5–40 Hz (the band of the fit; the
    whole structure's modes are 1.6–8.3 Hz). Measured: act1 7.2 % / 3.0° (at 39 Hz; 2.5–3 % low
    already at 1 Hz), act2 2.6 % / 2.1°. The cross terms (coupling through the specimen, gain
    < 0.18) are written (frf.csv, the Bode grid) but not checked against the model: at low
    frequency, where they are ≈ 0.003, the measured ones are up to 5 × the model's — the
    valves' pressure–flow term, zero in the zero-load linearisation, is not zero while the spool
    moves under load."""
    import csv

    from vlab.labs import get_preset
    from vlab.labs.displacement.planning import servo_loop_frf
    from vlab.params import ParamSet
    from vlab.planning import identify_lab
    pre = get_preset(str(LAB))
    lab, p = pre.kind, ParamSet(pre.params)
    res = lab.identify(p)
    lo, hi = res["fit_band_hz"]
    assert (lo, hi) == (0.5, 40.0)
    for i, ch in enumerate(lab.ACTUATORS):
        band = res["pairs"][f"{ch}.command->{ch}.lvdt"].band(lo, hi)
        r = band.H / servo_loop_frf(lab, p, band.freq_hz)[:, i, i]
        mag, ph = np.max(np.abs(np.abs(r) - 1)), np.max(np.abs(np.angle(r, deg=True)))
        print(f"two-actuator-frame {ch}: |H| within {100 * mag:.2f} %, phase {ph:.2f} deg")
        assert mag < 0.10 and ph < 5.0
    out = identify_lab(str(LAB), tmp_path)
    with open(out["files"]["frf"]) as fh:
        header = next(csv.reader(fh))
    assert len(header) == 1 + 3 * 4 and "act1.command->act2.lvdt.magnitude" in header
    assert "specimen on" in out["assumptions"]
