"""The generic displacement kind: examples/two_storey_frame (a lab file and an MJCF, no Python)."""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from vlab.cli import main
from vlab.rehearsal import rehearse

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "two_storey_frame"
LAB = EXAMPLE / "two_storey_frame.toml"
# what the lab file and the MJCF say (kept here by hand: the truth is computed from them)
M_N, K_N, C_N = (1500.0, 1000.0), (8e5, 1e6), (1000.0, 800.0)
M_E, C_E, K_E = 10.0, 4000.0, 4e5


def _whole():
    m1, m2 = M_N[0] + M_E, M_N[1]
    K = np.array([[K_N[0] + K_E + K_N[1], -K_N[1]], [-K_N[1], K_N[1]]])
    C = np.array([[C_N[0] + C_E + C_N[1], -C_N[1]], [-C_N[1], C_N[1]]])
    return np.diag([m1, m2]), C, K


def test_first_mode_is_the_closed_form(tmp_path):
    res = rehearse(str(LAB), duration=0.5, ideal=True, seed=1)
    (m1, m2), K = np.diag(_whole()[0]), _whole()[2]
    # det(K − ω² M) = 0:  m1 m2 ω⁴ − (K11 m2 + K22 m1) ω² + (K11 K22 − K12²) = 0
    a, b, c = m1 * m2, -(K[0, 0] * m2 + K[1, 1] * m1), K[0, 0] * K[1, 1] - K[0, 1] ** 2
    w2 = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    f1 = math.sqrt(w2) / (2 * math.pi)
    f2 = math.sqrt((-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)) / (2 * math.pi)
    got, got2 = res.report["structure"]["modes_hz"]
    print(f"modes: lab {got}, {got2} Hz, closed form {f1:.6f}, {f2:.6f} Hz")
    assert got == pytest.approx(f1, rel=1e-6) and got2 == pytest.approx(f2, rel=1e-6)
    # the figures LAB_GUIDE prints, to their last digit
    assert (f1, f2) == pytest.approx((3.1156, 7.2476), abs=5e-5)
    assert res.report["structure"]["specimen"] == {"mass_kg": M_E, "damping_n_s_m": C_E,
                                                   "stiffness_n_m": K_E}


def test_ideal_rehearsal_is_the_exact_response():
    res = rehearse(str(LAB), duration=6.0, ideal=True, seed=1)
    rec = res.record
    dt = res.report["timing"]["dt_control_s"]
    ground = np.concatenate([[0.0], rec["ground_acc"]])
    M, C, K = _whole()
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    B = np.array([[0.0], [0.0], [-1.0], [-1.0]])
    _, y, _ = signal.lsim((A, B, np.hstack([np.eye(2), np.zeros((2, 2))]), np.zeros((2, 1))),
                          ground, dt * np.arange(len(ground)))
    for i in range(2):
        want = y[1:, i]
        for half in ("hybrid", "reference"):
            err = 100 * np.sqrt(np.mean((rec[f"{half}.floor{i + 1}.disp"] - want) ** 2)) / np.max(np.abs(want))
            print(f"{half}.floor{i + 1}.disp: {err:.3g} % of peak")
            # LAB_GUIDE: "within 0.01 % of their peak". Hybrid: the central-difference
            # integrator's O(dt²) error (measured 0.007–0.008 %; bound 0.03 %, 3× the guide's
            # figure); reference: exact to round-off (measured 7e-14 %)
            assert err < (0.03 if half == "hybrid" else 1e-9)


def test_realistic_rehearsal_completes_with_the_servo_loop(tmp_path):
    res = rehearse(str(LAB), duration=2.0, seed=1)
    assert res.status == "completed"
    assert res.report["limits"]["actuator"]["force"][0] > 0
    assert 1.0 < res.report["tracking"]["actuator"]["delay_ms"] < 20.0


@pytest.mark.parametrize("compensator,floors_pct", [("none", 20.0), ("polynomial", 2.4)])
def test_the_guides_realistic_figures(compensator, floors_pct):
    """LAB_GUIDE: "realistic, the actuator lags about 4.4 ms and the floors are ~20 % off
    without compensation, ~2.4 % with --compensator polynomial (10 s, seed 1)"."""
    res = rehearse(str(LAB), duration=10.0, seed=1, compensator=compensator)
    assert res.status == "completed"
    if compensator == "none":
        # "about 4.4 ms" (measured 4.43 ms): ±0.2 ms, 4× the figure's rounding
        assert res.report["tracking"]["actuator"]["delay_ms"] == pytest.approx(4.4, abs=0.2)
    # "~20 %" and "~2.4 %" (measured 19.1–19.9 % and 2.29–2.36 % over the four outputs):
    # ±25 %, what "~" allows; a lag twice as long or a compensator that did nothing fails
    for name, acc in res.accuracy.items():
        assert acc["rms_error_pct"] == pytest.approx(floors_pct, rel=0.25), name


def test_editing_the_mjcf_changes_both_halves(tmp_path):
    d = tmp_path / "lab"
    shutil.copytree(EXAMPLE, d)
    xml = d / "first_storey_brace.xml"
    xml.write_text(xml.read_text().replace('stiffness="400000"', 'stiffness="800000"'))
    res = rehearse(str(d / LAB.name), duration=0.5, ideal=True)
    assert res.report["structure"]["specimen"]["stiffness_n_m"] == 8e5
    assert res.report["structure"]["modes_hz"][0] > rehearse(str(LAB), duration=0.5, ideal=True
                                                             ).report["structure"]["modes_hz"][0]


def _variant(tmp_path, old, new, xml_old=None, xml_new=None):
    d = tmp_path / "lab"
    shutil.copytree(EXAMPLE, d)
    f = d / LAB.name
    text = f.read_text()
    if old is not None:
        assert re.search(old, text, flags=re.M), old
        f.write_text(re.sub(old, new, text, count=1, flags=re.M))
    if xml_old is not None:
        x = d / "first_storey_brace.xml"
        x.write_text(x.read_text().replace(xml_old, xml_new))
    return f


@pytest.mark.parametrize("old,new,xml_old,xml_new,message", [
    (r"^dof = 1", "dof = 3", None, None, r"\[partition\] dof = 3: expected a whole number 1..2"),
    (r"^masses = .*$", "masses = [1500.0]", None, None, r"\[substructure\] stiffnesses: 2 values; expected 1"),
    (r"^masses = .*$", "masses = [1500.0, -1.0]", None, None, r"\[substructure\] masses = \[1500.0, -1.0\]: expected positive"),
    (r"^masses = .*$", "mass = [[1.0, 0.0]]", None, None, r"\[substructure\]: give either a shear building"),
    (r'^joint = "specimen"', 'joint = "brace"', None, None, r"no slide or hinge joint named 'brace'"),
    (r'^integrator = .*$', 'integrator = "leapfrog"', None, None, r"\[partition\] integrator = 'leapfrog': unknown; allowed: central-difference"),
    (r"^kp = .*$", "kp = 'fast'", None, None, r"\[parameters.actuator\] kp: actuator.kp='fast': expected a number in V/m"),
    (r"^kp = .*$", "gain = 1.0", None, None, r"\[parameters.actuator\] gain: not a parameter of a displacement lab"),
    (r"^joint = ", "joints = ", None, None, r"\[specimen\] joints: unknown key; allowed: actuator, file, joint"),
    (None, None, 'dyntype="integrator" ', '', r"actuator 'actuator' is not an oil column"),
])
def test_malformed_displacement_lab_files(tmp_path, capsys, old, new, xml_old, xml_new, message):
    f = _variant(tmp_path, old, new, xml_old, xml_new)
    assert main(["rehearse", str(f), "--ideal", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert re.search(message, err), err
