"""Lab faults act in the physical half and the lab's interlocks and watchdogs answer them;
inputs that would need unbounded memory or time are refused up front."""

from __future__ import annotations

import numpy as np
import pytest

from vlab.cli import main
from vlab.errors import InputError
from vlab.faults import parse_fault
from vlab.rehearsal import rehearse


def _run(lab, duration, fault):
    r = rehearse(lab, duration=duration, seed=1, faults=[fault])
    (entry,) = r.report["faults"]
    return r, entry


@pytest.mark.slow
def test_jhu_stuck_load_cell_under_force_control_stops_the_test():
    r, entry = _run("jhu-4story", 7.0, "sensor-stuck:force@5")
    assert r.status == "aborted"
    assert "load cell 'force.load_cell'" in r.abort_reason
    assert entry["target"] == "force.load_cell" and entry["acted_at_s"] == pytest.approx(5.0)
    assert entry["led_to"].startswith("the test stopped")
    # the physical half went on: the stop came after the fault, from the physics
    assert 5.0 < r.report["timing"]["simulated_s"] < 7.0


@pytest.mark.slow
@pytest.mark.parametrize("lab,duration,at", [("jhu-4story", 4.0, 2.0), ("vrths-benchmark", 2.0, 1.0)])
def test_four_fault_kinds_on_two_labs(lab, duration, at):
    seen = {}
    unfaulted = rehearse(lab, duration=duration, seed=1).record
    for kind in ("sensor-stuck", "sensor-dropout", "valve-stuck", "supply-loss"):
        r, entry = _run(lab, duration, f"{kind}@{at}")
        seen[kind] = (r, entry)
        assert entry["kind"] == kind and entry["acted_at_s"] == pytest.approx(at, abs=1e-3)
        assert entry["led_to"]
        # the histories up to the fault are the unfaulted lab's, sample by sample and bit for
        # bit (same seed): nothing acted early; and the very next sample differs: it acted then
        rec = r.record
        upto = int(np.searchsorted(rec["time"][:rec.n], entry["acted_at_s"] + 1e-9))
        assert upto < rec.n and set(rec.columns) == set(unfaulted.columns)
        for name in rec.columns:
            np.testing.assert_array_equal(rec[name][:upto], unfaulted[name][:upto], err_msg=name)
        assert any(rec[name][upto] != unfaulted[name][upto] for name in rec.columns), kind
    # a dropped-out sensor is caught by the stale-sensor watchdog within 200 ms
    r, _ = seen["sensor-dropout"]
    assert r.status == "aborted" and "watchdog" in r.abort_reason and "no new sample" in r.abort_reason
    assert r.report["timing"]["simulated_s"] < at + 0.2
    # a lost supply trips the low-pressure interlock once the accumulators bleed down
    r, _ = seen["supply-loss"]
    assert r.status == "aborted" and "low-pressure limit" in r.abort_reason
    # a stuck valve does not ride through: an interlock, a watchdog or instability stops it
    r, _ = seen["valve-stuck"]
    assert r.status == "aborted"


def test_fault_specs_and_refusals():
    f = parse_fault("sensor-stuck:force@5")
    assert (f.kind, f.channel, f.time_s) == ("sensor-stuck", "force", 5.0)
    assert parse_fault("supply-loss@0.5").channel is None
    for bad in ("stuck@1", "sensor-stuck:force", "valve-stuck@-1", "valve-stuck@nan", "supply-loss@inf"):
        with pytest.raises(InputError):
            parse_fault(bad)
    with pytest.raises(InputError, match="ideal"):
        rehearse("jhu-4story", duration=0.1, ideal=True, faults=["valve-stuck@0"])
    with pytest.raises(InputError, match="no sensor or loading channel 'nope'"):
        rehearse("vrths-benchmark", duration=0.05, faults=["sensor-stuck:nope@0"])


@pytest.mark.parametrize("argv,needle", [
    (["--seed", "-3"], "--seed -3"),
    (["--motion", "synthetic:clough-penzien?duration=1e7"], "samples"),
    (["--duration", "1e12"], "3600 s"),
    (["--set", "loop.rate_hz=1e308"], "allowed range"),
    (["--time-scale", "1e9"], "3600 s"),
    (["--fault", "bogus@1"], "unknown kind"),
])
def test_unbounded_inputs_are_refused_in_one_line(capsys, argv, needle):
    assert main(["rehearse", "jhu-4story", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("vlab: error:") and needle in err and "\n" not in err
