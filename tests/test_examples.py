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


@pytest.mark.slow
def test_example_test_suites_pass_through_the_plugin():
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(EXAMPLES)],
                       capture_output=True, text=True, timeout=1800, cwd=EXAMPLES)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]
    assert " passed" in p.stdout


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
