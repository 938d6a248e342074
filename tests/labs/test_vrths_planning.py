"""vrths-benchmark before lab time: the predicted critical delay (Case 1) against a bisection on
the full simulation with the pure-delay actuator (``actuator.model=pure-delay``;
tests/bisection.py). tests/test_planning.py checks the prediction itself (14.6 ms, LABS.md) and
a run at 0.8 and 1.2 × it; this finds where the full simulation turns."""

import sys
from pathlib import Path

import pytest

from vlab.planning import stability_lab

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bisection import bisect_delay, grows, pulse  # noqa: E402


@pytest.mark.slow
def test_critical_delay_against_bisection_on_the_full_simulation(tmp_path):
    """Predicted 14.64 ms (3.59 Hz) against the delay at which the uncompensated rehearsal with
    the pure-delay actuator (a 10 ms pulse, 8 s: the crossing is slow) first grows near 3.6 Hz:
    six bisection steps in [0.5, 1.5] × the prediction (resolution 1.6 %), within 10 %.
    Measured: 15.44 ms, +5.5 % (the growth near the crossing is slow: a delay just above it
    still reads as decaying over 1–6 s)."""
    s = stability_lab("vrths-benchmark", compensator="none", n_samples=2)
    tau, f_cr = s["critical_delay_ms"], s["critical_frequency_hz"]
    motion = pulse(tmp_path / "pulse.csv", 8.0)
    found, lo, hi = bisect_delay(
        lambda d: grows("vrths-benchmark", motion, {"actuator.model": "pure-delay",
                                                    "actuator.delay_ms": d},
                        "hybrid.floor3.disp", f_cr, duration=8.0, window=(1.0, 6.0)), tau)
    print(f"vrths-benchmark: critical delay predicted {tau:.3f} ms ({f_cr:.2f} Hz), found "
          f"{found:.3f} ms [{lo:.3f}, {hi:.3f}]")
    assert found == pytest.approx(tau, rel=0.10)
