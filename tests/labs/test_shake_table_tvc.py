"""The shake-table kind's table under TVC tuned at commissioning (vlab/labs/shake_table/commissioning.py).

What a user of a lab file gets: ``table.control = tvc`` by default, its gains
tuned on the table identified with the specimen on, stated in the report; the
identification done once for identical inputs; ``manual`` taking the file's
gains; PID still there. The improvement is checked on two motions the tuning
never saw (the example's default and a Kanai-Tajimi record of another seed),
each against the PID servo the example ships: TVC's acceleration RMS error over
the motion's band at most half the PID's and under 8 % (measured: 5.2 % vs
15.0 % and about the same on the second motion; the bound leaves room for
other records, not for losing the gain), and its delay under 2 ms (PID: 2.4 ms).
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from vlab.cli import main
from vlab.labs import get_preset
from vlab.labs.shake_table import commissioning
from vlab.loading.tvc import TVCSettings
from vlab.params import ParamSet
from vlab.rehearsal import rehearse

ROOT = Path(__file__).resolve().parents[2] / "examples"
TABLE_ONLY = ROOT / "frame_on_table" / "frame_on_table.toml"


def test_tvc_is_the_default_and_describe_names_its_parameters(capsys):
    assert main(["describe", str(TABLE_ONLY), "--json"]) == 0
    params = {q["key"]: q for q in json.loads(capsys.readouterr().out)["parameters"]}
    assert params["table.control"]["value"] == "tvc"
    assert params["table.control"]["choices"] == ["pid", "tvc"]
    assert params["table.tvc_tuning"]["value"] == "auto"
    assert "identified table FRF" in params["table.tvc_tuning"]["meaning"]
    for key in ("table.tvc_kd", "table.tvc_ka", "table.tvc_lead_s", "table.tvc_band_hz"):
        assert key in params


def test_the_report_states_the_tuned_gains_and_where_they_came_from(capsys):
    res = rehearse(str(TABLE_ONLY), duration=1.0, seed=1)
    tc = res.report["table_control"]
    assert tc["control"] == "tvc" and tc["tuning"] == "auto"
    assert "identified with the specimen on" in tc["source"]
    assert tc["peak_sensitivity"] <= 2.0 and tc["stable_candidates"] > 0
    # the identified oil column is the file's: k_h = 1.1e8 N/m under the moving mass
    assert 40.0 < tc["identified"]["oil_column_hz"] < 75.0
    assert tc["gains"]["kvf_v_s_m"] > 0 and tc["gains"]["kaf_v_s2_m"] > 0
    from vlab.report import format_report
    text = format_report(res.report)
    assert re.search(r"table ctrl  TVC \(auto\) K_d [\d.]+ V/m", text)


@pytest.fixture()
def counted(monkeypatch):
    """Count the commissioning experiments (in-process caches emptied, disk cache off)."""
    calls = []
    real = commissioning.identification_run
    monkeypatch.setenv("VLAB_CACHE", "off")
    commissioning._identified.cache_clear()
    commissioning._tuned.cache_clear()

    def run(lab, p):
        calls.append(1)
        return real(lab, p)
    monkeypatch.setattr(commissioning, "identification_run", run)
    yield calls
    commissioning._identified.cache_clear()
    commissioning._tuned.cache_clear()


def test_identical_inputs_identify_once_and_the_controller_keys_do_not_count(counted):
    pr = get_preset(str(TABLE_ONLY))
    lab = pr.kind
    p = ParamSet(pr.params)
    a = commissioning.table_control(lab, p)
    b = commissioning.table_control(lab, ParamSet(pr.params, {"table.tvc_band_hz": 20.0}))
    commissioning.table_control(lab, ParamSet(pr.params, {"table.tvc_tuning": "manual"}))
    assert len(counted) == 1
    assert a[0] != b[0]                                  # another band, other gains
    commissioning.table_control(lab, ParamSet(pr.params, {"sensors.acc_noise": 0.03}))
    assert len(counted) == 2                             # the experiment changed


def test_manual_takes_the_lab_files_gains_and_pid_the_servo():
    pr = get_preset(str(TABLE_ONLY))
    lab = pr.kind
    p = ParamSet(pr.params, {"table.tvc_tuning": "manual", "table.tvc_kd": 800.0,
                             "table.tvc_ka": 0.01, "table.tvc_lead_s": 0.002,
                             "table.tvc_velocity_feedforward": 1.0})
    s, info = commissioning.table_control(lab, p)
    spec = lab.actuator_specs(p)[0]
    kvf = spec.voltage_limit_v / spec.velocity_capacity_m_s
    assert s == TVCSettings(kd=800.0, ka=0.01, kvf=kvf, kaf=0.002 * kvf)
    assert info["tuning"] == "manual" and info["gains"]["kd_v_m"] == 800.0
    s, info = commissioning.table_control(lab, ParamSet(pr.params, {"table.control": "pid"}))
    assert s is None and info == {"control": "pid", "gains": {
        "kp_v_m": 1000.0, "ki_v_m_s": 0.0, "kd_v_s_m": 0.0, "velocity_feedforward": 1.0,
        "dp_gain_v_n": 6e-5}, "source": "the lab's parameters"}


@pytest.mark.parametrize("old, new, message", [
    ('control = "tvc"', 'control = "mpc"',
     r"\[table\] control = 'mpc': unknown; allowed: pid, tvc"),
    ('tvc_tuning = "auto"', 'tvc_tuning = "magic"',
     r"\[table\] tvc_tuning = 'magic': unknown; allowed: auto, manual"),
    ("kp = 1000.0", "kp = 1000.0\ntvc_band_hz = 0.1", r"\[table\] tvc_band_hz"),
])
def test_bad_control_keys_exit_2_with_one_line(tmp_path, capsys, old, new, message):
    d = tmp_path / "lab"
    shutil.copytree(TABLE_ONLY.parent, d)
    f = d / TABLE_ONLY.name
    assert old in f.read_text()
    f.write_text(f.read_text().replace(old, new, 1))
    assert main(["rehearse", str(f), "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err), err


@pytest.mark.slow
@pytest.mark.parametrize("motion", [None, "synthetic:kanai-tajimi?duration=12&seed=5"])
def test_tvc_tracks_the_band_better_than_pid_on_two_motions(motion):
    fid = {}
    for control in ("pid", "tvc"):
        rep = rehearse(str(TABLE_ONLY), motion=motion, duration=12.0, seed=3,
                       overrides={"table.control": control}).report
        assert rep["status"] == "completed"
        fid[control] = rep["table_fidelity"]["vs_table_target"]
    print(json.dumps(fid))
    assert fid["tvc"]["rms_error_pct"] <= 0.5 * fid["pid"]["rms_error_pct"]
    assert fid["tvc"]["rms_error_pct"] < 8.0
    assert abs(fid["tvc"]["delay_ms"]) < 2.0


@pytest.mark.slow
def test_a_table_compensator_is_given_the_tuned_loop_not_the_pid_one():
    """Under TVC the table compensator's model is the tuned loop on the identified FRF.

    Given the PID loop's first-order model (delay 1/(k_p K_v)), model-based led the
    table by 6.5 ms (22 % RMS over the band) and the Smith predictor tripped the
    table's force limit in 34 ms; with the tuned loop (a 0.86 ms delay, the phase
    slope over 0.5–10 Hz) model-based tracks better than no compensation
    (measured 3.0 % vs 5.2 %, delay 0.66 ms) and Smith completes.
    """
    lab = get_preset(str(TABLE_ONLY)).kind
    p = ParamSet(get_preset(str(TABLE_ONLY)).params, {})
    plant = lab.table_plant(p)
    assert 0.0 < plant.delay_s < 2e-3
    figures = {}
    for comp in ("none", "model-based", "smith"):
        rep = rehearse(str(TABLE_ONLY), duration=10.0, seed=1, compensator=comp).report
        assert rep["status"] == "completed", (comp, rep["abort_reason"])
        figures[comp] = rep["table_fidelity"]["vs_table_target"]
    assert figures["model-based"]["rms_error_pct"] < figures["none"]["rms_error_pct"], figures
    assert abs(figures["model-based"]["delay_ms"]) < 1.5, figures
