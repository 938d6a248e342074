"""MR dampers on a displacement lab's specimen (``[[device]]``, vlab/labs/displacement/devices.py).

Against independent truth: the damper forces an ``--ideal`` run records for
its prescribed strokes equal Spencer's phenomenological model with the
current driver and the coil integrated by scipy's Radau (``rtol = 1e-10``)
along the same stroke history — the passive-off damper (no current) and the
passive-on one (its current rising through the two lags from rest); and the
forces the actuators apply equal the specimen's own (``M a + C v + K x`` from
its MJCF) plus the dampers' mapped to the interface coordinates (``T⁻ᵀ c F``).
The clipped-optimal laws decide on a regulator designed on the whole
structure (Γ from the devices' coordinates). Compiled steps equal the plain
loop at 1e-9 (realistic and ideal, passive, clipped-optimal and a Python law
called from the block); bad ``[[device]]`` tables give one-line errors.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tests.compiled_harness import assert_same_run, run_both
from vlab.devices.mr_damper import CurrentDriver, SpencerParameters
from vlab.errors import InputError
from vlab.jit import ENABLED
from vlab.rehearsal import rehearse

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "damped_frame"
LAB = str(EXAMPLE / "damped_frame.toml")
SCALE = dict(alpha_a=6880.0, alpha_c=-6980.0, c0_a=2010.0, c0_c=-1090.0, c1_a=1000.0,
             c1_b=150000.0, k0=0.6, k1=0.6)


def spencer_radau(t, x, v, volts, p: SpencerParameters, d: CurrentDriver):
    """Spencer's model with driver and coil, stroke velocity linear between samples (Radau).

    States ``z, u = x − y, i_pwm, i``; the command ``volts`` is held from sample ``k`` on.
    """
    i_cmd = min(volts * d.gain_a_per_v, d.max_current_a)

    def rhs(s, y):
        z, u, ip, i = y
        xd = np.interp(s, t, v)
        xs = np.interp(s, t, x)
        al, c0, c1 = p.alpha(i), p.c0(i), p.c1(i)
        yd = (al * z + c0 * xd + p.k0 * (xs - (xs - u))) / (c0 + c1)   # k0·(x − y) = k0·u
        ud = xd - yd
        zd = -p.gamma * abs(ud) * z * abs(z) ** (p.n - 1) - p.beta * ud * abs(z) ** p.n + p.a * ud
        return [zd, ud, (i_cmd - ip) / d.time_constant_s,
                (ip - i) / d.coil_time_constant(i)]

    sol = solve_ivp(rhs, (t[0], t[-1]), [0.0, 0.0, 0.0, 0.0], method="Radau", t_eval=t,
                    rtol=1e-10, atol=1e-13, max_step=t[1] - t[0])
    z, u, _ip, i = sol.y
    al = np.array([p.alpha(c) for c in i])
    c0 = np.array([p.c0(c) for c in i])
    c1 = np.array([p.c1(c) for c in i])
    force = c1 * (al * z + c0 * v + p.k0 * u) / (c0 + c1) + p.k1 * (x - p.x0)
    return force, i


@pytest.fixture(scope="module")
def ideal():
    return rehearse(LAB, duration=2.0, ideal=True, seed=7)


@pytest.mark.slow
@pytest.mark.parametrize("name, volts", [("damper1", 2.5), ("damper2", 0.0)])
def test_ideal_damper_force_equals_spencer_model_integrated_by_radau(ideal, name, volts):
    """Tolerance 0.1 % of the peak force (RMS) and 0.2 % (worst sample): the kernel is exact in
    ``z`` and second order in the 1 ms step, with the coil's time constant frozen over each step;
    measured 1.1e-5 / 5.0e-5 (damper1, 1.4 kN peak) and 7.5e-7 / 2.1e-6 (damper2, 29 N)."""
    rec = ideal.record
    n = rec.n
    t = np.arange(1, n + 1) * 1e-3
    x, v, f = rec[f"{name}.stroke"], rec[f"{name}.velocity"], rec[f"{name}.force"]
    # the run starts at rest: prepend t = 0
    t, x, v, f = (np.concatenate([[0.0], a]) for a in (t, x, v, f))
    f[0] = SpencerParameters(**SCALE).k1 * (0.0 - 0.01)
    truth, current = spencer_radau(t, x, v, volts, SpencerParameters(**SCALE), CurrentDriver())
    peak = float(np.max(np.abs(truth)))
    assert peak > 10.0, f"{name}: the damper hardly worked ({peak:.3g} N)"
    rms = float(np.sqrt(np.mean((f - truth) ** 2))) / peak
    worst = float(np.max(np.abs(f - truth))) / peak
    assert rms < 1e-3 and worst < 2e-3, (name, rms, worst)
    np.testing.assert_allclose(rec[f"{name}.current"], current[1:], atol=2e-3 * max(volts, 1.0))
    assert np.all(rec[f"{name}.command_v"] == volts)


def test_ideal_interface_forces_are_specimen_plus_dampers(ideal):
    """``f = M a + C v + K x + T⁻ᵀ c F``: damper1 on storey1 = x₁ (row (1, 0)), damper2 on
    storey2 = x₂ − x₁ (row (−1, 1)); ``a`` from the prescribed path's one-sided differences."""
    from vlab.labs import get_preset
    from vlab.params import ParamSet
    rec, lab = ideal.record, get_preset(LAB).kind
    sm = lab.interface_model(ParamSet(lab.PARAMS))
    x = np.stack([rec["act1.stroke"], rec["act2.stroke"]], axis=1)
    v = np.stack([rec["act1.velocity"], rec["act2.velocity"]], axis=1)
    f = np.stack([rec["act1.force"], rec["act2.force"]], axis=1)
    xx = np.vstack([np.zeros((3, 2)), x])                   # rest before the first step
    dt = 1e-3
    a = (2 * xx[3:] - 5 * xx[2:-1] + 4 * xx[1:-2] - xx[:-3]) / dt ** 2
    d1, d2 = rec["damper1.force"], rec["damper2.force"]
    dev = np.stack([d1 - d2, d2], axis=1)
    expected = a @ sm.M.T + v @ sm.C.T + x @ sm.K.T + dev
    scale = float(np.max(np.abs(f)))
    assert float(np.max(np.abs(d1))) > 0.05 * scale     # the dampers matter
    np.testing.assert_allclose(f, expected, atol=1e-7 * scale)


def test_dampers_change_the_response_and_the_report_says_the_reference_leaves_them_out(ideal):
    s = ideal.report["structure"]
    assert set(s["devices"]) == {"damper1", "damper2"}
    assert "left out" in s["reference"]
    acc = ideal.report["accuracy"]
    assert acc["floor1.disp"]["rms_error_pct"] > 5.0    # the passive-on damper is felt


@pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")
@pytest.mark.parametrize("ideal_run", [False, True], ids=["realistic", "ideal"])
def test_compiled_equals_plain(monkeypatch, ideal_run):
    compiled, plain = run_both(monkeypatch, LAB, duration=1.0, ideal=ideal_run, seed=7)
    assert compiled.report["timing"]["compiled_steps"] == 1000
    assert_same_run(compiled, plain)


def _lab_copy(tmp_path: Path, edit) -> str:
    for f in EXAMPLE.iterdir():
        shutil.copy(f, tmp_path / f.name)
    p = tmp_path / "damped_frame.toml"
    p.write_text(edit(p.read_text()))
    return str(p)


@pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")
def test_python_law_runs_compiled_and_equals_plain(monkeypatch, tmp_path):
    lab = _lab_copy(tmp_path, lambda s: s.replace('law = "passive-on"',
                                                  'law = "tests.labs.device_laws:OnOffSkyhook"')
                    .replace('law = "passive-off"', 'law = "tests.labs.device_laws:OnOffSkyhook"'))
    compiled, plain = run_both(monkeypatch, lab, duration=1.0, seed=7)
    assert compiled.report["timing"]["compiled_steps"] == 1000
    assert_same_run(compiled, plain)
    cmd = compiled.record["damper1.command_v"]
    assert set(np.unique(cmd)) == {0.0, 2.5}


def test_failing_python_law_stops_the_run_naming_it(tmp_path):
    lab = _lab_copy(tmp_path, lambda s: s.replace('law = "passive-on"',
                                                  'law = "tests.labs.device_laws:FailsAt"')
                    .replace('law = "passive-off"', 'law = "tests.labs.device_laws:FailsAt"'))
    res = rehearse(lab, duration=0.5, seed=7)
    assert res.report["status"] == "aborted"
    assert "device law 'tests.labs.device_laws:FailsAt' raised at t=0.101 s" in res.report["abort_reason"]


def test_tendon_device_maps_through_the_interface(tmp_path):
    """A damper on the tendon floor2 (= x₂): its whole force on channel act2."""
    lab = _lab_copy(tmp_path, lambda s: s.replace('joint = "storey2"                 # its stroke',
                                                  'tendon = "floor2"                 # its stroke'))
    res = rehearse(lab, duration=0.3, ideal=True, seed=7)
    rec = res.record
    np.testing.assert_allclose(rec["damper2.stroke"], rec["act2.stroke"], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace('type = "mr-damper"', 'type = "tuned-mass"'),
     "[[device]] damper1 type = 'tuned-mass': unknown; allowed: mr-damper"),
    (lambda s: s.replace('joint = "storey2"                 # its',
                         'joint = "storey9"                 # its'),
     "no joint named 'storey9' ([[device]] damper2 joint)"),
    (lambda s: s.replace('law = "passive-off"', 'law = "off"'),
     "[[device]] damper2 law = 'off': unknown; allowed: passive-off, passive-on, clipped-optimal, "
     "overdriven-clipped-optimal or MODULE:NAME"),
    (lambda s: s.replace('law = "passive-off"', 'law = "clipped-optimal"'),
     "[[device]] law: clipped-optimal commands every device"),
    (lambda s: s + "\n[device_law]\nq = 1.0\n",
     "[device_law] q: unknown key; allowed: q_acc, force_unit_n"),
    (lambda s: s.replace('command_v = 2.5 ', 'command_v = -1.0'),
     "[[device]] damper1 command_v = -1.0: expected a number of volts >= 0"),
    (lambda s: s.replace('c1_b = 150000.0                   #', 'c1_z = 150000.0                   #'),
     "[[device]] damper1 model.c1_z: unknown; allowed:"),
    (lambda s: s.replace('name = "damper2"', 'name = "damper1"'),
     "[[device]] damper1 name = 'damper1': two devices have this name"),
    (lambda s: s.replace('law = "passive-off"', 'law = "passive-off"\nstroke = 0.1'),
     "[[device]] damper2 stroke: unknown key; allowed: name, type, joint, tendon, law"),
])
def test_bad_device_tables_are_one_line_errors(tmp_path, edit, message):
    lab = _lab_copy(tmp_path, edit)
    with pytest.raises(InputError) as err:
        rehearse(lab, duration=0.1, ideal=True)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_cli_exits_2_on_a_bad_device(tmp_path, capsys):
    from vlab.cli import main
    lab = _lab_copy(tmp_path, lambda s: s.replace('type = "mr-damper"', 'type = "tuned-mass"'))
    assert main(["rehearse", lab, "--duration", "0.1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "tuned-mass" in err and "Traceback" not in err


def _clipped(s: str, law: str = "clipped-optimal") -> str:
    return (s.replace('law = "passive-on"', f'law = "{law}"')
            .replace('law = "passive-off"', f'law = "{law}"')
            + "\n[device_law]\nq_acc = 1.0e5\nforce_unit_n = 10.0\n")


@pytest.mark.parametrize("law", ["clipped-optimal", "overdriven-clipped-optimal"])
def test_clipped_optimal_law_decides_on_the_regulator_of_the_whole_structure(tmp_path, law):
    """The commands follow the clipped-optimal rule on the recorded desired and measured forces
    (``v = V_max`` when ``(f_c − f)·f > 0``, f = −F the force on the structure: the decision of
    step n on the forces of step n − 1), the regulator is designed on the whole structure with the
    devices placed through their coordinates, and the law lowers floor 4's RMS absolute
    acceleration below 95 % of the passive-off dampers' (measured 79 % COC, 78 % ODCOC, 2 s)."""
    from vlab.devices.damper_control import design_lqg_regulator
    lab = _lab_copy(tmp_path, lambda s: _clipped(s, law))
    res = rehearse(lab, duration=2.0, ideal=True, seed=7)
    rec = res.record
    for d in ("damper1", "damper2"):
        f_prev = -np.concatenate([[0.0], rec[f"{d}.force"][:-1]])      # on the structure
        fc = -rec[f"{d}.desired"]
        on = (fc - f_prev) * f_prev > 0.0
        cmd = rec[f"{d}.command_v"]
        if law == "clipped-optimal":
            np.testing.assert_array_equal(cmd, np.where(on, 2.5, 0.0))
        else:
            assert np.all(cmd[on] >= 2.5) and np.all(cmd[~on] <= 0.0)
            assert cmd.max() == 7.5 and cmd.min() == -7.5      # over- and backdriven
        assert 0.05 < on.mean() < 0.95
    (tmp_path / "off").mkdir()
    off = rehearse(_lab_copy(tmp_path / "off", lambda s: s.replace('law = "passive-on"',
                                                                   'law = "passive-off"')),
                   duration=2.0, ideal=True, seed=7)
    rms = lambda r, q: float(np.sqrt(np.mean(r.record[q] ** 2)))  # noqa: E731
    ratio = rms(res, "hybrid.floor4.abs_acc") / rms(off, "hybrid.floor4.abs_acc")
    assert ratio < 0.95, ratio
    # the design: Γ's columns are the devices on the channels' DOFs (damper1 on storey1 = x₁:
    # (1, 0, 0, 0); damper2 on storey2 = x₂ − x₁: (−1, 1, 0, 0)), the whole structure's M, C, K
    from vlab.devices.damper_control import ControlledStructure
    from vlab.labs import get_preset
    from vlab.labs.displacement.devices import _regulated_law
    from vlab.params import ParamSet
    kind = get_preset(lab).kind
    p = ParamSet(kind.PARAMS)
    design = kind.law_design(p)
    w = kind.whole_structure(p)
    gamma = np.array([[1.0, -1.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    expected = design_lqg_regulator(ControlledStructure(w.M, w.C, w.K, w.iota, gamma,
                                                        (0, 1, 2, 3)), 1e-3, 1e5,
                                    force_unit_n=10.0, ground_rms=1.0, sensor_noise=0.05)
    got = _regulated_law(law, np.array([[1.0, 0.0], [-1.0, 1.0]]), design).regulator
    np.testing.assert_allclose(got.gain, expected.gain, rtol=1e-9)
    np.testing.assert_allclose(got.bd, expected.bd, rtol=1e-9)


@pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")
@pytest.mark.parametrize("ideal_run", [False, True], ids=["realistic", "ideal"])
def test_overdriven_clipped_optimal_compiled_equals_plain(monkeypatch, tmp_path, ideal_run):
    lab = _lab_copy(tmp_path, lambda s: _clipped(s, "overdriven-clipped-optimal"))
    compiled, plain = run_both(monkeypatch, lab, duration=1.0, ideal=ideal_run, seed=7)
    assert compiled.report["timing"]["compiled_steps"] == 1000
    assert_same_run(compiled, plain)


def test_identify_and_stability_say_what_they_assume_of_the_devices(tmp_path):
    """Loop measurements run the specimen with its dampers (a regulated law, with no numerical
    substructure to regulate, at 0 V); the stability model leaves them out."""
    from vlab.planning import identify_lab, stability_lab
    lab = _lab_copy(tmp_path, _clipped)
    ident = identify_lab(lab, tmp_path / "ident", seed=1)
    assert "MR dampers (damper1, damper2) on" in ident["assumptions"]
    assert "regulated laws at 0 V" in ident["assumptions"]
    stab = stability_lab(lab, seed=1)
    assert "MR dampers (damper1, damper2) left out of the linear model" in stab["assumptions"]
    assert stab["critical_delay_ms"] > 1.0


def test_set_keys_change_a_device_law_and_command():
    res = rehearse(LAB, duration=0.3, ideal=True, seed=7,
                   overrides={"device.damper1.command_v": 1.0, "device.damper2.law": "passive-on"})
    assert np.all(res.record["damper1.command_v"] == 1.0)
    assert np.all(res.record["damper2.command_v"] == 2.5)
    assert res.report["structure"]["devices"]["damper2"]["law"] == "passive-on"
    with pytest.raises(InputError) as err:
        rehearse(LAB, duration=0.1, ideal=True, overrides={"device.damper1.law": "clipped-optimal"})
    assert "device.*.law: clipped-optimal commands every device" in str(err.value)
    with pytest.raises(InputError) as err:
        rehearse(LAB, duration=0.1, ideal=True, overrides={"device.damper1.law": "full"})
    assert "device.damper1.law" in str(err.value) and "\n" not in str(err.value)


def test_python_law_commanding_nan_stops_the_run_naming_it(tmp_path):
    lab = _lab_copy(tmp_path, lambda s: s.replace('law = "passive-on"',
                                                  'law = "tests.labs.device_laws:CommandsNaN"')
                    .replace('law = "passive-off"', 'law = "tests.labs.device_laws:CommandsNaN"'))
    res = rehearse(lab, duration=0.3, seed=7)
    assert res.report["status"] == "aborted"
    assert ("device law 'tests.labs.device_laws:CommandsNaN' commanded [nan, nan] V at t=0.051 s"
            in res.report["abort_reason"])


def test_device_noise_is_drawn_after_the_channels_and_seen_only_by_the_laws():
    """damper1's load cell (5 N RMS) and current monitor (0.01 A): under passive laws the noise
    changes nothing but the measured columns (drawn after the channels' sensors: their noise,
    and so the whole run, is the same as without it)."""
    noisy = rehearse(LAB, duration=1.0, seed=7)
    quiet = rehearse(LAB, duration=1.0, seed=7, overrides={"device.damper1.force_noise": 0.0,
                                                           "device.damper1.current_noise": 0.0})
    a, b = noisy.record, quiet.record
    for name in b.columns:
        if name.startswith("damper1.") and name.endswith("_measured"):
            continue
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    e_f = a["damper1.force_measured"] - a["damper1.force"]
    e_i = a["damper1.current_measured"] - a["damper1.current"]
    assert 4.5 < float(np.std(e_f)) < 5.5 and 0.009 < float(np.std(e_i)) < 0.011
    np.testing.assert_array_equal(a["damper2.force_measured"], a["damper2.force"])
    np.testing.assert_array_equal(b["damper1.force_measured"], b["damper1.force"])
