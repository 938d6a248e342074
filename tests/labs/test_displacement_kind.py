"""The generic displacement kind with N channels: examples/two_actuator_frame (TOML + MJCF only).

The truth is a four-storey shear building assembled here by hand from the numbers the lab file
and the MJCF state (not with vlab's linearisation or reference code) and integrated exactly
(``scipy.signal.lsim``: the state-space solution with the input linear between samples).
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

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "two_actuator_frame"
LAB = EXAMPLE / "two_actuator_frame.toml"
# what the lab file says (numerical part) and what the MJCF says (physical storeys 1–2)
M_NUM = (2000.0, 2000.0, 2000.0, 1500.0)
K_NUM = (2e5, 2e5, 1.6e6, 1.2e6)
C_NUM = (500.0, 500.0, 3000.0, 2500.0)
M_PHYS, K_PHYS, C_PHYS = 50.0, 1.4e6, 1.0e4


def _shear(m, k, c):
    """Mass, damping and stiffness matrices of a shear building (floor 1 first), by hand."""
    n = len(m)
    K, C = np.zeros((n, n)), np.zeros((n, n))
    for i in range(n):
        K[i, i] += k[i]
        C[i, i] += c[i]
        if i + 1 < n:
            K[i, i] += k[i + 1]
            C[i, i] += c[i + 1]
            K[i, i + 1] = K[i + 1, i] = -k[i + 1]
            C[i, i + 1] = C[i + 1, i] = -c[i + 1]
    return np.diag(m), C, K


def _whole():
    m = [M_NUM[0] + M_PHYS, M_NUM[1] + M_PHYS, M_NUM[2], M_NUM[3]]
    k = [K_NUM[0] + K_PHYS, K_NUM[1] + K_PHYS, K_NUM[2], K_NUM[3]]
    c = [C_NUM[0] + C_PHYS, C_NUM[1] + C_PHYS, C_NUM[2], C_NUM[3]]
    return _shear(m, k, c)


def _truth(ground: np.ndarray, dt: float):
    """Relative displacements and absolute accelerations of the whole building, exactly."""
    M, C, K = _whole()
    n = M.shape[0]
    mk, mc = np.linalg.solve(M, K), np.linalg.solve(M, C)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-mk, -mc]])
    B = np.concatenate([np.zeros(n), -np.ones(n)])[:, None]
    Cout = np.vstack([np.hstack([np.eye(n), np.zeros((n, n))]), np.hstack([-mk, -mc])])
    _, y, _ = signal.lsim((A, B, Cout, np.zeros((2 * n, 1))), ground, dt * np.arange(len(ground)))
    return y[:, :n], y[:, n:]       # the absolute acceleration ẍ + ü_g = −M⁻¹(C ẋ + K x)


def _errors(res) -> dict:
    """RMS error of every hybrid floor against the independent truth, % of the truth's RMS."""
    rec = res.record
    dt = res.report["timing"]["dt_control_s"]
    ground = np.concatenate([[0.0], rec["ground_acc"]])
    x, a = _truth(ground, dt)
    out = {}
    for i in range(4):
        for name, want in (("disp", x[1:, i]), ("abs_acc", a[1:, i])):
            got = rec[f"hybrid.floor{i + 1}.{name}"]
            out[f"floor{i + 1}.{name}"] = 100 * np.sqrt(np.mean((got - want) ** 2)) / np.sqrt(np.mean(want ** 2))
    return out


@pytest.fixture(scope="module")
def ideal_run():
    return rehearse(str(LAB), duration=8.0, ideal=True, seed=1)


@pytest.fixture(scope="module")
def realistic_run():
    return rehearse(str(LAB), duration=8.0, seed=1)


@pytest.mark.slow
def test_ideal_follows_the_independent_exact_response(ideal_run):
    """``--ideal``: every floor within 1 % RMS of the exact whole-building response.

    The error is the RMS difference over the RMS of the exact response (stricter than the
    peak). 1 % leaves room for the central-difference integration of the numerical part at
    1 kHz (period error ~ (ωΔt)²/24 at the 8.2 Hz top mode) and the second-order backward
    differences of the prescribed motion; measured ≈ 0.009 % (displacements) and ≤ 0.06 %
    (accelerations); 0.07 % and 0.23 % with the first-order differences it had before.
    """
    errs = _errors(ideal_run)
    print({k: round(v, 4) for k, v in errs.items()})
    assert ideal_run.status == "completed"
    assert max(errs.values()) < 1.0, errs
    # the linearised specimen is read from the MJCF: the same frame as the hand model
    spec = ideal_run.report["structure"]["specimen"]
    assert np.allclose(spec["mass_kg"], np.eye(2) * M_PHYS)
    assert np.allclose(spec["stiffness_n_m"], [[2 * K_PHYS, -K_PHYS], [-K_PHYS, K_PHYS]])
    M, _, K = _whole()
    w = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(M, K)).real)) / (2 * np.pi)
    assert ideal_run.report["structure"]["modes_hz"] == pytest.approx(w, rel=1e-6)


@pytest.mark.slow
def test_realistic_with_the_default_compensators_within_ten_percent(realistic_run):
    """Servo-hydraulic channels with the lab's default compensator (model-based) on both.

    Every floor within 10 % RMS (of the exact response's RMS) — the task's bound for a
    compensated realistic loop with sensor noise; measured ≈ 0.7 % (displacements) and ≈ 2.7 %
    (accelerations). Uncompensated the ~5 ms
    servo lag leaves ≈ 25 % (the critical delay is 8 ms: the test stays stable).
    """
    res = realistic_run
    errs = _errors(res)
    print({k: round(v, 3) for k, v in errs.items()})
    assert res.status == "completed"
    assert res.report["compensator"] == "model-based"     # the one given, copied to every channel
    assert max(v for k, v in errs.items() if k.endswith("disp")) < 10.0, errs
    assert max(v for k, v in errs.items() if k.endswith("abs_acc")) < 10.0, errs
    for ch in ("act1", "act2"):
        assert res.report["limits"][ch]["force"][0] > 0
        assert abs(res.report["tracking"][ch]["delay_ms"]) < 1.0


def test_describe_json_has_the_interface_and_the_site_builds(capsys):
    """``vlab describe --json``: the two channels' DOFs, the numerical part and the specimen.

    The served site (ideal) answers, for a slow ramp to x = (1, 2) mm held 0.5 s, the
    specimen's static force K_s x within 1 % (the inertia and damping forces of the ramp are
    below 0.1 % of it at the end of the hold).
    """
    from vlab.serve.site import ExperimentalSite
    assert main(["describe", str(LAB), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["interface"] == ["floor1", "floor2"]
    assert d["substructure"]["interface_index"] == [0, 1]
    assert np.allclose(d["substructure"]["mass"], np.diag(M_NUM))
    ks = np.array([[2 * K_PHYS, -K_PHYS], [-K_PHYS, K_PHYS]])
    assert np.allclose(d["specimen"]["stiffness"], ks)
    site = ExperimentalSite(str(LAB), None, None, True, None, 5.0)
    x = np.array([1e-3, 2e-3])
    for k in range(1, 151):
        site.trial(x * min(k / 100, 1.0), 0.01 * k)
        site.commit()
    f = site.force()
    assert np.allclose(f, ks @ x, rtol=1e-2), (f, ks @ x)


@pytest.mark.slow
def test_identify_and_stability(tmp_path):
    """``identify``: both channels' closed servo loops; ``stability``: critical vs expected delay.

    The identified equivalent delay of each channel is the first-order servo model's 1/ω
    (ω = kp·Q/(A·10 V) = 200 rad/s: 5 ms) within 20 % (the valve's 2 ms lag and the
    oil column add a little; the coupling through the specimen is small). Stability: the
    partition's critical delay is positive and finite, and with no compensator the expected
    delay is that 5 ms (±20 %) and below the critical one.
    """
    from vlab.planning import identify_lab, stability_lab
    res = identify_lab(str(LAB), tmp_path)
    doc = json.loads((tmp_path / "model.json").read_text())
    print(res["equivalent_delay_ms"], doc["plant"])
    for ch in ("act1", "act2"):
        assert doc["plant"]["channels"][ch]["equivalent_delay_ms"] == pytest.approx(5.0, rel=0.2)
    assert doc["plant"]["max_coupling_gain"] < 0.2
    assert res["fit_error_pct"] < 10.0
    st = stability_lab(str(LAB), compensator="none")
    print({k: st[k] for k in ("critical_delay_ms", "critical_frequency_hz", "expected_delay_ms")})
    assert 0 < st["critical_delay_ms"] < 100 and st["stable"]
    assert st["expected_delay_ms"] == pytest.approx(5.0, rel=0.2)
    assert st["expected_delay_ms"] < st["critical_delay_ms"]


def test_plan_names_the_governing_channel_limit(capsys, ideal_run):
    """``vlab plan``: per-channel demands; the governing one is act2's force.

    The predicted force demand equals the ideal rehearsal's measured peak (same motion and
    duration) within 2 % (the plan's force is the linear specimen's along the exact response;
    the rehearsal's comes from MuJoCo's inverse dynamics of the integrated one).
    """
    assert main(["plan", str(LAB), "--duration", "8", "--json"]) == 0
    plan = json.loads(capsys.readouterr().out)
    assert plan["governing"] == "act2.force"
    assert set(plan["demands"]) >= {f"act{i}.{q}" for i in (1, 2)
                                    for q in ("stroke", "velocity", "force", "oil_flow")}
    peak = float(np.max(np.abs(ideal_run.record["act2.force_measured"])))
    assert plan["demands"]["act2.force"][0] == pytest.approx(peak, rel=0.02)
    assert plan["max_safe_scale"] > 1.0


def test_a_stuck_lvdt_is_a_reported_fault(tmp_path):
    """``--fault sensor-stuck:act1@1``: the LVDT of channel act1 in the SensorArray freezes.

    The test stops (an interlock or the watchdog) or rides through; either way the report
    lists the fault and what it led to.
    """
    res = rehearse(str(LAB), duration=3.0, seed=1, faults=["sensor-stuck:act1@1.0"])
    (f,) = res.report["faults"]
    print(res.status, f)
    assert f["target"] == "act1.lvdt" and f["acted_at_s"] == pytest.approx(1.0)
    assert res.status in ("aborted", "completed") and f["led_to"]


def test_a_sweep_of_two_cases(tmp_path):
    """``vlab sweep`` over two servo gains runs both cases (in-process, 1 s each)."""
    from vlab.sweep import run_sweep
    rows = run_sweep(str(LAB), {"actuator.kp": [1800.0, 2000.0]}, workers=1, duration=1.0,
                     out_dir=tmp_path)
    assert len(rows) == 2 and all(r.get("status") == "completed" for r in rows), rows


class TwoChannelLead:
    """A small MIMO controller for the test: a delay-compensating lead on both channels.

    ``command = target + τ_i·(target − previous target)/Δt``, ``τ_i`` the channel's
    equivalent delay from the plant model it is reset with.
    """

    channels = ("act2", "act1")      # deliberately not the lab's order

    def reset(self, plant):
        """Take the loop step and each channel's delay (``MimoPlantModel``)."""
        assert tuple(plant.channels) == ("act1", "act2")
        order = [plant.channels.index(c) for c in self.channels]
        self.gain = np.asarray(plant.delay_s, float)[order] / plant.dt
        self.prev = None

    def step(self, t, targets, measured):
        """Commands of (act2, act1), m."""
        if self.prev is None:
            self.prev = np.array(targets)
        out = targets + self.gain * (targets - self.prev)
        self.prev[:] = targets
        return out


def test_a_mimo_controller_by_import_path_drives_both_channels(tmp_path):
    """``--compensator test_displacement_kind:TwoChannelLead`` over act1 and act2.

    The lead removes most of the 5 ms lag: every floor within 10 % RMS of the reference
    (uncompensated it is ≈ 25 %).
    """
    out = tmp_path / "out"
    assert main(["rehearse", str(LAB), "--compensator", "test_displacement_kind:TwoChannelLead",
                 "--duration", "3", "--out", str(out)]) == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "completed"
    assert rep["compensator"] == "TwoChannelLead"
    disp = {k: v["rms_error_pct"] for k, v in rep["accuracy"].items() if k.endswith("disp")}
    print(disp)
    assert max(disp.values()) < 10.0


def _variant(tmp_path, old, new):
    d = tmp_path / "lab"
    shutil.copytree(EXAMPLE, d)
    f = d / LAB.name
    text = f.read_text()
    assert re.search(old, text, flags=re.M), old
    f.write_text(re.sub(old, new, text, count=1, flags=re.M))
    return f


@pytest.mark.parametrize("old,new,message", [
    (r"^dof = 2", "dof = 5", r"\[\[channel\]\] act2 dof = 5: expected a whole number 1..4"),
    (r"^dof = 2", "dof = 1", r"\[\[channel\]\] act2 dof = 1: channel act1 imposes it already"),
    (r'^tendon = "floor2"', 'tendon = "roof"', r"no tendon named 'roof' \(\[\[channel\]\] act2 tendon\)"),
    (r'^tendon = "floor2"', 'tendon = "floor2"\njoint = "storey2"', r"\[\[channel\]\] act2: give joint .* or tendon"),
    (r"^force_noise = 8.0", "force_noise = 'low'", r"\[\[channel\]\] act2 force_noise = 'low': expected a number in N"),
    (r"^force_noise = 8.0", "loop_gain = 1.0", r"\[\[channel\]\] act2 loop_gain: unknown key; allowed: name, joint, tendon"),
    (r'^actuator = "act2"', 'actuator = "act1"', r"actuator 'act1' does not act on tendon 'floor2'"),
    (r"^dof = 1 .*\n", "", r"\[\[channel\]\] act1 dof is missing: the DOF \(1..4\)"),
])
def test_bad_channel_entries_are_one_line_errors(tmp_path, capsys, old, new, message):
    """A bad ``[[channel]]`` entry: exit 2 and one line naming the table, key and what is allowed."""
    f = _variant(tmp_path, old, new)
    assert main(["rehearse", str(f), "--ideal", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert re.search(message, err), err
