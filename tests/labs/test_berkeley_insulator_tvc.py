"""berkeley-insulator's table controller choice (``table.control = pid|tvc``) and TVC's tuning.

PID (the seed's) is the default; TVC runs the lab's manual gains by default
(``table.tvc_tuning = manual``) and offers the tuning at commissioning
(``auto``) every table lab has. The auto tuning's identified table is checked
against the closed form of its oil column, ``sqrt(k_h/m)`` under the platform
and the insulator (the report's ``table.oil_column_hz``, 42.2 Hz): within 10 %
(the fit's model is a single oil column; the insulator's own 5 Hz mode and the
rollers' friction are not in it — measured 40.7 Hz, 3.4 % low).
"""

from __future__ import annotations

import json

from vlab.cli import main
from vlab.rehearsal import rehearse

TVC = {"table.control": "tvc"}


def test_describe_offers_pid_and_tvc_with_manual_gains_by_default(capsys):
    assert main(["describe", "berkeley-insulator", "--json"]) == 0
    params = {q["key"]: q for q in json.loads(capsys.readouterr().out)["parameters"]}
    assert params["table.control"]["value"] == "pid"
    assert params["table.control"]["choices"] == ["pid", "tvc"]
    assert params["table.tvc_tuning"]["value"] == "manual"
    assert params["table.tvc_tuning"]["choices"] == ["auto", "manual"]


def test_the_report_states_the_table_controller():
    pid = rehearse("berkeley-insulator", duration=0.5, seed=1).report
    assert pid["table_control"]["control"] == "pid"
    assert pid["table_control"]["gains"]["kp_v_m"] == 1000.0
    manual = rehearse("berkeley-insulator", duration=0.5, seed=1, overrides=TVC).report
    tc = manual["table_control"]
    assert tc["control"] == "tvc" and tc["tuning"] == "manual"
    assert tc["gains"]["kd_v_m"] == 1000.0 and tc["gains"]["ka_v_s2_m"] == 0.12


def test_auto_tuning_identifies_the_table_with_the_insulator_on():
    rep = rehearse("berkeley-insulator", duration=0.5, seed=1,
                   overrides={**TVC, "table.tvc_tuning": "auto"}).report
    tc = rep["table_control"]
    assert tc["tuning"] == "auto" and "identified with the specimen on" in tc["source"]
    assert tc["peak_sensitivity"] <= 2.0 and tc["stable_candidates"] > 0
    closed_form = rep["table"]["oil_column_hz"]
    assert abs(tc["identified"]["oil_column_hz"] / closed_form - 1) < 0.10, (tc, closed_form)
