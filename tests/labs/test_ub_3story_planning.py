"""ub-3story before lab time (vlab.labs.ub_3story.planning): the plan's demands against the
rehearsal, the virtual RTHS with the real table, actuator and their interlocks.

Tolerance 5 % on the governing limit's peak: the plan assumes ideal tracking; the rehearsal's
table and actuator track within a few tenths of a millimetre of a ~45 mm stroke.
"""

import pytest

from vlab.demand_plan import format_plan, plan
from vlab.rehearsal import rehearse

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
    # the structure's band — the actuator's velocity up to 12 % in case 5 — well inside capacity)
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
    for pair, lo, power in (("table.target->table.disp", 0.5, 0), ("table.target->table.acc", 1.5, 2)):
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
