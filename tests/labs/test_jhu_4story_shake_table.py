"""jhu-4story as a lab file of the shake-table kind reproduces the preset (issue 26, Stage 1).

``data/jhu_4story_shake_table.toml`` is jhu-4story written as a ``kind =
"shake-table"`` lab file (force partition) on the shipped MJCF, with the
kind's options for what jhu does differently (``[[channel]] controller =
"loop-shaping"`` and its design settings, ``load_cell_range``, ``ram_joint``,
no velocity sensor; ``[specimen] lvdts`` and ``daq``; ``[table] achieved``).
Its 3-s reports (seed 7, the report fixtures' cases) equal the preset's
fixture entries at 1e-9 relative: the ideal case on any machine, the
realistic one on the pinned CPU paths in a child process (the fixture's
conditions, ``reports_baseline.py``). The kind's own extra entries
(``structure``, ``table``) are not in the preset's report; they are listed.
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

LAB = str(Path(__file__).parent / "data" / "jhu_4story_shake_table.toml")
#: the kind's report entries the preset's report does not have
KIND_ONLY = {"structure", "table"}


def _compare_with_fixture(recorded: dict, got: dict) -> None:
    got = json.loads(json.dumps(got))
    want = {k: v for k, v in recorded.items() if k not in rb.IGNORED}
    assert set(got) - set(want) <= KIND_ONLY, sorted(set(got) - set(want))
    errors: list = []
    _compare("jhu-4story", want, {k: v for k, v in got.items() if k in want}, errors)
    assert not errors, "\n".join(errors[:20])


@pytest.mark.slow
def test_ideal_report_equals_the_presets_fixture():
    _compare_with_fixture(FIXTURE["cases"]["jhu-4story --ideal"], rb.run_case(LAB, True))


@pytest.mark.slow
def test_realistic_report_equals_the_presets_pinned_fixture():
    got = rb.call_pinned(Path(rb.__file__).parent, "reports_baseline", "realistic_case_with",
                         LAB, {})
    _compare_with_fixture(PINNED["cases"]["jhu-4story"], got)


@pytest.mark.slow
@pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")
def test_the_loop_shaping_force_loop_runs_compiled_as_plain(monkeypatch):
    compiled, plain = run_both(monkeypatch, LAB, seed=3, duration=0.5)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n == 500
    assert_same_run(compiled, plain)
    compiled, plain = run_both(monkeypatch, LAB, seed=3, duration=0.3, compensator="none",
                               overrides={"force.decoupling": False})
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n
    assert_same_run(compiled, plain)


def _lab_file(tmp_path, **changes) -> Path:
    text = Path(LAB).read_text().replace('"../../../vlab/assets/jhu-4story.xml"',
                                         repr(str(Path(rb.__file__).parents[2] / "vlab" /
                                                  "assets" / "jhu-4story.xml")).replace("'", '"'))
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new)
    f = tmp_path / "lab.toml"
    f.write_text(text)
    return f


@pytest.mark.parametrize("old, new, message", [
    ('controller = "loop-shaping"', 'controller = "effective-force"',
     "the effective-force loop needs the piston velocity sensor"),
    ('controller = "loop-shaping"', 'controller = "shaped"', "controller = 'shaped': unknown"),
    ('"force.load_cell"]', '"force.velocity"]', "[specimen] daq"),
    ("load_cell_range = 5000.0", "load_cell_range = -1.0", "load_cell_range = -1.0"),
    ('ram_joint = "load_cell"', 'ram_joint = "storey1"', "ram_joint"),
    ('lvdts = ["floor1_lvdt"]', 'lvdts = ["table_lvdt"]', "does not measure joint 'storey1'"),
    ('achieved = "sampled"', 'achieved = "measured"', "[table] achieved = 'measured'"),
])
def test_the_new_keys_refuse_bad_values_in_one_line(tmp_path, old, new, message):
    from vlab.labfile import load_lab_file
    with pytest.raises(InputError) as exc:
        load_lab_file(_lab_file(tmp_path, **{old: new}))
    assert message in str(exc.value) and "\n" not in str(exc.value)
