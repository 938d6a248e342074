"""jhu-4story's table under TVC tuned at commissioning, and its one reference definition.

* ``table.control = pid`` with ``force.compensator_model = design`` (the force
  channel's compensator on the design's closed-loop prediction, as before the
  force-loop fix: ``test_jhu_4story_force_model.py``) reproduces the report jhu
  had before TVC became its default (``data/jhu_pid_before_tvc_pinned_cpu.json``,
  recorded on the pinned CPU paths like ``data/reports_pinned_cpu.json``) to 1e-9, but for
  ``tracking.table``, whose reference changed on purpose, and the new
  ``table_control`` entry.
* ``table.target`` is the acceleration of the displacement reference the table
  follows (the motion high-passed at ``table.highpass_hz``), as in the
  shake-table kind; the target motion stays in ``table_fidelity.vs_target_motion``.
* TVC against PID on two motions the tuning never saw (the default
  Clough-Penzien record and a Kanai-Tajimi one of another seed): the issue
  asks ≤ 15 % RMS error of the table acceleration over the motion's band with
  TVC alone; the bound here is 8 % and at most a third of the PID's (measured
  3.9 % vs 23.8 % on the default motion), its delay under 2 ms (PID 7.2 ms).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import reports_baseline as rb
from tests.pinned_cpu import call_pinned
from vlab.loading.table import displacement_reference
from vlab.rehearsal import rehearse

BEFORE = json.loads((Path(__file__).parent / "data" / "jhu_pid_before_tvc_pinned_cpu.json").read_text())


def _compare(path, want, got, errors):
    if isinstance(want, dict):
        if set(want) != set(got):
            errors.append(f"{path}: keys {sorted(want)} != {sorted(got)}")
            return
        for k in want:
            _compare(f"{path}.{k}", want[k], got[k], errors)
    elif isinstance(want, list):
        if len(want) != len(got):
            errors.append(f"{path}: {want} != {got}")
            return
        for i, (a, b) in enumerate(zip(want, got)):
            _compare(f"{path}[{i}]", a, b, errors)
    elif isinstance(want, float):
        if not (math.isclose(want, got, rel_tol=1e-9, abs_tol=1e-300)
                or (math.isnan(want) and math.isnan(got))):
            errors.append(f"{path}: {want!r} != {got!r}")
    elif want != got:
        errors.append(f"{path}: {want!r} != {got!r}")


@pytest.mark.slow
def test_pid_reproduces_the_report_before_tvc():
    assert BEFORE["duration_s"] == rb.DURATION_S and BEFORE["seed"] == rb.SEED
    got = call_pinned(Path(__file__).parent, "reports_baseline", "realistic_case_with",
                      "jhu-4story", {"table.control": "pid", "force.compensator_model": "design"})
    assert got["table_control"]["control"] == "pid"
    want = dict(BEFORE["case"])
    want["tracking"] = {k: v for k, v in want["tracking"].items() if k != "table"}
    got["tracking"] = {k: v for k, v in got["tracking"].items() if k != "table"}
    got.pop("table_control")
    errors: list = []
    _compare("jhu-4story", want, got, errors)
    assert not errors, "\n".join(errors[:20])


def test_the_table_target_is_its_reference():
    res = rehearse("jhu-4story", duration=1.0, seed=2, overrides={"table.control": "pid"})
    dt = res.report["timing"]["dt_control_s"]
    ground = np.concatenate([[0.0], res.record["ground_acc"]])
    acc = displacement_reference(ground, dt, 0.5)[2]
    assert np.array_equal(res.record["table.target"], acc[1:])


@pytest.mark.slow
@pytest.mark.parametrize("motion", [None, "synthetic:kanai-tajimi?duration=15&seed=3"])
def test_tvc_tracks_the_band_well_within_the_issue_and_better_than_pid(motion):
    fid, tc = {}, None
    for control in ("pid", "tvc"):
        rep = rehearse("jhu-4story", motion=motion, seed=5,
                       overrides={"table.control": control}).report
        assert rep["status"] == "completed"
        fid[control] = rep["table_fidelity"]["vs_table_target"]
        tc = rep["table_control"]
    print(json.dumps(fid), json.dumps(tc))
    assert tc["tuning"] == "auto" and tc["peak_sensitivity"] <= 2.0
    assert fid["tvc"]["rms_error_pct"] < 8.0
    assert fid["tvc"]["rms_error_pct"] <= fid["pid"]["rms_error_pct"] / 3
    assert abs(fid["tvc"]["delay_ms"]) < 2.0


@pytest.mark.slow
def test_a_table_compensator_is_given_the_tuned_loop_not_the_pid_one():
    """Under TVC the table channel's compensator is given the tuned loop (identified FRF).

    With the PID loop's first-order model (delay 1/(k_p K_v) = 8 ms) model-based led
    the table by 14.5 ms (232 % RMS over the band) and inverse by 5.6 ms (21 %); with
    the tuned loop (0.52 ms, the phase slope of x/x_ref over 0.5–10 Hz) model-based
    tracks better than no table compensation (measured 2.9 % vs 3.9 %, 0.52 ms).
    """
    from vlab.labs import get_preset
    from vlab.params import ParamSet
    lab = get_preset("jhu-4story").kind
    assert 0.0 < lab.table_plant(ParamSet(lab.PARAMS, {})).delay_s < 2e-3
    figures = {}
    for comp in ("none", "model-based"):
        rep = rehearse("jhu-4story", duration=20.0,
                       compensator={"force": "pseudo-inverse", "table": comp}).report
        assert rep["status"] == "completed", rep["abort_reason"]
        figures[comp] = rep["table_fidelity"]["vs_table_target"]
    assert figures["model-based"]["rms_error_pct"] < figures["none"]["rms_error_pct"], figures
    assert abs(figures["model-based"]["delay_ms"]) < 1.5, figures
