"""The displacement kind's seed hook (``[lab] analysis``), on vrths-benchmark's own lab file.

vrths-benchmark is ``kind = "displacement"`` plus :class:`~vlab.labs.vrths_benchmark.VrthsAnalysis`;
its pinned report fixtures (``test_reports_unchanged.py``) check the runs. Here: the hook's
pieces against what the lab file says, and the errors of a bad ``analysis`` entry.
"""

from __future__ import annotations

import re
import shutil
import tomllib

import numpy as np
import pytest

from vlab.labs import get_preset, shipped_lab_file
from vlab.labs import vrths_benchmark as vb
from vlab.labs.displacement.seed import SeedAnalysis
from vlab.params import ParamSet


def _lab():
    return get_preset("vrths-benchmark").kind


def test_the_preset_is_a_lab_file_of_the_displacement_kind():
    doc = tomllib.loads(shipped_lab_file("vrths-benchmark").read_text())
    assert doc["lab"]["kind"] == "displacement"
    assert doc["lab"]["analysis"] == "vlab.labs.vrths_benchmark:VrthsAnalysis"
    lab = _lab()
    assert isinstance(lab.analysis, vb.VrthsAnalysis) and isinstance(lab.analysis, SeedAnalysis)
    keys = {q.key for q in get_preset("vrths-benchmark").params}
    assert {"case", "uncertainty.mode", "servo.a3", "partition.integrator", "daq.dac_bits",
            "actuator.piston_area"} <= keys
    assert not keys & {"plant.a3", "substructure.integrator", "daq.bits", "hydraulics.flow_law",
                       "actuator.force_limit", "actuator.velocity_limit", "specimen.stiffness"}


def test_case_one_of_the_analysis_is_the_files_substructure():
    """The file's [substructure] (the kind's numerical part) is the analysis's case 1, to 1e-12."""
    lab = _lab()
    for case in (1, 2, 3, 4):
        num = lab.numerical_structure(ParamSet(lab.PARAMS, {"case": case}))
        for a in "MCK":
            got, file = np.asarray(getattr(num, a)), np.asarray(getattr(lab.numerical, a))
            same = np.allclose(got, file, rtol=1e-12, atol=1e-12 * np.max(np.abs(file)))
            # case 1 is the file's; the others change the damping (and 2, 3 the masses), never K
            assert same == (case == 1 or a == "K" or (a == "M" and case == 4)), (case, a)


def test_a_drawn_plant_is_run_parameters_and_an_edit_of_the_mjcf():
    lab = _lab()
    p = ParamSet(lab.PARAMS)
    nom = vb.nominal_plant(p)
    assert (nom.m_e, nom.k_e) == pytest.approx((29.13, 1190e3), rel=1e-12)
    run = lab.analysis.run_plant(lab, p, False, np.random.default_rng(7))
    pp = run.data
    assert run.report["plant"]["sampled"] is True and run.report["case"] == 1
    assert run.params == {"servo.a3": pp.a3, "servo.b1": pp.b1, "servo.b2": pp.b2}
    assert run.specimen == {"specimen": {"stiffness": pp.k_e, "damping": pp.c_e}}
    m, c, k = lab.specimen_linear(p, run)       # the MJCF as built for the run
    assert (m, c, k) == pytest.approx((nom.m_e, pp.c_e, pp.k_e), rel=1e-12)
    assert run.record["specimen.stiffness"] == pytest.approx(pp.k_e, rel=1e-12)
    q = lab.run_params(p, run)
    assert q["servo.b2"] == pp.b2 and p["servo.b2"] == 99976.0        # p is not changed
    # without a seed the lab file's nominal plant: no edit
    nominal = lab.analysis.run_plant(lab, p, False, np.random.default_rng())
    assert nominal.specimen == {} and nominal.data == nom


def test_a_lab_file_without_an_analysis_reports_the_kinds_structure(tmp_path):
    """The same file without ``analysis``: the kind's own sections, no case, no plant draw."""
    from vlab.rehearsal import rehearse
    text = shipped_lab_file("vrths-benchmark").read_text()
    text = re.sub(r'^analysis = .*\n', "", text, flags=re.M)
    text = re.sub(r'^\[parameters\]\ncase = 1.*\n', "", text, flags=re.M)
    text = re.sub(r'^\[parameters\.uncertainty\]\n(.*\n)+?\n', "", text, flags=re.M)
    text = text.replace('"../../assets/vrths-benchmark.xml"', '"specimen.xml"')
    from vlab import mjcf
    shutil.copyfile(mjcf.asset_path("vrths-benchmark.xml"), tmp_path / "specimen.xml")
    (tmp_path / "bare.toml").write_text(text)
    bare = rehearse(str(tmp_path / "bare.toml"), duration=0.2, seed=7, compensator="none")
    assert "structure" in bare.report and "case" not in bare.report
    assert "benchmark" not in bare.report
    preset = rehearse("vrths-benchmark", duration=0.2, seed=7, compensator="none")
    assert "structure" not in preset.report and preset.report["case"] == 1
    assert preset.report["plant"]["sampled"] is True


def test_init_lab_copies_the_presets_own_lab_file(tmp_path):
    from vlab.labfile import INIT_HEADER, init_lab
    lab_path, xml = init_lab("vrths-benchmark", tmp_path / "copy")
    text = lab_path.read_text()
    doc = tomllib.loads(text)
    assert doc["lab"]["kind"] == "displacement" and doc["specimen"]["file"] == xml.name
    assert f"# {INIT_HEADER[0]}" in text
    shipped = tomllib.loads(shipped_lab_file("vrths-benchmark").read_text())
    shipped["specimen"]["file"] = xml.name
    assert doc == shipped


@pytest.mark.parametrize("value,message", [
    ('"vrths"', r"\[lab\] analysis = 'vrths': expected MODULE:NAME of a SeedAnalysis class"),
    ('"no_such_module_x:A"', r"\[lab\] analysis = 'no_such_module_x:A': cannot import "
                             r"'no_such_module_x'"),
    ('"vlab.labs.vrths_benchmark:plant_tf"', r"'plant_tf' is not a SeedAnalysis class in "
                                             r"'vlab.labs.vrths_benchmark'"),
    ('3', r"\[lab\] analysis = 3: expected MODULE:NAME"),
])
def test_a_bad_analysis_entry_is_a_one_line_error(tmp_path, capsys, value, message):
    from vlab import mjcf
    from vlab.cli import main
    shutil.copyfile(mjcf.asset_path("vrths-benchmark.xml"), tmp_path / "vrths-benchmark.xml")
    text = shipped_lab_file("vrths-benchmark").read_text()
    text = text.replace('analysis = "vlab.labs.vrths_benchmark:VrthsAnalysis"',
                        f"analysis = {value}")
    text = text.replace('"../../assets/vrths-benchmark.xml"', '"vrths-benchmark.xml"')
    (tmp_path / "lab.toml").write_text(text)
    assert main(["rehearse", str(tmp_path / "lab.toml"), "--duration", "0.05"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "lab.toml" in err and re.search(message, err), err
