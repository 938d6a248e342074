"""The specimen files in vlab/assets/: each loads, runs free at its own step, and is its design."""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from vlab import mjcf
from vlab.cli import main

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tools"))
import generate_assets  # noqa: E402

ASSETS = sorted(p.name for p in mjcf.ASSET_DIR.glob("*.xml"))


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
    from vlab.labs import jhu_4story as jhu
    from vlab.params import ParamSet
    # a file edit that no parameter touches survives a --set of another attribute
    src = mjcf.asset_path("jhu-4story.xml").read_text()
    edited = tmp_path / "jhu.xml"
    edited.write_text(src.replace('name="table" type="slide" damping="200"',
                                  'name="table" type="slide" damping="250"'))
    p = ParamSet(jhu.PARAMS, {"structure.storey_stiffness": 6e4, "specimen.file": str(edited)})
    model = jhu.build_physical(p).compile()
    j = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
    assert model.jnt_stiffness[j("storey1")] == 6e4
    assert model.dof_damping[model.jnt_dofadr[j("table")]] == 250.0
    # the ideal model takes the file's values of its elements too
    ideal = jhu.build_physical(ParamSet(jhu.PARAMS, {"specimen.file": str(edited)}), ideal=True)
    assert ideal.compile().nv == 1


def test_missing_specimen_file_is_an_input_error(tmp_path, capsys):
    assert main(["export-mjcf", "jhu-4story", str(tmp_path / "x.xml"),
                 "--set", f"specimen.file={tmp_path / 'nope.xml'}"]) == 2
    assert "does not exist" in capsys.readouterr().err
