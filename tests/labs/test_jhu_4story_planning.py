"""jhu-4story before lab time (vlab.labs.jhu_4story.planning): the predicted critical delay of
the force-based partition against a bisection on the full simulation with the pure-delay force
actuator (``table.model=pure-delay force.model=pure-delay``: the table ideal, ``table.delay_ms``
0; tests/bisection.py)."""

import sys
from pathlib import Path

import numpy as np
import pytest

from vlab.rehearsal import rehearse

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bisection import bisect_delay, grows, pulse  # noqa: E402


def test_zero_pure_delay_is_the_ideal_loading():
    """The pure-delay force actuator at 0 ms reproduces --ideal to the bit, and reports its limits."""
    ideal = rehearse("jhu-4story", duration=1.0, seed=1, ideal=True)
    pure = rehearse("jhu-4story", duration=1.0, seed=1, overrides={"table.model": "pure-delay", "force.model": "pure-delay"})
    assert pure.status == "completed" and set(pure.report["limits"]) == {"table", "force"}
    assert pure.report["loading_model"] == {"kind": "pure-delay", "table_delay_ms": 0.0,
                                            "force_delay_ms": 0.0}
    for k in ideal.record.columns:
        if k.startswith("hybrid."):
            np.testing.assert_array_equal(pure.record[k], ideal.record[k])


@pytest.mark.slow
def test_critical_delay_against_bisection_on_the_full_simulation(tmp_path):
    """Predicted 13.77 ms (6.55 Hz) against the delay at which the rehearsal with the pure-delay
    force actuator (a 10 ms pulse, 5 s) first grows: six bisection steps in [0.5, 1.5] × the
    prediction (resolution 1.6 %), within 10 % (the loop's discrete time, the trapezoidal force
    hold and the explicit integrator against the continuous-time prediction). Measured: 13.87 ms,
    +0.8 %. The prediction is the one ``vlab stability`` reports (its critical-delay part, without
    the 40 s identification and loop measurement it also runs; tests/test_planning.py checks that
    figure)."""
    from vlab.labs import jhu_4story as jhu
    from vlab.stability import critical_delay_interface
    m, k, c = 70.0, 5e4, 187.0                      # storey 1 of the MJCF
    tau_s, f_cr = critical_delay_interface([[m]], [[c]], [[k]], 0,
                                           jhu.interface_impedance(jhu.shipped_lab()))
    tau = 1e3 * tau_s
    motion = pulse(tmp_path / "pulse.csv")
    found, lo, hi = bisect_delay(
        lambda d: grows("jhu-4story", motion, {"table.model": "pure-delay",
                                               "force.model": "pure-delay", "force.delay_ms": d},
                        "hybrid.floor1.disp", f_cr), tau)
    print(f"jhu-4story: critical delay predicted {tau:.3f} ms ({f_cr:.2f} Hz), found "
          f"{found:.3f} ms [{lo:.3f}, {hi:.3f}]")
    assert found == pytest.approx(tau, rel=0.10)


@pytest.mark.slow
def test_identified_force_loop_against_its_linearisation():
    """``vlab identify``'s force loop (force command → load cell, the table held at rest, the
    storey on, sensor noise) against force_loop_frf — the file linearised over its joints (table,
    storey 1, load cell), both oil columns on their transmissions, the valves, the table's PID
    with ΔP feedback, C_f and the decoupling C_D, the loop's hold — within 10 % / 5° from 0.5 Hz
    to twice the whole building's highest mode (16 Hz; the critical frequency is 6.55 Hz).
    Measured 1.6 % / 0.55° there (1.1 % / 1.3° at 20 Hz; above 25 Hz the model departs, 5° at
    30 Hz, 14 % at 40 Hz: the digital elements are taken as continuous)."""
    from scipy import linalg

    from vlab.labs import jhu_4story as jhu
    from vlab.labs.shake_table.loop_shaping import force_loop_frf
    from vlab.params import ParamSet
    lab = jhu.shipped_lab()
    p = ParamSet(lab.PARAMS)
    w = lab.whole_structure(p)
    f_top = float(np.sqrt(linalg.eigvalsh(w.K, w.M)[-1]) / (2 * np.pi))
    band = jhu.identify(lab, p)["frf"].band(0.5, 2 * f_top)
    r = band.H / force_loop_frf(lab, p, band.freq_hz)
    mag, ph = np.max(np.abs(np.abs(r) - 1)), np.max(np.abs(np.angle(r, deg=True)))
    print(f"jhu-4story force loop vs linearisation 0.5-{2 * f_top:.1f} Hz: {100 * mag:.2f} %, "
          f"{ph:.2f} deg")
    assert mag < 0.10 and ph < 5.0
