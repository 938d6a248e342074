"""berkeley-insulator as a lab file of the shake-table kind reproduces the preset (issue 26).

The shipped ``vlab/labs/berkeley_insulator/lab.toml`` is a ``kind =
"shake-table"`` lab file (table partition on a computed support) on the
shipped MJCF, with ``[lab] analysis =
"vlab.labs.berkeley_insulator:BerkeleyAnalysis"`` for what seed 003 defines
beyond the kind (the insulator regenerated from ``insulator.*``, the support
from ``support.*``, the DAQ in the seed's order, the outputs ``support.*`` /
``insulator.*`` against the conventional shake-table test, the bare-table
feed-forward error compensator, the seed's report sections). Its 3-s reports
(seed 7, the report fixtures' cases, recorded from the preset's former code)
equal the fixture entries at 1e-9 relative, with no entry more or less: the ideal case on any machine,
the realistic one on the pinned CPU paths in a child process (the fixture's
conditions, ``reports_baseline.py``).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import reports_baseline as rb
from test_reports_unchanged import FIXTURE, PINNED, _compare

from tests.compiled_harness import assert_same_run, run_both
from vlab.errors import InputError
from vlab.jit import ENABLED
from vlab.labs import shipped_lab_file

LAB = str(shipped_lab_file("berkeley-insulator"))
ASSETS = Path(LAB).parents[2] / "assets"


def _compare_with_fixture(recorded: dict, got: dict) -> None:
    got = json.loads(json.dumps(got))
    want = {k: v for k, v in recorded.items() if k not in rb.IGNORED}
    errors: list = []
    _compare("berkeley-insulator", want, got, errors)
    assert not errors, "\n".join(errors[:20])


@pytest.mark.slow
def test_ideal_report_equals_the_presets_fixture():
    _compare_with_fixture(FIXTURE["cases"]["berkeley-insulator --ideal"], rb.run_case(LAB, True))


@pytest.mark.slow
def test_realistic_report_equals_the_presets_pinned_fixture():
    got = rb.call_pinned(Path(rb.__file__).parent, "reports_baseline", "realistic_case_with",
                         LAB, {})
    _compare_with_fixture(PINNED["cases"]["berkeley-insulator"], got)


@pytest.mark.slow
@pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")
@pytest.mark.parametrize("compensator", ["feedforward-error", "none", "inverse"])
def test_compiled_equals_plain(monkeypatch, compensator):
    compiled, plain = run_both(monkeypatch, LAB, seed=3, duration=0.4, compensator=compensator)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 400
    assert_same_run(compiled, plain)


@pytest.mark.slow
@pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")
def test_ideal_compiled_equals_plain(monkeypatch):
    compiled, plain = run_both(monkeypatch, LAB, seed=3, duration=0.4, ideal=True)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 400
    assert_same_run(compiled, plain)


def test_the_seeds_outputs_sensors_and_parameters():
    from vlab.labfile import load_lab_file
    preset = load_lab_file(LAB)
    assert preset.outputs == ("support.disp", "support.abs_acc", "insulator.top_abs_acc",
                              "insulator.base_strain", "insulator.base_force")
    assert preset.sensors == ("table.lvdt", "table.acc", "table.dp_force", "specimen.load_cell",
                              "insulator.top_acc", "insulator.strain_a", "insulator.strain_b")
    keys = {q.key for q in preset.params}
    assert {"insulator.frequency_hz", "support.mass", "table.platform_mass",
            "sensors.strain_noise", "partition.integrator", "table.friction"} <= keys
    assert "feedforward-error" in preset.compensators


def test_empty_joints_need_an_analysis_that_names_the_outputs(tmp_path):
    from vlab.labfile import load_lab_file
    text = Path(LAB).read_text().replace('analysis = "vlab.labs.berkeley_insulator:BerkeleyAnalysis"\n', "")
    text = text.replace('"../../assets/', json.dumps(str(ASSETS))[:-1] + '/')
    text = text[:text.index("[parameters.specimen]")]     # the seed's own parameter
    f = tmp_path / "lab.toml"
    f.write_text(text)
    with pytest.raises(InputError) as exc:
        load_lab_file(f)
    assert "[specimen] joints = []" in str(exc.value) and "\n" not in str(exc.value)
