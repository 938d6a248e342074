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
    """actuator.model=pure-delay with 0 ms reproduces --ideal to the bit, and reports limits."""
    ideal = rehearse(str(LAB), duration=1.0, seed=1, ideal=True)
    pure = rehearse(str(LAB), duration=1.0, seed=1, overrides={"actuator.model": "pure-delay"})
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
