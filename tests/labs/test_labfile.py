"""Lab files: init-lab, rehearsing one equals the preset, an edited specimen, bad files."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from scipy import linalg, signal

from vlab.cli import main
from vlab.labfile import init_lab, load_lab_file
from vlab.rehearsal import rehearse

import reports_baseline as rb
from test_reports_unchanged import _compare

FIXTURE = json.loads(rb.FIXTURE.read_text())["cases"]


def test_init_lab_writes_lab_file_and_specimen_copies(tmp_path):
    paths = init_lab("berkeley-insulator", tmp_path / "b")
    assert [p.name for p in paths] == ["berkeley-insulator.toml", "berkeley-insulator.xml",
                                      "berkeley-insulator-cst.xml"]
    preset = load_lab_file(paths[0])
    values = {q.key: q.default for q in preset.params}
    assert values["specimen.rig_file"] == str(paths[2].resolve())
    with pytest.raises(Exception, match="exists"):
        init_lab("berkeley-insulator", tmp_path / "b")


def test_lab_file_rehearses_as_the_preset_ideal(tmp_path):
    paths = init_lab("jhu-4story", tmp_path / "jhu")
    got = json.loads(json.dumps(rb.run_case(str(paths[0]), True)))
    want = FIXTURE["jhu-4story --ideal"]
    errors: list = []
    for key in ("tracking", "accuracy", "peaks"):
        _compare(key, want[key], got[key], errors)
    assert not errors, errors


@pytest.mark.slow
def test_lab_file_rehearses_as_the_preset_realistic(tmp_path):
    # a new specimen file path: the commissioning identification runs again on the copy
    paths = init_lab("jhu-4story", tmp_path / "jhu")
    got = json.loads(json.dumps(rb.run_case(str(paths[0]), False)))
    want = FIXTURE["jhu-4story"]
    errors: list = []
    for key in ("tracking", "accuracy", "peaks", "force_loop"):
        _compare(key, want[key], got[key], errors)
    assert not errors, errors


def _exact_linear(M, C, K, iota, ground, dt):
    """Relative displacements of M ü + C u̇ + K u = −M ι ü_g (scipy's lsim, first-order hold)."""
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.concatenate([np.zeros(n), -np.asarray(iota, float)])[:, None]
    Cout = np.hstack([np.eye(n), np.zeros((n, n))])
    t = dt * np.arange(len(ground))
    return signal.lsim((A, B, Cout, np.zeros((n, 1))), ground, t)[1]


def _exact_shear_building(m, k, c, ground, dt):
    """Relative floor displacements of a shear building under a sampled ground motion.

    Independent of vlab: M ü + C u̇ + K u = −M 1 ü_g as a state space, exact for
    a ground acceleration linear between samples (scipy's lsim, first-order hold).
    """
    n = len(m)
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for i in range(n):
        K[i, i] += k[i]
        C[i, i] += c[i]
        if i + 1 < n:
            K[i, i] += k[i + 1]
            K[i, i + 1] = K[i + 1, i] = -k[i + 1]
            C[i, i] += c[i + 1]
            C[i, i + 1] = C[i + 1, i] = -c[i + 1]
    return _exact_linear(np.diag(np.asarray(m, float)), C, K, np.ones(n), ground, dt), K


def test_doubled_storey_stiffness_in_the_copied_mjcf(tmp_path):
    paths = init_lab("jhu-4story", tmp_path / "jhu")
    xml = paths[1]
    text = xml.read_text()
    edited, count = re.subn(r'(<joint name="storey1"[^>]*stiffness=")50000(")', r"\g<1>100000\2", text)
    assert count == 1
    xml.write_text(edited)
    res = rehearse(str(paths[0]), duration=4.0, seed=3, ideal=True)
    rec = res.record
    dt = res.report["timing"]["dt_control_s"]
    ground = np.concatenate([[0.0], rec["ground_acc"]])
    m, k, c = [70.0] * 4, [1e5, 5e4, 5e4, 5e4], [187.0] * 4
    exact, K = _exact_shear_building(m, k, c, ground, dt)
    errors = {}
    for i in range(4):
        want = exact[1:, i]
        for half in ("hybrid", "reference"):
            got = rec[f"{half}.floor{i + 1}.disp"]
            errors[(half, i + 1)] = 100 * np.sqrt(np.mean((got - want) ** 2)) / np.max(np.abs(want))
    print({f"{h}.floor{i}": float(e) for (h, i), e in errors.items()})
    # LAB_GUIDE: "0.014 % of peak for the hybrid floors, the reference exactly". The hybrid
    # floors carry the central-difference integrator's O(dt²) error (measured 0.013–0.014 %;
    # bound 0.04 %, 3× the guide's figure); the reference is exact to round-off (measured 5e-13 %)
    assert max(e for (h, _), e in errors.items() if h == "hybrid") < 0.04
    assert max(e for (h, _), e in errors.items() if h == "reference") < 1e-9
    # and the edit is what changed the response: the shipped storey is ~10 % off this truth
    ref = rehearse("jhu-4story", duration=4.0, seed=3, ideal=True).record["reference.floor1.disp"]
    assert 100 * np.sqrt(np.mean((ref - exact[1:, 0]) ** 2)) / np.max(np.abs(exact[1:, 0])) > 5.0
    # the first mode of the edited structure, for the record
    w2 = linalg.eigvalsh(K, np.diag(m))
    print("f1 =", np.sqrt(w2[0]) / (2 * np.pi), "Hz")


@pytest.mark.parametrize("content,message", [
    ("[lab\nkind = 1", "is not valid TOML"),
    ("[lab]\nname = 'x'\n", r"\[lab\] kind is missing; allowed: jhu-4story"),
    ("[lab]\nkind = 'jhu-5story'\n", r"\[lab\] kind = 'jhu-5story': unknown; allowed: jhu-4story"),
    ("[lab]\nkind = 'jhu-4story'\n[parameters.sensors]\nacc_noise = 'heavy'\n",
     r"\[parameters.sensors\] acc_noise: sensors.acc_noise='heavy': expected a number in m/s²"),
    ("[lab]\nkind = 'jhu-4story'\n[parameters.sensors]\nacc_noise = -1.0\n",
     r"acc_noise=-1.0 m/s²: allowed range is \[0(\.0)?, inf\] m/s²"),
    ("[lab]\nkind = 'jhu-4story'\n[parameters.sensors]\nacc_noises = 0.02\n",
     r"\[parameters.sensors\] acc_noises: not a parameter of jhu-4story"),
    ("[lab]\nkind = 'jhu-4story'\n[specimen]\nfile = 'missing.xml'\n",
     r"\[specimen\] file = 'missing.xml': no such file"),
    ("[lab]\nkind = 'jhu-4story'\n[specimen]\nrig_file = 'x.xml'\n",
     r"\[specimen\] rig_file: jhu-4story has no such specimen file; allowed: file"),
    ("[lab]\nkind = 'jhu-4story'\n[motion]\npga_g = -0.2\n",
     r"\[motion\] pga_g = -0.2: expected a positive acceleration in g"),
    ("[lab]\nkind = 'jhu-4story'\n[compensation]\ndefault = 'magic'\n",
     r"\[compensation\] default = 'magic': unknown; allowed: none"),
    ("[lab]\nkind = 'jhu-4story'\ncolour = 'red'\n", r"\[lab\] colour: unknown key; allowed: kind"),
    ("[labs]\nkind = 'jhu-4story'\n", r"\[labs\]: unknown table; allowed: lab"),
    ("[lab]\nkind = 'jhu-4story'\n[parameters.force]\ndecoupling = 3\n",
     r"force.decoupling=3: expected true or false"),
])
def test_malformed_lab_files_exit_2_with_one_line(tmp_path, capsys, content, message):
    f = tmp_path / "bad.toml"
    f.write_text(content)
    assert main(["rehearse", str(f), "--ideal", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert str(f) in err and re.search(message, err), err


def test_specimen_file_that_is_not_mjcf(tmp_path, capsys):
    (tmp_path / "spec.xml").write_text("<mujoco><worldbody><body><joint type='spiral'/></body>"
                                       "</worldbody></mujoco>")
    f = tmp_path / "lab.toml"
    f.write_text("[lab]\nkind = 'jhu-4story'\n[specimen]\nfile = 'spec.xml'\n")
    assert main(["rehearse", str(f), "--ideal", "--duration", "0.1"]) == 2
    err = capsys.readouterr().err.strip()
    assert "spec.xml" in err and "is not a valid MJCF model" in err and len(err.splitlines()) == 1


def test_edited_timestep_is_used_where_the_lab_file_says_so(tmp_path):
    """jhu-4story's lab file states its physics-step rule (loop.physics_substeps = 5: the
    control step / 5, whatever the rate); with the rule off the MJCF's own timestep is the
    physics step — an edited one is used, not overridden."""
    from vlab.labs import get_preset
    from vlab.params import ParamSet
    paths = init_lab("jhu-4story", tmp_path / "jhu")
    xml = paths[1]
    xml.write_text(xml.read_text().replace('timestep="0.0002"', 'timestep="0.0001"'))
    lab = get_preset(str(paths[0])).kind
    assert lab.loop_steps(ParamSet(lab.PARAMS)) == (1e-3, 2e-4)
    assert lab.loop_steps(ParamSet(lab.PARAMS, {"loop.physics_substeps": 0})) == (1e-3, 1e-4)


def test_doubled_specimen_stiffness_in_the_copied_vrths_mjcf(tmp_path):
    """vrths-benchmark: the reference is assembled from the specimen file, as the physical half."""
    from vlab.labs import vrths_benchmark as vb
    from vlab.params import ParamSet
    paths = init_lab("vrths-benchmark", tmp_path / "vrths")
    text = paths[1].read_text()
    edited, count = re.subn(r'(<joint name="specimen"[^>]*stiffness=")1190000(")', r"\g<1>2380000\2",
                            text)
    assert count == 1
    paths[1].write_text(edited)
    res = rehearse(str(paths[0]), duration=4.0, seed=3, ideal=True)
    rec = res.record
    dt = res.report["timing"]["dt_control_s"]
    ground = np.concatenate([[0.0], rec["ground_acc"]])
    whole = vb.whole_structure(ParamSet(vb.shipped_lab().PARAMS))  # the shipped benchmark frame …
    K = np.array(whole.K, float)
    K[0, 0] += 1190e3                                       # … with the edit: k_e doubled
    exact = _exact_linear(np.asarray(whole.M, float), np.asarray(whole.C, float), K,
                          np.asarray(whole.iota, float), ground, dt)
    errors = {}
    for i in range(3):
        want = exact[1:, i]
        for half in ("hybrid", "reference"):
            got = rec[f"{half}.floor{i + 1}.disp"]
            errors[(half, i + 1)] = 100 * np.sqrt(np.mean((got - want) ** 2)) / np.max(np.abs(want))
    print({f"{h}.floor{i}": float(e) for (h, i), e in errors.items()})
    # the hybrid floors carry the integrator's O(dt²) error at the benchmark's 4096 Hz (measured
    # 6.2–6.5e-4 %; bound 2e-3 %, 3×); the reference is exact to round-off (measured 9e-12 %)
    assert max(e for (h, _), e in errors.items() if h == "hybrid") < 2e-3
    assert max(e for (h, _), e in errors.items() if h == "reference") < 1e-9
    assert rec["specimen.stiffness"][0] == pytest.approx(2380e3, rel=1e-12)


@pytest.mark.parametrize("preset", ["jhu-4story", "ub-3story", "vrths-benchmark",
                                    "berkeley-insulator", "lehigh-3story", "lehigh-9story"])
def test_init_lab_of_every_preset_reads_back_as_its_defaults(tmp_path, preset):
    """Ungrouped parameters (vrths' ``case``, ub's ``alpha_m``) go in [parameters] itself."""
    from vlab.labs import get_preset
    paths = init_lab(preset, tmp_path / "lab")
    lab = load_lab_file(paths[0])
    got = {q.key: q.default for q in lab.params if not q.key.startswith("specimen.")}
    want = {q.key: q.default for q in get_preset(preset).params if not q.key.startswith("specimen.")}
    assert got == want


@pytest.mark.slow
def test_stiffer_bracing_in_the_copied_lehigh_mjcf_changes_both_halves(tmp_path):
    """lehigh-3story: the DBF of the reference is linearised from the specimen file."""
    from vlab.labs.lehigh import LEHIGH_3STORY as LAB
    from vlab.params import ParamSet
    paths = init_lab("lehigh-3story", tmp_path / "l3")
    text = paths[1].read_text()
    edited, count = re.subn(r'(<fixed name="brace1_spring" stiffness=")48600000(")',
                            r"\g<1>72900000\2", text)
    assert count == 1
    paths[1].write_text(edited)
    lab = load_lab_file(paths[0])
    p = lab.kind.analysis.lehigh_params(ParamSet(lab.params))   # the seed's model's values
    shipped = LAB.whole(ParamSet(LAB.PARAMS)).K
    dk = LAB.whole(p).K - shipped                 # the bracing couples floor 1 and its DOF
    brace = LAB.case.n_floors                       # first bracing DOF after the floors
    assert dk[0, 0] == pytest.approx(24.3e6, rel=1e-9)
    assert dk[brace, brace] == pytest.approx(24.3e6, rel=1e-9)
    assert dk[0, brace] == pytest.approx(-24.3e6, rel=1e-9)
    assert np.abs(dk).sum() == pytest.approx(4 * 24.3e6, rel=1e-9)
    over = {"damper.control": "passive-on", "partition.integrator": "exact-linear"}
    r = rehearse(str(paths[0]), ideal=True, duration=4, seed=2, overrides=over)
    assert r.status == "completed"
    for name in ("floor1.disp", "floor2.disp", "floor3.disp", "damper1.force"):
        assert r.accuracy[name]["rms_error_pct"] < 0.5, name
    ref = rehearse("lehigh-3story", ideal=True, duration=4, seed=2, overrides=over).record
    d_ref = ref["reference.damper1.force"] - r.record["reference.damper1.force"]
    assert np.sqrt(np.mean(d_ref ** 2)) > 0.01 * np.max(np.abs(ref["reference.damper1.force"]))


@pytest.mark.slow
def test_softer_insulator_in_the_copied_berkeley_mjcf_changes_both_halves(tmp_path):
    """berkeley-insulator: the conventional-test rig (the reference) takes the specimen file's insulator."""
    paths = init_lab("berkeley-insulator", tmp_path / "b")
    text = paths[1].read_text()
    # every hinge of the insulator 36 % softer: its fixed-base frequency falls by about 20 %
    edited, count = re.subn(r'(<joint name="insulator_h\d" stiffness=")([0-9.e+]+)(")',
                            lambda m: f"{m[1]}{0.64 * float(m[2])!r}{m[3]}", text)
    assert count == 5
    paths[1].write_text(edited)
    shipped = rehearse("berkeley-insulator", ideal=True, duration=4, seed=1).report
    r = rehearse(str(paths[0]), ideal=True, duration=4, seed=1)
    f = r.report["insulator_frequency_hz"]
    f0 = shipped["insulator_frequency_hz"]
    assert f["rths"] == pytest.approx(f["cst"], rel=1e-3)          # both halves alike
    assert 0.75 < f["rths"] / f0["rths"] < 0.85                      # and the edit is what moved
    for name, acc in r.report["accuracy_vs_target_motion"].items():
        assert acc["rms_error_pct"] < 1.0, name


def test_stiffer_storey_in_the_copied_ub_mjcf_changes_both_halves(tmp_path):
    """ub-3story: the built storey's columns (spring and dashpot) are the reference's storey 2."""
    paths = init_lab("ub-3story", tmp_path / "ub")
    text = paths[1].read_text()
    edited, count = re.subn(r'(name="columns"[^>]*biasprm="0 )-50000( -350")', r"\g<1>-100000\2", text)
    assert count == 1
    paths[1].write_text(edited)
    lab = load_lab_file(paths[0])
    from vlab.params import ParamSet
    k = lab.kind.whole_structure(ParamSet(lab.params)).K
    # the closed form: storeys of 5e4, 1e5, 5e4 N/m
    np.testing.assert_allclose(k, [[1.5e5, -1e5, 0], [-1e5, 1.5e5, -5e4], [0, -5e4, 5e4]])
    r = rehearse(str(paths[0]), ideal=True, seed=3, duration=6)
    assert r.status == "completed"
    for name, acc in r.accuracy.items():
        assert acc["rms_error_pct"] < 1.0, name
    shipped = rehearse("ub-3story", ideal=True, seed=3, duration=6).record["reference.floor2.disp"]
    edited_ref = r.record["reference.floor2.disp"]
    assert np.sqrt(np.mean((shipped - edited_ref) ** 2)) > 0.05 * np.max(np.abs(shipped))
