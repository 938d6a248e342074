"""ub-3story before lab time (vlab.labs.ub_3story.planning): the plan's demands against the
rehearsal, the virtual RTHS with the real table, actuator and their interlocks.

Tolerance 5 % on the governing limit's peak: the plan assumes ideal tracking; the rehearsal's
table and actuator track within a few tenths of a millimetre of a ~45 mm stroke.
"""

import sys
from pathlib import Path

import pytest

from vlab.demand_plan import format_plan, plan
from vlab.rehearsal import rehearse

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bisection import bisect_delay, grows, pulse  # noqa: E402

DURATION = 8.0


def _compare(overrides):
    r = plan("ub-3story", duration=DURATION, stability=False, overrides=overrides)
    gov = r["governing"]
    channel, kind = gov.rsplit(".", 1)
    if kind == "oil_flow":       # the rehearsal reports no flow: its velocity (A·|v| over the
        kind = "velocity"        # valve's headroom, which is ≈ 1 at these forces)
        gov = f"{channel}.velocity"
    reh = rehearse("ub-3story", duration=DURATION, seed=1, overrides=overrides)
    assert reh.status == "completed", reh.abort_reason
    measured = reh.report["limits"][channel][kind][0]
    predicted = r["demands"][gov][0]
    print(f"ub-3story {overrides}: {gov} predicted {predicted:.5g}, rehearsed {measured:.5g}")
    assert predicted == pytest.approx(measured, rel=0.05)
    # both strokes too (velocities and forces: the rehearsal's include the loops' ripple above
    # the structure's band — the actuator's velocity up to 12 % in case 5 — within capacity)
    for name in ("table.stroke", "actuator.stroke"):
        ch, k = name.split(".")
        m = reh.report["limits"][ch][k][0]
        if m > 1e-3 * r["demands"][name][1]:
            assert r["demands"][name][0] == pytest.approx(m, rel=0.05), name
    return r


def test_plan_default_split_matches_the_rehearsal():
    r = _compare(None)
    assert r["governing"] == "actuator.stroke" and r["search"]["nonlinear"] is False
    text = format_plan(r)
    assert "◀ governs" in text and "assumes" in text and "ideal tracking" in text


@pytest.mark.slow
def test_plan_dynamic_substructure_case_matches_the_rehearsal():
    """Case 5 of the seed (α_l = 1, α_p = 0: the table reproduces floor 1, the actuator the
    top force)."""
    _compare({"alpha_m": 0.0, "alpha_l": 1.0, "alpha_p": 0.0})


# ----------------------------------------------------------------------------- identify
def test_identify_table_against_its_loop_model(tmp_path):
    """The measured table loop (specimen on, actuator excited at once) against the table's own
    linearisation, table_closed_loop_tf (kinematic piston, spool lag, feed-forward): within
    10 % / 5° over 0.5–10 Hz — the band the lab uses, its three modes 2.2, 6.3, 9.1 Hz. The
    acceleration (model × s²) from 1.5 Hz: below, the accelerometer's 0.02 m/s² noise is not
    small against a 1 mm RMS motion's acceleration (coherence < 0.99)."""
    import csv
    import json

    import numpy as np

    from vlab import identification as ident
    from vlab.labs import get_preset
    from vlab.labs import ub_3story as ub
    from vlab.params import ParamSet
    from vlab.planning import identify_lab
    p = ParamSet(get_preset("ub-3story").params)
    res = ub.identify(p)
    model = ub.table_closed_loop_tf(p)
    worst = {}
    for pair, lo, power in (("table.target->table.disp", 0.5, 0),
                            ("table.target->table.acc", 1.5, 2)):
        frf = res["pairs"][pair]
        sel = (frf.freq_hz >= lo) & (frf.freq_hz <= 10.0)
        f = frf.freq_hz[sel]
        m = ident._evaluate(model, f) * (2j * np.pi * f) ** power
        ratio = frf.H[sel] / m
        worst[pair] = (float(np.max(np.abs(np.abs(ratio) - 1))),
                       float(np.max(np.abs(np.degrees(np.angle(ratio))))))
        assert worst[pair][0] < 0.10 and worst[pair][1] < 5.0, (pair, worst[pair])
    print("ub-3story table identification, worst |mag err|, |phase err| deg:", worst)
    # the actuator's force barely moves the table (coupling through the specimen)
    cross = res["pairs"]["actuator.target->table.disp"]
    assert np.max(np.abs(cross.H[(cross.freq_hz >= 0.5) & (cross.freq_hz <= 10)])) < 1e-5
    out = identify_lab("ub-3story", tmp_path)
    with open(out["files"]["frf"]) as fh:
        header = next(csv.reader(fh))
    assert len(header) == 1 + 3 * 6 and "table.target->table.acc.coherence" in header
    doc = json.loads((tmp_path / "model.json").read_text())
    assert doc["fit_error_pct"] < 5.0 and "specimen on" in doc["assumptions"]
    assert (tmp_path / "bode.png").stat().st_size > 10_000


# ---------------------------------------------------------------------------- stability
def test_zero_delay_loop_is_the_whole_structure():
    """D_p(s) − L(s) = 0 has the whole shear building's roots (the formulation is exact)."""
    import numpy as np

    from vlab.labs import get_preset
    from vlab.labs import ub_3story as ub
    from vlab.params import ParamSet
    from vlab.stability import _quadratic_eigs
    for case in ({}, {"alpha_m": 0.77, "alpha_l": 0.0, "alpha_p": 0.0},
                 {"alpha_l": 1.0, "alpha_p": 1.0}):
        p = ParamSet(get_preset("ub-3story").params, case)
        load = ub.specimen_load(p)
        k2, c2 = ub.experimental_storey(p)
        m_b = ub.built_mass(p)
        w = ub.whole_structure(p)
        roots = _quadratic_eigs(w.M, w.C, w.K)
        res = np.abs(m_b * roots ** 2 + c2 * roots + k2 - load(roots)) / k2
        assert np.max(res) < 1e-9, (case, res)


def test_stability_states_its_figures_and_assumptions():
    from vlab.planning import stability_lab
    s = stability_lab("ub-3story")
    assert 5.0 < s["critical_delay_ms"] < 20.0 and s["stable"] is True
    assert s["margin_ms"] == pytest.approx(s["critical_delay_ms"] - s["expected_delay_ms"])
    assert "pure delay" in s["assumptions"] and s["splitting"]["alpha_l"] == 0.5
    # a common delay: alpha_l and alpha_p do not move it, alpha_m does (seed case 1: 0.77)
    other = stability_lab("ub-3story", overrides={"alpha_l": 1.0, "alpha_p": 0.0})
    assert other["critical_delay_ms"] == pytest.approx(s["critical_delay_ms"], rel=1e-9)
    by = s["critical_delay_by_alpha_m_ms"]
    assert by["0"] == pytest.approx(s["critical_delay_ms"], rel=1e-9) and by["0.77"] > 3 * by["0"]


def _grows(motion, overrides, tau_ms, f_cr_hz):
    """Whether the storey's drift near the crossing frequency grows after the pulse, with a
    pure-delay loading system of ``tau_ms`` (the full simulation: the unified partition, its
    extrapolations and integrators, MuJoCo's storey; tests/bisection.py)."""
    return grows("ub-3story", motion, {**overrides, "loading.model": "pure-delay",
                                       "loading.delay_ms": tau_ms},
                 "interface.drift", f_cr_hz, compensator=None)


@pytest.mark.slow
@pytest.mark.parametrize("case", [{}, {"alpha_m": 0.77, "alpha_l": 0.0, "alpha_p": 0.0}],
                         ids=["default-split", "seed-case-1"])
def test_critical_delay_against_bisection_on_the_full_simulation(tmp_path, case):
    """Predicted critical delay against the delay at which the rehearsal with a pure-delay
    loading system first goes unstable: six bisection steps in [0.5, 1.5] × the prediction
    (resolution 1.6 %), within 10 % (the loop's discrete time — 1 kHz, extrapolated shear,
    explicit integration — against the continuous-time prediction)."""
    from vlab.planning import stability_lab
    s = stability_lab("ub-3story", overrides=case)
    tau, f_cr = s["critical_delay_ms"], s["critical_frequency_hz"]
    motion = pulse(tmp_path / "pulse.csv")
    found, lo, hi = bisect_delay(lambda d: _grows(motion, case, d, f_cr), tau, steps=6)
    print(f"ub-3story {case or 'default'}: critical delay predicted {tau:.3f} ms "
          f"({f_cr:.2f} Hz), found {found:.3f} ms [{lo:.3f}, {hi:.3f}]")
    assert found == pytest.approx(tau, rel=0.10)
