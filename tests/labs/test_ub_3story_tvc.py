"""ub-3story's table under three-variable control (``table.control = tvc``).

PID stays the default: TVC halves the table's unfiltered acceleration error
(measured on the default motion: 32.0 → 12.1 % RMS) but not its error over the
motion's band against the computed support (2.1 → 2.4 %, delay −0.04 → 0.58 ms),
and the floors' accuracy gets slightly worse (floor 2 acceleration 9.8 → 11.2 %
RMS against the reference): the table follows a computed support whose motion is
slow, where the PID servo with its velocity and spool-lead feed-forward is already
flat. The tolerances below hold both findings on two motions with room for others:
TVC at most 0.6 × PID's unfiltered error, both within 5 % over the band.
"""

from __future__ import annotations

import json

import pytest

from tests.compiled_harness import assert_same_run, run_both
from vlab.cli import main
from vlab.jit import ENABLED
from vlab.rehearsal import rehearse

TVC = {"table.control": "tvc"}
MOTIONS = (None, "synthetic:kanai-tajimi?duration=20&seed=3")


def test_pid_is_the_default_and_tvc_is_offered(capsys):
    assert main(["describe", "ub-3story", "--json"]) == 0
    params = {q["key"]: q for q in json.loads(capsys.readouterr().out)["parameters"]}
    assert params["table.control"]["value"] == "pid"
    assert params["table.control"]["choices"] == ["pid", "tvc"]
    for key in ("table.tvc_tuning", "table.tvc_kd", "table.tvc_ka", "table.tvc_band_hz"):
        assert key in params


def test_the_report_states_the_table_controller():
    pid = rehearse("ub-3story", duration=0.5, seed=1).report
    assert pid["table_control"]["control"] == "pid"
    assert pid["table_control"]["gains"]["kp_v_m"] == 1500.0
    assert pid["loading"]["table_model_delay_ms"] is not None
    tvc = rehearse("ub-3story", duration=0.5, seed=1, overrides=TVC).report
    tc = tvc["table_control"]
    assert tc["control"] == "tvc" and tc["tuning"] == "auto"
    assert "identified with the specimen on" in tc["source"]
    assert tc["peak_sensitivity"] <= 2.0 and tc["stable_candidates"] > 0
    # the oil column under the table's moving mass with the storey on: about 84 Hz
    assert 50.0 < tc["identified"]["oil_column_hz"] < 120.0
    # no closed-form model of the table's loop under TVC: the report says so (null)
    assert tvc["loading"]["table_model_delay_ms"] is None
    manual = rehearse("ub-3story", duration=0.5, seed=1,
                      overrides={**TVC, "table.tvc_tuning": "manual"}).report
    assert manual["table_control"]["gains"]["kd_v_m"] == 610.0


@pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")
@pytest.mark.parametrize("tuning", ["auto", "manual"])
def test_tvc_compiled_equals_plain(monkeypatch, tuning):
    compiled, plain = run_both(monkeypatch, "ub-3story", seed=3, duration=1.0,
                               overrides={**TVC, "table.tvc_tuning": tuning})
    assert compiled.report["timing"]["compiled_steps"] == 1000
    assert_same_run(compiled, plain)


@pytest.mark.slow
@pytest.mark.parametrize("motion", MOTIONS, ids=["default", "kanai-tajimi-3"])
def test_tvc_against_pid(motion):
    figures = {}
    for name, overrides in (("pid", {}), ("tvc", TVC)):
        rep = rehearse("ub-3story", motion=motion, overrides=overrides).report
        assert rep["status"] == "completed"
        figures[name] = (rep["tracking"]["table"]["rms_error_pct"],
                         rep["table_fidelity"]["vs_table_target"]["rms_error_pct"])
    (pid_all, pid_band), (tvc_all, tvc_band) = figures["pid"], figures["tvc"]
    assert tvc_all < 0.6 * pid_all, figures
    assert pid_band < 5.0 and tvc_band < 5.0, figures
