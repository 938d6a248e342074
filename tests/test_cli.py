"""The command line: the contract of PRODUCT.md, and bad input → exit 2, one line."""

import csv
import json
import subprocess
import sys

import pytest

from vlab.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "vlab", *args], capture_output=True, text=True,
                          timeout=600)


def test_labs_lists_the_presets(capsys):
    assert main(["labs", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {"id": "jhu-4story"}.items() <= rows[0].items()
    assert rows[0]["partition"] == "force"


def test_describe_lists_parameters_with_units(capsys):
    assert main(["describe", "jhu-4story", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    keys = {p["key"]: p for p in d["parameters"]}
    assert keys["table.piston_area"]["unit"] == "m²"
    assert "pseudo-inverse" in d["compensators"] and "none" in d["compensators"]
    assert d["actuators"] == ["table", "force"]


def test_rehearse_writes_report_and_histories(tmp_path):
    out = tmp_path / "out"
    p = run("rehearse", "jhu-4story", "--duration", "3", "--seed", "2", "--out", str(out), "--mat")
    assert p.returncode == 0, p.stderr
    assert "real-time factor" in p.stdout
    rep = json.loads((out / "report.json").read_text())
    for key in ("lab", "status", "abort_reason", "motion", "timing", "tracking", "accuracy",
                "peaks", "limits"):
        assert key in rep
    assert set(rep["tracking"]) == {"table", "force"}
    assert set(rep["tracking"]["force"]) == {"delay_ms", "rms_error_pct", "peak_error_pct"}
    assert rep["limits"]["force"]["stroke"][1] == pytest.approx(0.1)
    for k in ("dt_control_s", "dt_physics_s", "simulated_s", "wall_s", "real_time_factor"):
        assert k in rep["timing"]
    with open(out / "histories.csv") as fh:
        header = next(csv.reader(fh))
    assert header[:2] == ["time", "ground_acc"]
    for col in ("hybrid.floor1.disp", "hybrid.floor4.abs_acc", "reference.floor4.abs_acc",
                "table.target", "table.command", "table.measured", "force.target",
                "force.command", "force.measured"):
        assert col in header
    assert (out / "histories.mat").exists()


def test_aborted_rehearsal_exits_3_and_writes_outputs(tmp_path):
    p = run("rehearse", "--set", "table.stroke=0.004", "--out", str(tmp_path))
    assert p.returncode == 3, p.stderr
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["status"] == "aborted" and "stroke limit" in rep["abort_reason"]


def _bad(tmp_path, *args):
    p = run(*args)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    return lines[0]


def test_bad_inputs_exit_2_with_one_line(tmp_path):
    at2 = tmp_path / "bad.AT2"
    at2.write_text("title\nevent\nACCELERATION TIME SERIES IN UNITS OF G\nNPTS= 10, DT= .01 SEC\n0.1 0.2 x\n")
    csvf = tmp_path / "bad.csv"
    csvf.write_text("time,acc\n0,0.1\n0.01,abc\n")
    assert "bad.AT2" in _bad(tmp_path, "rehearse", "--motion", str(at2))
    assert "bad.csv" in _bad(tmp_path, "rehearse", "--motion", str(csvf))
    assert "unknown lab 'nope'" in _bad(tmp_path, "rehearse", "nope")
    assert "unknown parameter 'table.nope'" in _bad(tmp_path, "rehearse", "--set", "table.nope=1")
    msg = _bad(tmp_path, "rehearse", "--set", "table.kp=fast")
    assert "table.kp='fast'" in msg and "number" in msg
    assert "does not divide" in _bad(tmp_path, "rehearse", "--set", "loop.dt_physics_s=0.0003")
    assert "unknown compensator" in _bad(tmp_path, "rehearse", "--compensator", "magic")
    assert "--pga" in _bad(tmp_path, "rehearse", "--pga", "-1")


def test_export_mjcf_round_trips(tmp_path):
    import mujoco
    f = tmp_path / "jhu.xml"
    assert main(["export-mjcf", "jhu-4story", str(f)]) == 0
    m = mujoco.MjModel.from_xml_path(str(f))
    assert m.nu == 2 and m.nq == 3


def test_stability_prints_every_figure_a_lab_states(monkeypatch, capsys):
    """The text output names the currents-held and dampers-removed figures a Lehigh result has."""
    import vlab.planning as planning
    res = {"lab": "lehigh-9story", "stable": True, "compensator": "mimo-model-based",
           "critical_delay_ms": 2.77, "critical_frequency_hz": 7.06, "expected_delay_ms": 0.33,
           "margin_ms": 2.44, "assumptions": "the dampers under their law",
           "critical_delay_currents_held_ms": 2.19, "critical_delay_dampers_removed_ms": 3.12,
           "monte_carlo": None}
    monkeypatch.setattr(planning, "stability_lab", lambda *a, **k: res)
    assert main(["stability", "lehigh-9story"]) == 0
    out = capsys.readouterr().out
    assert "critical delay 2.77 ms" in out
    assert "currents held at the rehearsal's levels: critical delay 2.19 ms" in out
    assert "without the dampers: critical delay 3.12 ms" in out
