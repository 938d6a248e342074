"""lehigh-3story's lab file, of the displacement kind, reproduces the preset's fixtures (issue 26).

``vlab/labs/lehigh_3story/lab.toml`` (the shipped preset) is a
``kind = "displacement"`` lab file on the shipped MJCF: the DBF's three floors
as joint channels, the bracing DOF ``brace1`` undriven (``[specimen]
undriven``), the MR damper a ``[[device]]`` on it, the ideal actuators by the
kind's path rule (``loading.ideal = "path"``: :mod:`vlab.labs.displacement.path`),
and ``[lab] analysis = "vlab.labs.lehigh.seed_analysis:LehighAnalysis"`` for
what seed 002 defines beyond the kind (the partition of the analytical floors,
the motion's intensity and time scale, the damper regulator designed on the
identified DBF, J1–J8 and the reference with the damper; realistic: the
seed's DAQ order, damper-noise draws, MIMO model-based control identified on
the set-up and storey-drift interlock) with the kind's ``actuator.servo =
"pid-dp"`` servo. Its ideal 3-s report (seed 7, the fixture's case and its
recorded ``motion.time_scale``) equals the preset's fixture entry at 1e-9
relative, with no entry more or less, and its realistic one the pinned
fixture's (on the pinned CPU paths, in a child process); so does
lehigh-9story's (``vlab/labs/lehigh_9story/lab.toml``: two bracing DOFs
undriven, damper2 on the fixed tendon ``damper2_stroke``).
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

LAB = str(shipped_lab_file("lehigh-3story"))
LAB9 = str(shipped_lab_file("lehigh-9story"))


def _run(ideal: bool, lab: str = LAB, preset: str = "lehigh-3story") -> dict:
    from vlab.rehearsal import rehearse
    report = rehearse(lab, duration=rb.DURATION_S, seed=rb.SEED, ideal=ideal,
                      overrides=rb.RECORDED_WITH[preset]).report
    return {k: v for k, v in report.items() if k not in rb.IGNORED}


def _compare_with_fixture(recorded: dict, got: dict) -> None:
    got = json.loads(json.dumps(got))
    want = {k: v for k, v in recorded.items() if k not in rb.IGNORED}
    errors: list = []
    _compare("lehigh-3story", want, got, errors)
    assert not errors, "\n".join(errors[:20])


@pytest.mark.slow
def test_ideal_report_equals_the_presets_fixture():
    _compare_with_fixture(FIXTURE["cases"]["lehigh-3story --ideal"], _run(True))


@pytest.mark.slow
@pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")
@pytest.mark.parametrize("lab", [LAB, LAB9], ids=["3story", "9story"])
def test_ideal_path_compiled_equals_plain(monkeypatch, lab):
    # the path rule's compiled block (displacement.path_compiled): every step, as the plain ones
    compiled, plain = run_both(monkeypatch, lab, seed=3, duration=0.4, ideal=True)
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n > 400
    assert_same_run(compiled, plain)


@pytest.mark.slow
@pytest.mark.skipif(not ENABLED, reason="kernels not compiled (VLAB_JIT=0 or no numba)")
@pytest.mark.parametrize("compensator", ["mimo-model-based", "diagonal-model-based", "none",
                                         "polynomial"])
def test_realistic_compiled_equals_plain(monkeypatch, compensator):
    # the kind's servo block with the pid-dp servos, the seed's control and its drift interlock
    compiled, plain = run_both(monkeypatch, LAB, seed=3, duration=0.4, compensator=compensator,
                               overrides=rb.RECORDED_WITH["lehigh-3story"])
    assert compiled.report["timing"]["compiled_steps"] == compiled.record.n > 400
    assert_same_run(compiled, plain)


@pytest.mark.slow
def test_realistic_report_equals_the_presets_pinned_fixture():
    # the pid-dp servo, the seed's DAQ order and damper noise, its MIMO model-based control
    got = rb.call_pinned(Path(rb.__file__).parent, "reports_baseline", "realistic_case_with",
                         LAB, rb.RECORDED_WITH["lehigh-3story"])
    _compare_with_fixture(PINNED["cases"]["lehigh-3story"], got)


@pytest.mark.slow
def test_9story_ideal_report_equals_the_presets_fixture():
    # two dampers: damper2 on the fixed tendon brace2 - floor1; the fixture's shear idealisation
    _compare_with_fixture(FIXTURE["cases"]["lehigh-9story --ideal"],
                          _run(True, LAB9, "lehigh-9story"))


@pytest.mark.slow
def test_9story_realistic_report_equals_the_presets_pinned_fixture():
    got = rb.call_pinned(Path(rb.__file__).parent, "reports_baseline", "realistic_case_with",
                         LAB9, rb.RECORDED_WITH["lehigh-9story"])
    _compare_with_fixture(PINNED["cases"]["lehigh-9story"], got)


def test_the_seeds_outputs_and_parameters():
    from vlab.labfile import load_lab_file
    preset = load_lab_file(LAB)
    assert preset.outputs[-1] == "damper1.force"
    keys = {q.key for q in preset.params}
    assert {"motion.intensity", "damper.control", "dbf.brace_mass", "loading.ideal",
            "partition.integrator", "actuator.kp", "device.damper1.law"} <= keys
    assert not {"substructure.integrator", "servo.kp", "actuator.valve_time_constant"} & keys
    assert {q.key: q.default for q in preset.params}["loading.ideal"] == "path"


def test_undriven_joint_errors_name_the_joint(tmp_path):
    from vlab.labfile import load_lab_file
    asset = json.dumps(str(Path(rb.__file__).parents[2] / "vlab" / "assets" / "lehigh-3story.xml"))
    text = Path(LAB).read_text().replace('"../../assets/lehigh-3story.xml"', asset)
    f = tmp_path / "lab.toml"
    f.write_text(text.replace('undriven = ["brace1"]', 'undriven = ["brace9"]'))
    with pytest.raises(InputError) as exc:
        load_lab_file(f)
    assert "brace9" in str(exc.value) and "[specimen] undriven" in str(exc.value)
    assert "\n" not in str(exc.value)
    f.write_text(text.replace('undriven = ["brace1"]\n', ""))
    with pytest.raises(InputError) as exc:
        load_lab_file(f)
    assert "[specimen] undriven" in str(exc.value) and "brace1" in str(exc.value)


@pytest.mark.slow
def test_plan_equals_the_presets():
    # vlab plan on the lab file gives the preset's demands, governing limit and safe scale
    from vlab.demand_plan import plan
    kw = dict(duration=3.0, overrides=rb.RECORDED_WITH["lehigh-3story"], stability=False)
    a, b = plan("lehigh-3story", **kw), plan(LAB, **kw)
    for key in ("demands", "governing", "max_safe_scale", "max_safe_pga_g", "ratios",
                "assumptions"):
        assert a[key] == b[key], key
