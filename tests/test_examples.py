"""Every example in examples/ runs, and its pytest suite passes through vlab's plugin."""

import pathlib
import subprocess
import sys

import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
SCRIPTS = sorted(p for p in EXAMPLES.glob("*.py") if not p.name.startswith(("test_", "conftest")))


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_example_script_runs(script):
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=900,
                       cwd=EXAMPLES)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.strip()


def test_example_test_suites_are_collected_by_the_normal_run():
    """examples/test_*.py run in the suite itself (pyproject testpaths), through vlab's plugin
    fixtures, not in a subprocess of their own."""
    import tomllib
    cfg = tomllib.loads((EXAMPLES.parent / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert "examples" in cfg["testpaths"]
    assert sorted(EXAMPLES.glob("test_*.py")), "the examples hold test suites"


LAB_FILES = sorted(EXAMPLES.glob("*/*.toml"))


@pytest.mark.parametrize("lab_file", LAB_FILES, ids=lambda p: p.parent.name)
def test_example_lab_file_rehearses(lab_file, tmp_path):
    """Every example lab file (TOML + MJCF, no Python) rehearses 1 s realistically to completion."""
    from vlab.cli import main
    assert LAB_FILES, "the examples hold lab files"
    assert main(["rehearse", str(lab_file), "--duration", "1", "--out", str(tmp_path)]) == 0
    import json
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["status"] == "completed"
    assert report["timing"]["simulated_s"] == pytest.approx(1.0, abs=0.01)
