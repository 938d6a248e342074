"""jhu-4story's floor 4 against the produced and the target motion: what the force loop and the table cost.

Issue 27 asks floor 4 within 5 % of the *target*-motion reference. Its error has
three parts (measured on the default motion, TVC, before → after the force-loop fix):

* the hybrid loop's own (vs the *produced*-motion reference): 6.66 → 2.86 %. The
  force channel's pseudo-inverse was built on the loop-shaping design's closed-loop
  prediction, 4.85 ms of equivalent delay where the loop as run has 3.84 ms; it led
  the force by 0.57 ms, and the building (first mode 1.48 Hz, ζ = 1.75 %) turns a
  millisecond of interface-force timing into about 6 % at floor 4. It is now built on
  the rig's linearisation (``planning.force_loop_frf``, 3.83 ms at 1.48 Hz);
  ``force.compensator_model = design`` keeps the old model;
* the table's tracking of its reference: 3.9 % band RMS error with TVC (3.1 % at
  floor 4), 1.3 % with an iterated drive;
* what the table is not asked to reproduce: the displacement reference is the motion
  high-passed at ``table.highpass_hz`` (0.5 Hz) to keep the table in its ±0.1 m
  stroke. Driven by the high-passed motion, the exact whole-structure response is
  already 5.98 % off the raw motion's at floor 4 (2.25 % at 0.25 Hz, 0.077 m of
  stroke): with the 0.5 Hz default no table and no loop reach 5 % on this record.

Two motions each (the default Clough-Penzien record and a Kanai-Tajimi one the loop
was never tuned on); the tolerances leave room over what was measured (stated per
test) for other seeds and CPUs, not for a different design.
"""

from __future__ import annotations

import numpy as np
import pytest

from vlab import metrics
from vlab.hybrid.reference import simulate_linear
from vlab.identification import equivalent_delay
from vlab.labs import get_preset
from vlab.labs.shake_table.loop_shaping import design, force_plant_model
from vlab.loading.table import displacement_reference
from vlab.params import ParamSet
from vlab.rehearsal import loop_motion, rehearse

MOTIONS = [None, "synthetic:kanai-tajimi?duration=20&seed=3"]


def _params(**values) -> ParamSet:
    return ParamSet(get_preset("jhu-4story").params, values)


def test_the_compensator_is_built_on_the_loop_as_it_runs():
    """The linearised closed force loop has the run's delay; the design's prediction does not.

    The uncompensated loop as run (cross-correlation, 10 s of the default motion):
    3.84 ms; the linearisation's equivalent delay over 0.5–10 Hz 3.92 ms, the design's
    4.85 ms. Tolerance 0.3 ms: a third of what a 6 % floor-4 error costs.
    """
    r = rehearse("jhu-4story", duration=10.0, compensator="none")
    run_ms = r.report["tracking"]["force"]["delay_ms"]
    delays = {}
    for model in ("linearised", "design"):
        p = _params(**{"force.compensator_model": model})
        lab = get_preset("jhu-4story").kind
        delays[model] = 1e3 * force_plant_model(lab, p, design(lab, p)[0]).delay_s
    print(run_ms, delays)
    assert abs(delays["linearised"] - run_ms) < 0.3
    assert delays["design"] - run_ms > 0.6


@pytest.mark.slow
@pytest.mark.parametrize("motion", MOTIONS, ids=["default", "kanai-tajimi-3"])
def test_floor4_against_the_produced_motion_halves(motion):
    """Floor 4 vs the produced-motion reference: ≤ 4 % and at most 0.6 × the design model's.

    Measured: 2.86 % vs 6.66 % (default), 2.84 % vs 6.01 % (Kanai-Tajimi seed 3);
    the force's delay behind its target 0.54–0.56 ms (the inverse's roll-off), from a
    lead of 0.54–0.57 ms.
    """
    got = {}
    for model in ("linearised", "design"):
        rep = rehearse("jhu-4story", motion=motion,
                       overrides={"force.compensator_model": model}).report
        assert rep["status"] == "completed"
        got[model] = (rep["accuracy"]["floor4.abs_acc"]["rms_error_pct"],
                      rep["accuracy_vs_target_motion"]["floor4.abs_acc"]["rms_error_pct"],
                      rep["tracking"]["force"]["delay_ms"])
    print(got)
    assert got["linearised"][0] <= 4.0
    assert got["linearised"][0] <= 0.6 * got["design"][0]
    assert got["linearised"][1] < got["design"][1]
    assert abs(got["linearised"][2]) < 1.0


@pytest.mark.parametrize("motion, at_half_hz", [(None, (5.0, 7.0)),
                                                (MOTIONS[1], (2.0, 4.0))],
                         ids=["default", "kanai-tajimi-3"])
def test_the_high_pass_alone_moves_floor4_off_the_target(motion, at_half_hz):
    """Exact whole-structure responses to the high-passed and to the raw motion, floor 4.

    At 0.5 Hz: 5.98 % (default), 2.89 % (Kanai-Tajimi seed 3); at 0.25 Hz 2.25 % and
    2.50 %, within the table's ±0.1 m (0.077 m and 0.061 m of reference displacement).
    A closed form of the linear building (no loop): the bands are its measured values
    ± about 1 %, the bound at 0.25 Hz (3 %) what an issue-27 5 % leaves for the rest.
    """
    preset = get_preset("jhu-4story")
    p = ParamSet(preset.params)
    dt = 1e-3
    _, on_loop = loop_motion(preset, motion, None, None, None, 0, dt, {})
    g = np.asarray(on_loop.acc, float)
    whole = preset.kind.whole_structure(p)
    raw = simulate_linear(whole, g, dt)[2][:, 3]
    err = {}
    for hp in (0.5, 0.25):
        disp, _, acc = displacement_reference(g, dt, hp)
        err[hp] = (metrics.rms_error_pct(simulate_linear(whole, acc, dt)[2][:, 3], raw),
                   float(np.max(np.abs(disp))))
    print(err)
    assert at_half_hz[0] < err[0.5][0] < at_half_hz[1]
    assert err[0.25][0] < 3.0
    assert err[0.25][1] < p["table.stroke"]


@pytest.mark.slow
@pytest.mark.parametrize("motion", MOTIONS, ids=["default", "kanai-tajimi-3"])
def test_an_iterated_drive_at_a_quarter_hertz_meets_five_percent_against_the_target(motion):
    """TVC, ``table.highpass_hz = 0.25`` and a drive from ``vlab iterate``: floor 4 ≤ 5 % vs the target.

    Measured: 3.80 % (default), 3.71 % (Kanai-Tajimi seed 3); table band RMS error
    1.24 % and 0.85 %; 0.077 m and 0.061 m of stroke. At the default 0.5 Hz the same
    drive gives 6.8 % and 3.98 %: the high-pass, not the loop, is what remains. Not the
    default: the stroke it costs cuts the plan's largest safe PGA on the default record
    from 0.50 g to 0.21 g (the force actuator's ±0.1 m stroke governs), a 6 % margin over
    the test's 0.2 g.
    """
    from vlab.iterate import iterate
    sets = {"table.highpass_hz": 0.25}
    drive = iterate("jhu-4story", motion=motion, overrides=sets)["drive"]
    rep = rehearse("jhu-4story", motion=motion, overrides=sets, drive=drive).report
    assert rep["status"] == "completed"
    vs_target = rep["accuracy_vs_target_motion"]["floor4.abs_acc"]["rms_error_pct"]
    print(vs_target, rep["table_fidelity"]["vs_table_target"], rep["limits"]["table"])
    assert vs_target <= 5.0
    assert rep["table_fidelity"]["vs_table_target"]["rms_error_pct"] <= 2.5
    assert rep["limits"]["table"]["stroke"][0] < rep["limits"]["table"]["stroke"][1]
