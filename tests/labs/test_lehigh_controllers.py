"""Lehigh's actuator controllers through the public MIMO door (issue 18).

vlab's own MIMO controllers and a user's come in the same way; the reports of
the built-in controllers are those recorded before the door existed (3 s, seed
1, full-precision sums of every command, measurement and displacement history).
lehigh-9story runs on the analytical model the fixture was recorded with (its
earlier shear idealisation; the seed's printed matrices became the default
afterwards). These runs quantise their sensors, so they are recorded and
compared on pinned CPU paths (``tests/pinned_cpu.py``):
``data/lehigh_controllers_pinned_cpu.json``, written by :func:`record_fixture`
at 42f0220, equals to the bit what f95edd6 gives on those paths; f95edd6 passed
the fixture recorded before the door (on the machines that recorded it).
"""

import json
import math
import pathlib

import control as ct
import numpy as np
import pytest

from tests.pinned_cpu import PINNED_CPU, call_pinned, git_commit
from vlab.rehearsal import rehearse

FIXTURE = pathlib.Path(__file__).parent / "data" / "lehigh_controllers_pinned_cpu.json"
CASES = ["lehigh-3story/ats", "lehigh-3story/diagonal-model-based", "lehigh-3story/mimo-model-based",
         "lehigh-3story/none", "lehigh-9story/mimo-model-based"]
ACT = ("act1", "act2", "act3")
pytestmark = pytest.mark.slow


# as in reports_baseline.py: the 9-storey's earlier analytical model, the 3-storey's time factor
# given explicitly (applied by the lab on the loop grid, as when recorded), and the storey-drift
# interlock (added later) out of reach
RECORDED_WITH = {"lehigh-9story": {"structure.model": "shear-idealisation", "limits.drift": 1.0},
                 "lehigh-3story": {"motion.time_scale": math.sqrt(0.6), "limits.drift": 1.0}}


def run(lab, compensator, duration=3.0):
    return rehearse(lab, compensator=compensator, duration=duration, seed=1,
                    overrides=RECORDED_WITH.get(lab))


def recorded_entries(cases: list[str]) -> dict:
    """What the fixture holds of each ``lab/compensator`` case: status, tracking, criteria, sums."""
    out = {}
    for case in cases:
        lab, comp = case.split("/")
        r = run(lab, comp)
        floors = 9 if lab == "lehigh-9story" else 3
        cols = [f"{a}.{q}" for a in ACT for q in ("command", "measured")] + [
            f"{h}.floor{i}.disp" for h in ("comp", "hybrid", "reference", "reference_target",
                                           "uncontrolled") for i in range(1, floors + 1)]
        out[case] = {"status": r.status, "abort_reason": r.abort_reason,
                     "tracking": r.report["tracking"], "criteria": r.report.get("criteria"),
                     "sums": {c: float(np.sum(np.abs(r.record[c]))) for c in cols}}
    return out


def pinned_entries() -> dict:
    """:func:`recorded_entries` of every case, in a child process on the pinned CPU paths."""
    return call_pinned(FIXTURE.parent.parent, "test_lehigh_controllers", "recorded_entries", CASES)


def record_fixture() -> None:
    """``python -c "from tests.labs.test_lehigh_controllers import record_fixture as r; r()"``"""
    doc = {"commit": git_commit(), "pinned_cpu": PINNED_CPU, "cases": pinned_entries()}
    FIXTURE.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")


@pytest.fixture(scope="module")
def recorded():
    return json.loads(FIXTURE.read_text())["cases"]


@pytest.fixture(scope="module")
def pinned_runs():
    return pinned_entries()


def test_fixture_holds_every_case(recorded):
    assert sorted(recorded) == sorted(CASES)


@pytest.mark.parametrize("case", CASES)
def test_builtin_controllers_give_the_reports_recorded_before_the_move(case, recorded,
                                                                       pinned_runs):
    want, got = recorded[case], pinned_runs[case]
    assert got["status"] == want["status"] and got["abort_reason"] == want["abort_reason"]
    assert got["tracking"] == want["tracking"]
    assert got["criteria"] == want["criteria"]
    for col, total in want["sums"].items():
        assert got["sums"][col] == pytest.approx(total, rel=1e-9, abs=1e-300), col


class PassThrough:
    """Commands = targets; remembers what it was given."""

    def __init__(self, channels=ACT):
        self.channels = channels
        self.shapes = set()

    def reset(self, plant):
        self.plant = plant

    def step(self, t, targets, measured):
        self.shapes.add((targets.shape, measured.shape))
        return targets


@pytest.fixture(scope="module")
def uncompensated():
    return run("lehigh-3story", "none")


def assert_same_run(a, b):
    assert a.status == b.status and a.abort_reason == b.abort_reason
    assert a.record.n == b.record.n
    for ch in ACT:
        for q in ("target", "command", "measured"):
            np.testing.assert_allclose(a.record[f"{ch}.{q}"], b.record[f"{ch}.{q}"], rtol=1e-9, atol=0)


def test_a_user_mimo_controller_gets_arrays_of_its_three_channels_and_passes_through_as_none(
        uncompensated):
    c = PassThrough()
    r = run("lehigh-3story", c)
    assert c.shapes == {((3,), (3,))}
    assert c.plant.channels == ACT and c.plant.dt == pytest.approx(1 / 1024)
    assert c.plant.ss.ninputs == 3 and c.plant.ss.noutputs == 3
    assert c.plant.ss.input_labels == [f"{a}_command" for a in ACT]
    assert np.all((c.plant.delay_s > 0.005) & (c.plant.delay_s < 0.03))
    assert r.report["compensator"] == "PassThrough"
    assert r.report["actuator_control"] == {"name": "PassThrough", "coupled": True,
                                            "channels": list(ACT)}
    assert_same_run(r, uncompensated)


def test_channel_order_is_the_controllers(uncompensated):
    seen = []

    class Ordered(PassThrough):
        def step(self, t, targets, measured):
            seen.append(targets.copy())
            return targets

    r = run("lehigh-3story", Ordered(("act3", "act1", "act2")))
    assert_same_run(r, uncompensated)
    k = len(seen) // 2
    np.testing.assert_array_equal(seen[k], [uncompensated.record[f"{a}.target"][k] for a in ("act3", "act1", "act2")])


def test_a_python_control_mimo_model_is_a_controller(uncompensated):
    r = run("lehigh-3story", ct.ss([], [], [], np.eye(3)))
    assert_same_run(r, uncompensated)


def test_a_wrong_shape_stops_the_test_naming_the_shape():
    class TwoCommands(PassThrough):
        def step(self, t, targets, measured):
            return targets[:2]

    r = run("lehigh-3story", TwoCommands(), duration=1.0)
    assert r.status == "aborted"
    assert "controller 'TwoCommands' on channels act1, act2, act3 returned shape (2,); " \
           "expected shape (3,)" in r.abort_reason
    assert "t=0.00" in r.abort_reason
