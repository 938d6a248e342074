"""Validating a user controller headless, through vlab's pytest plugin (fixture ``vlab_lab``)."""

import pytest

from jhu_lead_controller import LeadCompensator
from vlab.testing import assert_tracking, check_controller


class DelayedLead(LeadCompensator):
    """A deliberately late controller: it holds its command for 8 ms."""

    def reset(self, plant):
        super().reset(plant)
        self.queue = [0.0] * int(round(0.008 / plant.dt))

    def step(self, t, target, measured):
        self.queue.append(super().step(t, target, measured))
        return self.queue.pop(0)


class RaisesLater:
    def step(self, t, target, measured):
        if t > 0.5:
            raise ZeroDivisionError("gain scheduled by 1/0")
        return target


def test_lead_controller_conforms(vlab_lab):
    report = check_controller(LeadCompensator(), vlab_lab, channel="force")
    # its cost per step against the loop's budget is measured by benchmarks/, not asserted in a
    # test (wall clock); here: a float per call, NaN not passed on silently, deterministic
    assert report.deterministic


def test_lead_controller_tracks_the_force(vlab_lab):
    result = vlab_lab.rehearse(compensator=LeadCompensator(), duration=8, seed=1)
    assert result.tracking["force"].delay_ms < 2
    assert_tracking(result, "force", max_delay_ms=2, max_rms_error_pct=5)


def test_a_delayed_controller_fails_with_a_readable_message(vlab_lab):
    result = vlab_lab.rehearse(compensator=DelayedLead(), duration=8, seed=1)
    with pytest.raises(AssertionError, match=r"channel 'force': delay .* ms exceeds 2 ms"):
        assert_tracking(result, "force", max_delay_ms=2)


def test_a_raising_controller_stops_the_run_naming_it(vlab_lab):
    result = vlab_lab.rehearse(compensator=RaisesLater(), duration=2, seed=1)
    assert result.status == "aborted"
    assert "controller 'RaisesLater' on channel 'force' raised ZeroDivisionError" in result.abort_reason
    assert "t=0.50" in result.abort_reason
