"""jhu-4story, a lab file of the shake-table kind, reproduces the preset's own code (issue 26).

``vlab/labs/jhu_4story/lab.toml`` is a ``kind = "shake-table"`` lab file
(force partition) on the shipped MJCF, with the kind's options for what jhu
does differently (``[[channel]] controller =
"loop-shaping"`` and its design settings, ``load_cell_range``, ``ram_joint``,
no velocity sensor; ``[specimen] lvdts`` and ``daq``; ``[table] achieved``).
It names the seed's analysis, :class:`vlab.labs.jhu_4story.analysis.JhuAnalysis`.
Its 3-s reports (seed 7, the report fixtures' cases) equal the preset's
fixture at 1e-9 relative, entry for entry: the ideal case on any machine, the
realistic one on the pinned CPU paths in a child process (the fixture's
conditions, ``reports_baseline.py``). The analysis's interaction step test,
``identify``, ``stability`` and ``plan`` demands equal what the preset's own
code computed (``data/jhu_analysis_before.json``, ``jhu_analysis_baseline.py``)
at 1e-9, on the pinned paths too.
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

import jhu_analysis_baseline as jb

LAB = "jhu-4story"
LAB_FILE = Path(__file__).parents[2] / "vlab" / "labs" / "jhu_4story" / "lab.toml"


def _compare_with_fixture(recorded: dict, got: dict) -> None:
    want = {k: v for k, v in recorded.items() if k not in rb.IGNORED}
    errors: list = []
    _compare("jhu-4story", want, json.loads(json.dumps(got)), errors)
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
def test_the_seed_analysis_equals_the_presets_own_code():
    """Interaction step (PID, TVC; with and without C_D), identify, stability, plan at 1e-9."""
    want = json.loads(jb.FIXTURE.read_text())
    got = rb.call_pinned(Path(jb.__file__).parent, "jhu_analysis_baseline", "on_the_kind", LAB)
    errors: list = []
    _compare("analysis", {k: v for k, v in want.items() if k not in ("commit", "pinned_cpu")},
             got, errors)
    assert not errors, "\n".join(errors[:20])
    # seed 001, Fig. 3: C_D removes more than 99 % of the table's push on the force actuator
    step = got["interaction"]
    assert step["pid-cd"][1] < 0.005 * step["pid-no-cd"][1]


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
    text = LAB_FILE.read_text().replace('"../../assets/jhu-4story.xml"',
                                        repr(str(LAB_FILE.parents[2] / "assets" /
                                                 "jhu-4story.xml")).replace("'", '"'))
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


@pytest.mark.slow
def test_an_init_lab_copy_rehearses_as_the_preset_to_the_fixtures(tmp_path):
    """``vlab init-lab --from jhu-4story`` + rehearse: the preset's report fixtures at 1e-9."""
    from vlab.labfile import init_lab
    paths = init_lab("jhu-4story", tmp_path / "jhu")
    assert [p.name for p in paths] == ["jhu-4story.toml", "jhu-4story.xml"]
    copy = str(paths[0])
    _compare_with_fixture(FIXTURE["cases"]["jhu-4story --ideal"], rb.run_case(copy, True))
    got = rb.call_pinned(Path(rb.__file__).parent, "reports_baseline", "realistic_case_with",
                         copy, {})
    _compare_with_fixture(PINNED["cases"]["jhu-4story"], got)


@pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")
def test_every_built_in_compensator_runs_compiled():
    """The kind's block runs every library compensator on the force channel: every step compiled."""
    from vlab.labs import get_preset
    from vlab.rehearsal import rehearse
    names = sorted(get_preset(LAB).compensators)
    assert len(names) == 9 and "pseudo-inverse" in names
    for name in names:
        r = rehearse(LAB, duration=0.3, seed=1, compensator=name)
        assert r.status == "completed", (name, r.abort_reason)
        assert r.report["timing"]["compiled_steps"] == r.record.n == 300, name
