"""The shake-table kind before lab time (vlab.labs.shake_table.identify, .stability, .pure_delay):
``vlab identify`` of the table with the specimen on against the table loop's own linearisation,
and ``vlab stability``'s critical delay against a bisection on the full simulation with the
pure-delay loading system (tests/bisection.py)."""

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from vlab.errors import InputError
from vlab.labs import get_preset
from vlab.labs.shake_table import identify as sid
from vlab.labs.shake_table.stability import interface_problem
from vlab.params import ParamSet
from vlab.planning import identify_lab, stability_lab
from vlab.rehearsal import rehearse
from vlab.stability import _quadratic_eigs

from tests.support_lab import support_lab

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bisection import bisect_delay, grows, pulse  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
TABLE_ONLY = EXAMPLES / "frame_on_table" / "frame_on_table.toml"
FORCE = EXAMPLES / "frame_on_table_force" / "frame_on_table_force.toml"


#: the table servo rig_frf linearises (three-variable control, the default, has no linearisation)
PID = {"table.control": "pid"}


def _lab(path, overrides=None):
    pre = get_preset(str(path))
    return pre.kind, ParamSet(pre.params, overrides)


# ---------------------------------------------------------------------------- identify
def _worst(frf, model, lo, hi):
    band = frf.band(lo, hi)
    r = band.H / model(band.freq_hz)
    return float(np.max(np.abs(np.abs(r) - 1))), float(np.max(np.abs(np.angle(r, deg=True))))


@pytest.mark.slow
def test_identify_table_with_the_frame_on_against_its_linearisation(tmp_path):
    """frame-on-table: the measured table loop (realistic rig, noise, frame on) against
    rig_frf — the file linearised with the table joint free, the oil column, the valve, the
    servo-controller with ΔP feedback and velocity feed-forward, the loop's hold, the valve's
    orifice linearised about the identification's own spool and load statistics (spool RMS
    0.074) — within 10 % / 5° over the band the lab uses, 0.5 Hz to 1.25 × the highest mode
    (16 Hz; modes 3.2, 8.9, 12.8 Hz), the acceleration from 1 Hz (below, the accelerometer's
    0.02 m/s² noise is not small against a 0.5 mm RMS motion's acceleration). Measured 4.6 % /
    2.0° (displacement) and 5.4 % / 1.8° (acceleration; at rest 4.2 % / 2.2° and 5.1 % /
    2.2°), both near the frame's first mode, 3.1 Hz, where the table sees a sharp
    anti-resonance (with half the run, 131 s: 7.8 %)."""
    lab, p = _lab(TABLE_ONLY, PID)
    res = identify_lab(str(TABLE_ONLY), tmp_path, overrides=PID)
    ident = lab.identify(p)
    lo, hi = ident["fit_band_hz"]
    assert hi == pytest.approx(1.25 * lab.modes_hz(p)[-1], rel=1e-9)
    exc = sid.identification_excitation(lab, p)
    disp = _worst(ident["pairs"]["table.command->table.disp"],
                  lambda f: sid.table_loop_frf(lab, p, f, exc)[0], lo, hi)
    acc = _worst(ident["pairs"]["table.command->table.acc"],
                 lambda f: sid.table_loop_frf(lab, p, f, exc)[1], 1.0, hi)
    print(f"frame-on-table identification vs linearisation: disp {disp}, acc {acc}")
    for mag, ph in (disp, acc):
        assert mag < 0.10 and ph < 5.0
    with open(res["files"]["frf"]) as fh:
        header = next(csv.reader(fh))
    assert header == ["freq_hz"] + [f"table.command->table.{q}.{c}" for q in ("disp", "acc")
                                    for c in ("magnitude", "phase_deg", "coherence")]
    doc = json.loads((tmp_path / "model.json").read_text())
    assert doc["fit_error_pct"] < 10.0 and "specimen on the table" in doc["assumptions"]
    assert (tmp_path / "bode.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _coupling(h, m, m_ii, m_jj, scale):
    """Worst ``|H_ij − M_ij| · scale / sqrt(|M_ii| |M_jj|)`` (see the force variant's test)."""
    return float(np.max(np.abs(h - m) * scale / np.sqrt(np.abs(m_ii) * np.abs(m_jj))))


@pytest.mark.slow
def test_identify_force_variant_against_the_rigs_linearisation():
    """frame-on-table-force: the table and the force actuator excited at once, 2 × 3 pairs,
    against rig_frf at the identification's operating point (both oil columns on their
    transmissions, both valves with their orifices linearised about the spool and load
    statistics this excitation gives — spool RMS 0.075 and 0.058, K_c 8.0e-12 and 1.3e-12
    m³/(s·Pa) against leakages of 2e-12 and 1e-12 —, the table's servo, the force loop with
    its velocity and valve-lead compensation, its velocity transducer read as the last physics
    step's mean). Over the band the lab uses, 0.5–16.7 Hz (1.25 × the whole structure's highest
    mode; the acceleration from 1 Hz), each diagonal within 10 % / 5°. Measured: table
    displacement 3.8 % / 2.9°, acceleration 7.7 % (at 1.2 Hz, the accelerometer's noise) /
    3.1°, force loop 5.7 % / 2.5° (at the physical storeys' 4.3 Hz mode, where the loop has a
    sharp resonance–antiresonance pair: the Welch estimate's resolution, 8 s segments 12.4 %,
    32 s 3.6 %). Before (the orifice at rest, the velocity read exactly): force loop 10.9 % /
    6.5°, 3 % low over the band.

    The cross terms are judged as MIMO identification is: on the plant scaled by the
    excitation (each input per its RMS, each output per the RMS of the input it pairs with:
    table command ↔ LVDT in m, force command ↔ load cell in N), the error of each off-diagonal
    term against the geometric mean of the two diagonal ones, ``|H_ij − M_ij| σ_j/σ_i ≤ 0.1
    sqrt(|M_ii| |M_jj|)`` — a relative error of a term that is nearly zero means nothing.
    Measured: force load cell ← table command 0.077, table LVDT ← force command 0.065 (both at
    the 4.3–4.4 Hz mode, where the scaled terms themselves are 0.5–0.6)."""
    lab, p = _lab(FORCE, PID)
    ident = lab.identify(p)
    assert set(ident["pairs"]) == {f"{u}->{y}" for u in ("table.command", "force.command")
                                   for y in ("table.disp", "table.acc", "force.force")}
    lo, hi = ident["fit_band_hz"]
    assert hi == pytest.approx(16.72, abs=0.01)
    exc = sid.identification_excitation(lab, p)
    op = {}
    band = ident["pairs"]["table.command->table.disp"].band(lo, hi)
    f = band.freq_hz
    model = sid.rig_frf(lab, p, f, exc, op)
    assert op["valve_gains"][1][1] > p["force.leakage"]       # the orifice term is not small
    worst = {}
    for pair, (j, i), a in (("table.command->table.disp", (0, 0), lo),
                            ("table.command->table.acc", (1, 0), 1.0),
                            ("force.command->force.force", (2, 1), lo)):
        keep = f >= a
        r = ident["pairs"][pair].band(lo, hi).H[keep] / model[keep, j, i]
        worst[pair] = (float(np.max(np.abs(np.abs(r) - 1))),
                       float(np.max(np.abs(np.angle(r, deg=True)))))
    rms = exc[0]
    H = {k: ident["pairs"][k].band(lo, hi).H for k in ident["pairs"]}
    cross = {"table.command->force.force": _coupling(
                 H["table.command->force.force"], model[:, 2, 0], model[:, 0, 0], model[:, 2, 1],
                 rms[0] / rms[1]),
             "force.command->table.disp": _coupling(
                 H["force.command->table.disp"], model[:, 0, 1], model[:, 0, 0], model[:, 2, 1],
                 rms[1] / rms[0])}
    print(f"force variant vs linearisation: {worst}, cross terms {cross}, operating point {op}")
    for mag, ph in worst.values():
        assert mag < 0.10 and ph < 5.0
    for e in cross.values():
        assert e < 0.10


@pytest.mark.slow
def test_force_loop_stepped_sine_at_its_sharp_mode_against_the_rest_linearisation():
    """Without an estimator: single sines of 25 N on the force command (table still; a 4 s
    ramp, 16 s to settle, lock-in over whole periods) at the force loop's resonance–
    antiresonance pair, 4.15/4.27/4.4 Hz, against rig_frf linearised at rest (at 25 N the
    spool barely moves: the orifice term is small) — within 3 % / 1.5°. This is what shows the
    velocity transducer's half-physics-step lag (MuJoCo's semi-implicit Euler) in the model:
    without it the same sines are 6.7 % / 7.5° off (and, with a linear valve, 7.8 % / 7.7° at
    the file's 0.2 ms physics step, 1.8 % / 1.6° at 0.05 ms: the error scales with the step).
    Measured 2.4 % / 0.7°."""
    lab, p = _lab(FORCE, PID)
    dt, _ = lab.loop_steps(p)
    freqs = np.array([4.15, 4.27, 4.4])
    model = sid.rig_frf(lab, p, freqs)[:, 2, 1]
    worst = [0.0, 0.0]
    for fq, m in zip(freqs, model):
        n_meas = int(round(np.ceil(2.0 * fq) / fq / dt))
        n0 = int(round(16.0 / dt))
        t = np.arange(n0 + n_meas) * dt
        u = 25.0 * np.minimum(t / 4.0, 1.0) * np.sin(2 * np.pi * fq * t)
        y = sid.rig_run(lab, p, np.zeros(t.size), u, 1)[n0:, 2]
        e = np.exp(-2j * np.pi * fq * t[n0:])
        r = (y @ e) / (u[n0:] @ e) / m
        worst = [max(worst[0], abs(abs(r) - 1)), max(worst[1], abs(np.angle(r, deg=True)))]
    print(f"force loop stepped sine vs the rest linearisation: {worst}")
    assert worst[0] < 0.03 and worst[1] < 1.5


# ---------------------------------------------------------------------------- pure delay
def test_zero_pure_delay_is_the_ideal_loading():
    """table.model=pure-delay with 0 ms (and force.model) reproduces --ideal to the bit."""
    for lab, extra in ((TABLE_ONLY, {}), (FORCE, {"force.model": "pure-delay"})):
        ideal = rehearse(str(lab), duration=1.0, seed=1, ideal=True)
        pure = rehearse(str(lab), duration=1.0, seed=1,
                        overrides={"table.model": "pure-delay", **extra})
        assert pure.status == "completed" and "table" in pure.report["limits"]
        for k in ideal.record.columns:
            if k.startswith("hybrid."):
                np.testing.assert_array_equal(pure.record[k], ideal.record[k])


def test_pure_delay_force_needs_a_pure_delay_table():
    with pytest.raises(InputError, match="force.model=pure-delay needs table.model=pure-delay"):
        rehearse(str(FORCE), duration=0.1, overrides={"force.model": "pure-delay"})


# ---------------------------------------------------------------------------- stability
@pytest.mark.parametrize("which", ["support", "force"])
def test_zero_delay_roots_are_the_whole_structures(tmp_path, which):
    """D_N(s) + z(s) e_i e_iᵀ is singular at the whole structure's roots (the Schur complement)."""
    lab, p = _lab(support_lab(tmp_path) if which == "support" else FORCE)
    Mn, Cn, Kn, i, z = interface_problem(lab, p)
    w = lab.whole_structure(p)
    roots = _quadratic_eigs(w.M, w.C, w.K)
    for r in roots:
        D = (Mn * r + Cn) * r + Kn
        D[i, i] += z(r)[0]
        scale = np.max(np.abs(Mn)) * abs(r) ** 2 + np.max(np.abs(Kn))
        assert abs(np.linalg.det(D / scale)) < 1e-9, r


@pytest.mark.slow
def test_conventional_table_is_stable_for_any_delay_up_to_100_ms(tmp_path):
    """frame-on-table (no computed part): nothing is fed back, so the prediction is 'stable for
    any delay' (loop gain 0), and with the pure-delay table the frame's response after a
    broadband pulse decays at 12.5, 25, 50 and 100 ms (the bisection's first steps over
    0–100 ms find no unstable delay)."""
    s = stability_lab(str(TABLE_ONLY), compensator="none")
    assert s["stable_for_any_delay"] and s["peak_loop_gain"] == 0.0
    assert "nothing is fed back" in s["critical_delay_note"]
    motion = pulse(tmp_path / "pulse.csv")
    lab, p = _lab(TABLE_ONLY)
    f1 = float(lab.modes_hz(p)[0])
    for tau in (12.5, 25.0, 50.0, 100.0):
        assert not grows(str(TABLE_ONLY), motion, {"table.model": "pure-delay",
                                                   "table.delay_ms": tau},
                         "hybrid.floor3.disp", f1), tau


@pytest.mark.slow
@pytest.mark.parametrize("which", ["support", "force"])
def test_critical_delay_against_bisection_on_the_full_simulation(tmp_path, which):
    """Predicted critical delay against the delay at which the rehearsal with the pure-delay
    loading system (a 10 ms pulse, 5 s) first goes unstable: six bisection steps in [0.5, 1.5] ×
    the prediction (resolution 1.6 %), within 10 % (the loop's discrete time and the ideal table's
    explicit coupling against the continuous-time prediction). Measured: support 17.23 ms
    predicted (5.23 Hz), 17.10 found (−0.8 %); force 5.95 ms (7.13 Hz), 6.00 found (+0.8 %)."""
    lab_file = support_lab(tmp_path) if which == "support" else FORCE
    s = stability_lab(str(lab_file), compensator="none")
    assert not s["stable_for_any_delay"] and s["peak_loop_gain"] > 1.0
    tau, f_cr = s["critical_delay_ms"], s["critical_frequency_hz"]
    motion = pulse(tmp_path / "pulse.csv")
    if which == "support":
        over = {"table.model": "pure-delay"}
        key, column = "table.delay_ms", "hybrid.floor1.disp"
    else:
        over = {"table.model": "pure-delay", "force.model": "pure-delay"}
        key, column = "force.delay_ms", "hybrid.floor2.disp"
    found, lo, hi = bisect_delay(
        lambda d: grows(str(lab_file), motion, {**over, key: d}, column, f_cr), tau, steps=6)
    print(f"shake-table {which}: critical delay predicted {tau:.3f} ms ({f_cr:.2f} Hz), "
          f"found {found:.3f} ms [{lo:.3f}, {hi:.3f}]")
    assert found == pytest.approx(tau, rel=0.10)


def test_the_rigs_linearisation_is_of_the_pid_servo_only():
    """rig_frf linearises the PID table servo; with three-variable control (the default) it
    refuses in one line rather than answer for another loop."""
    from vlab.errors import InputError
    lab, p = _lab(TABLE_ONLY)
    assert p["table.control"] == "tvc"
    with pytest.raises(InputError, match="table.control=tvc: the rig's linearisation"):
        sid.rig_frf(lab, p, np.array([1.0]))
    assert sid.rig_frf(*_lab(TABLE_ONLY, PID), np.array([1.0])).shape == (1, 2, 1)
