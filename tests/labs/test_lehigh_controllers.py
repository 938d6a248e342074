"""Lehigh's actuator controllers through the public MIMO door (issue 18).

vlab's own MIMO controllers and a user's come in the same way; the reports of
the built-in controllers are those recorded before the door existed
(``data/lehigh_controllers_before_mimo_door.json``: 3 s, seed 1, full-precision
sums of every command, measurement and displacement history). lehigh-9story runs
on the analytical model the fixture was recorded with (its earlier shear
idealisation; the seed's printed matrices became the default afterwards).
"""

import json
import math
import pathlib

import control as ct
import numpy as np
import pytest

from vlab.rehearsal import rehearse

BEFORE = json.loads((pathlib.Path(__file__).parent / "data" /
                     "lehigh_controllers_before_mimo_door.json").read_text())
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


@pytest.mark.parametrize("case", sorted(BEFORE))
def test_builtin_controllers_give_the_reports_recorded_before_the_move(case):
    lab, comp = case.split("/")
    r = run(lab, comp)
    want = BEFORE[case]
    assert r.status == want["status"] and r.abort_reason == want["abort_reason"]
    assert r.report["tracking"] == want["tracking"]
    assert r.report.get("criteria") == want["criteria"]
    for col, total in want["sums"].items():
        assert float(np.sum(np.abs(r.record[col]))) == pytest.approx(total, rel=1e-9, abs=1e-300), col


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
