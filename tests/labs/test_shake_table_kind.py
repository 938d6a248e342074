"""The generic shake-table kind: examples/frame_on_table* (a lab file and an MJCF, no Python).

The exact responses here are independent of vlab: the whole building's M, C, K
are written by hand from the examples' numbers (kept below; the truth is what
the MJCF and the TOML say) and integrated by ``scipy.signal.lsim`` (linear
interpolation of the input between samples: exact for the piecewise-linear
ground motion the loop applies) — neither vlab's linearisation nor its
reference simulation is used.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from vlab.cli import main
from vlab.rehearsal import rehearse

from tests.support_lab import support_lab

ROOT = Path(__file__).resolve().parents[2] / "examples"
TABLE_ONLY = ROOT / "frame_on_table" / "frame_on_table.toml"
FORCE = ROOT / "frame_on_table_force" / "frame_on_table_force.toml"
#: what the examples' files say: every floor 300 kg, every storey 6e5 N/m and 1200 N·s/m
M_FLOOR, K_STOREY, C_STOREY = 300.0, 6.0e5, 1200.0


def _shear(n: int):
    """M, C, K of an n-storey uniform shear building (floor 1 first), by hand."""
    M = M_FLOOR * np.eye(n)
    T = 2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    T[-1, -1] = 1.0
    return M, C_STOREY * T, K_STOREY * T


def _exact(n: int, ground: np.ndarray, dt: float):
    """Displacements relative to the base and absolute accelerations, from rest (lsim)."""
    M, C, K = _shear(n)
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ C]])
    B = np.concatenate([np.zeros(n), -np.ones(n)])[:, None]
    Cout = np.block([[np.eye(n), np.zeros((n, n))], [-Mi @ K, -Mi @ C]])
    _, y, _ = signal.lsim((A, B, Cout, np.zeros((2 * n, 1))), ground, dt * np.arange(len(ground)))
    return y[:, :n], y[:, n:]


def _rms_pct(got: np.ndarray, want: np.ndarray) -> float:
    return 100 * float(np.sqrt(np.mean((got - want) ** 2)) / np.sqrt(np.mean(want ** 2)))


def _check_against_exact(res, n: int, tol_pct: float, halves=("hybrid", "reference")):
    rec = res.record
    dt = res.report["timing"]["dt_control_s"]
    # the motion the report says was applied: the table's imposed acceleration, from rest
    applied = np.concatenate([[0.0], rec["table.measured"]])
    assert np.allclose(rec["table.measured"], rec["ground_acc"])
    x, a = _exact(n, applied, dt)
    for i in range(n):
        for q, want in (("disp", x[1:, i]), ("abs_acc", a[1:, i])):
            for half in halves:
                err = _rms_pct(rec[f"{half}.floor{i + 1}.{q}"], want)
                print(f"{half}.floor{i + 1}.{q}: {err:.4f} % RMS")
                assert err < tol_pct


def test_modes_are_the_closed_form():
    """The lab's whole-structure modes are the closed form of the uniform shear building.

    ``ω_j = 2 sqrt(k/m) sin((2j − 1)π / (2(2n + 1)))`` for n = 3 (table only) and
    n = 4 (force partition); tolerance 1e-6 relative (eigenvalues of exact matrices,
    linearised from the MJCF by exact central differences of linear springs).
    """
    for lab, n in ((TABLE_ONLY, 3), (FORCE, 4)):
        res = rehearse(str(lab), duration=0.2, ideal=True, seed=1)
        j = np.arange(1, n + 1)
        want = 2 * np.sqrt(K_STOREY / M_FLOOR) * np.sin((2 * j - 1) * np.pi / (2 * (2 * n + 1))) / (2 * np.pi)
        got = res.report["structure"]["modes_hz"]
        print(lab.name, got, want)
        assert got == pytest.approx(want, rel=1e-6)


@pytest.mark.slow
def test_table_only_ideal_is_the_exact_response():
    """frame_on_table --ideal: every floor within 1 % RMS of the exact response (8 s).

    The ideal table imposes the ground acceleration exactly (as apparent gravity
    on the welded-table model); what remains is MuJoCo's RK4 on the storeys and
    the trapezoidal hold of the acceleration over a step, far below 1 % (the
    measured figures are about 0.005 %).
    """
    res = rehearse(str(TABLE_ONLY), duration=8.0, ideal=True, seed=1)
    assert res.report["status"] == "completed"
    _check_against_exact(res, 3, 1.0)


@pytest.mark.slow
def test_force_partition_ideal_is_the_exact_response():
    """frame_on_table_force --ideal: all four floors within 1 % RMS of the exact 4-storey response.

    The ideal force actuator applies the computed storey 3's force exactly
    (trapezoidal mean over the step), the computed storeys take floor 2's
    exact acceleration one step behind the physical side (explicit coupling):
    about 0.1 % RMS; 1 % leaves room for the integrator's error without hiding
    a wrong coupling (a missing storey or mass gives tens of per cent).
    """
    res = rehearse(str(FORCE), duration=8.0, ideal=True, seed=1)
    assert res.report["status"] == "completed"
    _check_against_exact(res, 4, 1.0)


@pytest.mark.slow
def test_table_only_realistic_tracks_and_matches_the_produced_motion():
    """frame_on_table, realistic table (10 s): completes, reports ``tracking.table``.

    Figures (seed 1): acceleration delay ≈ 4 ms, RMS error ≈ 30 % (the PID + ΔP
    servo leaves the 15–120 Hz content of the record, the oil column's mode,
    untracked), peak error < 5 %. Bounds: delay 1–10 ms, RMS < 50 %. The floors
    against the exact response to the acceleration the table produced (its
    velocity increments) within 2 % RMS (sensor noise and the hold).
    """
    res = rehearse(str(TABLE_ONLY), duration=10.0, seed=1)
    rep = res.report
    print(json.dumps(rep["tracking"]), json.dumps(rep["accuracy"]))
    assert rep["status"] == "completed"
    t = rep["tracking"]["table"]
    assert 1.0 < t["delay_ms"] < 10.0
    assert t["rms_error_pct"] < 50.0
    assert set(rep["limits"]) == {"table"}
    for name, acc in rep["accuracy"].items():
        assert acc["rms_error_pct"] < 2.0, name


def test_describe_plan_and_a_stuck_lvdt(tmp_path, capsys):
    """``vlab describe``, ``vlab plan`` and ``--fault sensor-stuck:table@1`` on the table-only lab.

    A stuck table LVDT leaves the servo blind: the test must stop by an
    interlock or a watchdog (exit 3), with the fault in ``report.json``.
    """
    assert main(["describe", str(TABLE_ONLY), "--json"]) == 0
    desc = json.loads(capsys.readouterr().out)
    assert "table.kp" in json.dumps(desc)
    assert main(["plan", str(TABLE_ONLY), "--duration", "5", "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    assert {"table.stroke", "table.velocity", "table.force", "table.oil_flow"} <= set(plan["demands"])
    assert plan["max_safe_scale"] > 1.0
    out = tmp_path / "run"
    code = main(["rehearse", str(TABLE_ONLY), "--duration", "6", "--fault", "sensor-stuck:table@1",
                 "--out", str(out)])
    rep = json.loads((out / "report.json").read_text())
    print(rep["abort_reason"], rep.get("faults"))
    assert code == 3 and rep["status"] == "aborted"
    assert "sensor-stuck" in json.dumps(rep["faults"])


def test_plan_of_the_force_lab_has_both_actuators(capsys):
    """``vlab plan`` on the force lab predicts the force actuator's demands too."""
    assert main(["plan", str(FORCE), "--duration", "5", "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    assert {"table.stroke", "force.force", "force.velocity"} <= set(plan["demands"])


@pytest.mark.parametrize("old, new, message", [
    ("kp = 1000.0", "kpp = 1000.0", r"\[table\] kpp: unknown key; allowed: "),
    ("kp = 1000.0", "kp = \"fast\"", r"\[table\] kp"),
    ('type = "table"', 'type = "split"', r"\[partition\] type = 'split': expected one of table, force, unified"),
    ('type = "table"', 'type = "unified"', r"\[specimen\] joints = .*: partition type 'unified' builds one storey"),
    ('"storey3"]', '"storey9"]', r"no slide joint named 'storey9'"),
    ("rate_hz = 1000.0", "rate_hz = 10.0", r"\[parameters.loop\] rate_hz"),
])
def test_bad_lab_files_exit_2_with_one_line(tmp_path, capsys, old, new, message):
    """A bad key or value: exit status 2, one line on stderr naming it."""
    d = tmp_path / "lab"
    shutil.copytree(TABLE_ONLY.parent, d)
    f = d / TABLE_ONLY.name
    text = f.read_text()
    assert old in text
    f.write_text(text.replace(old, new, 1))
    assert main(["rehearse", str(f), "--ideal", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    print(err)
    assert len(err.splitlines()) == 1 and re.search(message, err), err


def test_table_partition_with_a_computed_support(tmp_path):
    """The frame on a computed SDOF support (berkeley's family), --ideal, against the exact response.

    Support: 4000 kg, 4e6 N/m, 4000 N·s/m, computed; the frame's 50 kg base
    plate rides on it (the load cell measures its inertia with the storeys').
    The whole structure by hand is a 4-storey shear building whose first
    storey is the support and whose first floor is 4050 kg; floors numbered
    support first, displacements relative to the ground. Tolerance 1 % RMS:
    the ideal table extrapolates the support's acceleration over the step
    (explicit coupling, second order), measured ≈ 0.1 %.
    """
    res = rehearse(str(support_lab(tmp_path)), duration=6.0, ideal=True, seed=1)
    assert res.report["status"] == "completed"
    rec = res.record
    dt = res.report["timing"]["dt_control_s"]
    M = np.diag([4050.0, M_FLOOR, M_FLOOR, M_FLOOR])
    k = np.array([4.0e6, K_STOREY, K_STOREY, K_STOREY])
    c = np.array([4000.0, C_STOREY, C_STOREY, C_STOREY])

    def storeys(v):
        out = np.diag(v + np.append(v[1:], 0.0))
        return out - np.diag(v[1:], 1) - np.diag(v[1:], -1)
    K, C = storeys(k), storeys(c)
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((4, 4)), np.eye(4)], [-Mi @ K, -Mi @ C]])
    B = np.concatenate([np.zeros(4), -np.ones(4)])[:, None]
    Cout = np.block([[np.eye(4), np.zeros((4, 4))], [-Mi @ K, -Mi @ C]])
    ground = np.concatenate([[0.0], rec["ground_acc"]])
    _, y, _ = signal.lsim((A, B, Cout, np.zeros((8, 1))), ground, dt * np.arange(len(ground)))
    for i in range(4):
        for q, want in (("disp", y[1:, i]), ("abs_acc", y[1:, 4 + i])):
            for half in ("hybrid", "reference"):
                err = _rms_pct(rec[f"{half}.floor{i + 1}.{q}"], want)
                print(f"{half}.floor{i + 1}.{q}: {err:.4f} % RMS")
                assert err < 1.0
