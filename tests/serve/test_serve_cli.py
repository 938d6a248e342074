"""``vlab serve`` and ``vlab describe --json`` on the command line (no client needed)."""

import json

from vlab.cli import main


def test_describe_json_gives_what_a_client_needs(capsys):
    assert main(["describe", "lehigh-3story", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["interface"] == ["floor1", "floor2", "floor3"]
    sub, spec = d["substructure"], d["specimen"]
    assert set(sub) >= {"dofs", "mass", "damping", "stiffness", "ground_influence"}
    assert set(spec) >= {"mass", "damping", "stiffness"}
    assert len(spec["stiffness"]) == 3 and spec["mass"][0][0] > spec["mass"][1][1]  # bracing mass


def test_describe_json_of_a_lab_that_cannot_be_served_has_no_interface(capsys):
    assert main(["describe", "jhu-4story", "--json"]) == 0
    assert "interface" not in json.loads(capsys.readouterr().out)


def test_serve_bad_input_is_one_line_and_exit_2(capsys):
    assert main(["serve", "berkeley-insulator"]) == 2
    err = capsys.readouterr().err
    assert "cannot be served" in err and "Traceback" not in err and err.count("\n") == 1
    assert main(["serve", "vrths-benchmark", "--idle-timeout", "0"]) == 2
    assert "--idle-timeout 0.0 s" in capsys.readouterr().err
    assert main(["serve", "lehigh-3story", "--ideal"]) == 2
    assert "passive-on" in capsys.readouterr().err


def test_serve_stiffness_and_motion_bad_input_is_one_line_and_exit_2(capsys):
    assert main(["serve", "vrths-benchmark", "--stiffness", "measured"]) == 2
    err = capsys.readouterr().err
    assert "--stiffness 'measured'" in err and "identified, nominal" in err and err.count("\n") == 1
    short = "synthetic:clough-penzien?duration=1&omega_g=15.6&zeta_g=0.6&seed=3"
    assert main(["serve", "vrths-benchmark", "--ideal", "--motion", short,
                 "--max-duration", "5"]) == 2
    err = capsys.readouterr().err
    assert "shorter than the test" in err and err.count("\n") == 1
    assert main(["serve", "vrths-benchmark", "--pga", "0.2"]) == 2
    assert "without --motion" in capsys.readouterr().err
