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
