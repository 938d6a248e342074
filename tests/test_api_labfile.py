"""The Python API rehearses a lab file exactly as the command line does (issue 30).

``vlab init-lab --from jhu-4story``, storey 1's stiffness doubled in the MJCF copy:
``vlab.load_lab(PATH).rehearse(…)`` and ``vlab rehearse PATH … --out DIR`` give the same
peaks and accuracy, and both differ from the shipped preset's (so the API cannot be reading
the preset by its id). The other API doors (``vlab.testing``, the pytest fixtures) take the
same path.
"""

from __future__ import annotations

import json

import pytest

import vlab
from vlab import cli

RUN = dict(ideal=True, duration=2.0, seed=1)
CLI_RUN = ["--ideal", "--duration", "2", "--seed", "1"]


@pytest.fixture(scope="module")
def edited_lab(tmp_path_factory):
    """An init-lab copy of jhu-4story with storey 1's stiffness doubled in its MJCF."""
    d = tmp_path_factory.mktemp("lab") / "mylab"
    assert cli.main(["init-lab", "--from", "jhu-4story", str(d)]) == 0
    xml = d / "jhu-4story.xml"
    text = xml.read_text()
    old = '<joint name="storey1" type="slide" stiffness="50000"'
    assert text.count(old) == 1, "the shipped specimen changed: update this test"
    xml.write_text(text.replace(old, '<joint name="storey1" type="slide" stiffness="100000"'))
    return d / "jhu-4story.toml"


def _figures(report: dict) -> dict:
    return {"peaks": report["peaks"], "accuracy": report["accuracy"],
            "status": report["status"]}


def test_api_and_cli_give_the_same_report_for_an_edited_lab_file(edited_lab, tmp_path):
    api = vlab.load_lab(str(edited_lab)).rehearse(**RUN).report
    out = tmp_path / "cli"
    assert cli.main(["rehearse", str(edited_lab), *CLI_RUN, "--out", str(out)]) == 0
    by_cli = json.loads((out / "report.json").read_text())
    assert _figures(api) == _figures(json.loads(json.dumps(by_cli)))
    shipped = vlab.load_lab("jhu-4story").rehearse(**RUN).report
    # the edit shows: storey 1 twice as stiff changes the peaks (the old API gave these)
    assert api["peaks"] != shipped["peaks"]
    key = "hybrid.floor1.disp" if "hybrid.floor1.disp" in api["peaks"] else sorted(api["peaks"])[0]
    assert api["peaks"][key] != pytest.approx(shipped["peaks"][key], rel=1e-3)
    print(f"edited lab file: API {key} peak {api['peaks'][key]:.6g}, CLI "
          f"{by_cli['peaks'][key]:.6g}, shipped preset {shipped['peaks'][key]:.6g}")


def test_other_api_doors_take_the_lab_file(edited_lab):
    from vlab.pytest_plugin import vlab_lab
    lab = vlab.load_lab(edited_lab)                         # a Path works as well as a str
    again = lab.with_params(**{"table.kp": 1500.0})
    assert again.preset is lab.preset                       # the file's lab, not the preset id
    fixture = getattr(vlab_lab, "__wrapped__", None) or vlab_lab.__pytest_wrapped__.obj

    class Req:
        param = str(edited_lab)

    from_fixture = fixture(Req())
    assert from_fixture.preset.kind is not None
    a = from_fixture.rehearse(**RUN).report["peaks"]
    assert a == lab.rehearse(**RUN).report["peaks"]
