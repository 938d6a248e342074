"""The specimen files in vlab/assets/: each loads, runs free at its own step, is its design,
and is well-formed XML (as are the example's files and what init-lab and export-mjcf write)."""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from vlab import mjcf
from vlab.cli import main
from vlab.labfile import init_lab
from vlab.labs import PRESET_IDS

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import generate_assets  # noqa: E402

ASSETS = sorted(p.name for p in mjcf.ASSET_DIR.glob("*.xml"))
REPO = Path(__file__).resolve().parents[2]
#: every MJCF file vlab ships, the examples' included
SHIPPED_XML = sorted([*mjcf.ASSET_DIR.rglob("*.xml"), *(REPO / "examples").rglob("*.xml")])


def _run_free(path: Path, seconds: float = 2.0) -> mujoco.MjData:
    """Load an MJCF as MuJoCo's viewer would and step it ``seconds`` at its own timestep."""
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    # a small push on every joint so that the run is not a model at rest
    data.qvel[:] = 1e-3
    n = int(round(seconds / model.opt.timestep))
    mujoco.mj_step(model, data, n)
    assert np.isclose(data.time, seconds)
    counts = [int(data.warning[i].number) for i in range(len(data.warning))]
    assert not any(counts), f"{path.name}: MuJoCo warnings {counts}"
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qacc))
    return data


def _parse_xml(path: Path) -> ET.Element:
    """The root of ``path`` parsed by ElementTree (a strict XML parser, unlike MuJoCo's).

    Parameters
    ----------
    path : Path
        An MJCF file.
    """
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        pytest.fail(f"{path.name} is not well-formed XML: {exc}")


def test_every_preset_asset_is_shipped():
    assert set(ASSETS) == set(generate_assets.asset_designs())


@pytest.mark.parametrize("name", ASSETS)
def test_asset_runs_free_at_its_own_timestep_without_warning(name):
    model = mujoco.MjModel.from_xml_path(str(mjcf.asset_path(name)))
    assert model.opt.timestep < 0.002  # its own step, not MuJoCo's default
    _run_free(mjcf.asset_path(name))


@pytest.mark.parametrize("name", ASSETS)
def test_asset_compiles_to_its_design(name):
    design, option, _ = generate_assets.asset_designs()[name]
    spec = design()
    mjcf.set_option(spec, *(option() if callable(option) else option))
    assert generate_assets.models_equal(spec.compile(), mjcf.load_spec(mjcf.asset_path(name)).compile())


@pytest.mark.parametrize("lab", ["jhu-4story", "ub-3story", "vrths-benchmark", "berkeley-insulator",
                                 "lehigh-3story", "lehigh-9story"])
def test_export_mjcf_carries_the_physics_step_and_runs(lab, tmp_path, capsys):
    out = tmp_path / f"{lab}.xml"
    assert main(["export-mjcf", lab, str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.opt.timestep < 0.002
    _run_free(out)


def test_set_edits_the_loaded_specimen_and_only_what_it_changes(tmp_path):
    from vlab.labs import get_preset
    from vlab.params import ParamSet
    lab = get_preset("jhu-4story").kind
    # a file edit that no parameter touches survives a --set of another attribute
    src = mjcf.asset_path("jhu-4story.xml").read_text()
    edited = tmp_path / "jhu.xml"
    edited.write_text(src.replace('name="storey1" type="slide" stiffness="50000"',
                                  'name="storey1" type="slide" stiffness="60000"'))
    p = ParamSet(lab.PARAMS, {"table.roller_damping": 250.0, "specimen.file": str(edited)})
    model = lab.build_physical(p).compile()
    j = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
    assert model.jnt_stiffness[j("storey1")] == 6e4
    assert model.dof_damping[model.jnt_dofadr[j("table")]] == 250.0
    # the ideal model takes the file's values of its elements too (the ram removed: storey 1)
    ideal = lab.build_physical(ParamSet(lab.PARAMS, {"specimen.file": str(edited)}), ideal=True)
    model = ideal.compile()
    assert model.nv == 1 and model.jnt_stiffness[0] == 6e4


def test_missing_specimen_file_is_an_input_error(tmp_path, capsys):
    assert main(["export-mjcf", "jhu-4story", str(tmp_path / "x.xml"),
                 "--set", f"specimen.file={tmp_path / 'nope.xml'}"]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_shipped_mjcf_files_are_all_checked():
    names = {p.name for p in SHIPPED_XML}
    assert set(ASSETS) <= names and "first_storey_brace.xml" in names


@pytest.mark.parametrize("path", SHIPPED_XML, ids=lambda p: str(p.relative_to(REPO)))
def test_shipped_mjcf_is_well_formed_xml(path):
    """ElementTree, lxml and XML editors read it (no '--' in a comment, which MuJoCo tolerates)."""
    assert _parse_xml(path).tag == "mujoco"


@pytest.mark.parametrize("preset_id", PRESET_IDS)
def test_init_lab_writes_well_formed_mjcf(preset_id, tmp_path):
    written = [p for p in init_lab(preset_id, tmp_path / preset_id) if p.suffix == ".xml"]
    assert written
    for path in written:
        assert _parse_xml(path).tag == "mujoco"


@pytest.mark.parametrize("preset_id", PRESET_IDS)
def test_export_mjcf_writes_well_formed_xml_that_loads(preset_id, tmp_path, capsys):
    out = tmp_path / f"{preset_id}.xml"
    assert main(["export-mjcf", preset_id, str(out)]) == 0
    assert _parse_xml(out).tag == "mujoco"
    assert mujoco.MjModel.from_xml_path(str(out)).nu > 0


def test_export_mjcf_of_a_file_with_dashes_in_its_comment_is_well_formed(tmp_path, capsys):
    """MjSpec.to_xml writes the file's comment back; a user's '--' must not reach the export."""
    src = mjcf.asset_path("jhu-4story.xml").read_text()
    user = tmp_path / "jhu.xml"
    user.write_text(src.replace("<!--", "<!-- edited, run with vlab rehearse --set a=1 ---", 1))
    out = tmp_path / "out.xml"
    assert main(["export-mjcf", "jhu-4story", str(out), "--set", f"specimen.file={user}"]) == 0
    assert _parse_xml(out).tag == "mujoco"
    assert "- -set a=1" in out.read_text()
    assert mujoco.MjModel.from_xml_path(str(out)).nu > 0
