"""The shake-table kind's rollers and physics-step rule (:mod:`vlab.labs.shake_table.rig`).

On ``examples/frame_on_table`` (rollers 2000 N·s/m, no dry friction in its MJCF;
rigid mass on the table 850 kg, three 300 kg floors). The truth for the
Coulomb friction is Newton's law on the platform, written by hand: the oil
column's force less the rigid mass times the table's acceleration, the
rollers' damping times its velocity and the floors' inertia forces leaves the
friction force, which MuJoCo's dry-friction constraint holds at ``F_c·sign(v)``
while the platform slides.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vlab.labfile import load_lab_file
from vlab.labs.shake_table.specimen import build_physical
from vlab.params import ParamSet
from vlab.rehearsal import rehearse

LAB = Path(__file__).resolve().parents[2] / "examples" / "frame_on_table" / "frame_on_table.toml"
#: what the example's files say
M_ON_TABLE, M_FLOOR, C_ROLLERS = 850.0, 300.0, 2000.0
QUIET = {"table.control": "pid", "sensors.acc_noise": 0.0, "sensors.lvdt_noise": 0.0,
         "sensors.force_noise": 0.0, "sensors.adc_bits": 32}


def _table_dof(model):
    return model.joint("table").dofadr[0]


def test_rollers_default_to_the_file_and_are_written_when_set(tmp_path):
    preset = load_lab_file(LAB)
    lab = preset.kind
    d = {q.key: q.default for q in preset.params}
    assert (d["table.friction"], d["table.roller_damping"], d["loop.physics_substeps"]) == (0.0, C_ROLLERS, 0)
    m = build_physical(lab.cfg, ParamSet(preset.params, {"table.friction": 750.0,
                                                         "table.roller_damping": 10.0})).compile()
    assert (m.dof_frictionloss[_table_dof(m)], m.dof_damping[_table_dof(m)]) == (750.0, 10.0)
    # a lab file's [table] value is written too, and is the parameter's default
    copy = tmp_path / "lab"
    copy.mkdir()
    (copy / "frame_on_table.xml").write_bytes((LAB.parent / "frame_on_table.xml").read_bytes())
    text = LAB.read_text().replace('[table]\n', '[table]\nfriction = 1200.0\n', 1)
    (copy / "lab.toml").write_text(text)
    other = load_lab_file(copy / "lab.toml")
    p = ParamSet(other.params)
    assert p["table.friction"] == 1200.0
    m = build_physical(other.kind.cfg, p).compile()
    assert (m.dof_frictionloss[_table_dof(m)], m.dof_damping[_table_dof(m)]) == (1200.0, C_ROLLERS)


def test_coulomb_friction_is_the_platforms_residual_force():
    """Newton on the platform: residual = F_c·sign(v) to 1e-6 relative while sliding (|v| > 3 cm/s).

    MuJoCo's dry friction is a constraint bounded by ±F_c, saturated while the
    platform slides (measured ≈ 1e-5 N of 1500 N); near a reversal (|v| small,
    the velocity changing sign within a step) it is not, hence the threshold.
    The same with no friction: the residual is 0 (1e-6 of the oil column's force).
    """
    f_c = 1500.0
    for friction in (f_c, 0.0):
        res = rehearse(str(LAB), duration=3.0, seed=1, compensator="none",
                       overrides={**QUIET, "table.friction": friction})
        assert res.report["status"] == "completed"
        rec = res.record
        v = rec["table.velocity"]
        shear = sum(M_FLOOR * rec[f"spec.floor{i + 1}.acc"] for i in range(3))
        resid = rec["table.force"] - M_ON_TABLE * rec["table.acc_true"] - C_ROLLERS * v - shear
        sliding = np.abs(v) > 0.03
        assert sliding.mean() > 0.3
        err = np.max(np.abs(resid[sliding] - friction * np.sign(v[sliding])))
        print(f"F_c = {friction} N: max |residual − F_c·sign(v)| = {err:.3g} N")
        assert err < 1e-6 * max(friction, np.max(np.abs(rec["table.force"])))


def test_plan_adds_the_dry_friction_to_the_tables_force():
    """A dry friction far above the inertia forces: the plan's peak force is F_c plus at most those."""
    preset = load_lab_file(LAB)
    lab = preset.kind
    ground = 2.0 * np.sin(2 * np.pi * 1.5 * np.arange(3001) * 1e-3)
    peaks = {}
    for f_c in (0.0, 1e5):
        p = ParamSet(preset.params, {"table.friction": f_c})
        demands, nonlinear = lab.plan_demands(p, ground, 1e-3)
        assert nonlinear is False
        (force,) = [d for d in demands(1.0) if d.name == "table.force"]
        peaks[f_c] = float(np.max(force.history))
    assert 0 < peaks[0.0] < 1e4
    assert abs(peaks[1e5] - 1e5) <= peaks[0.0] * (1 + 1e-9)


def test_physics_substeps_rule():
    preset = load_lab_file(LAB)
    lab = preset.kind
    assert lab.loop_steps(ParamSet(preset.params)) == (1e-3, pytest.approx(2e-4, rel=1e-12))
    p = ParamSet(preset.params, {"loop.physics_substeps": 4, "loop.rate_hz": 500.0})
    assert lab.loop_steps(p) == (2e-3, pytest.approx(5e-4, rel=1e-12))
    p = ParamSet(preset.params, {"loop.physics_substeps": 4, "loop.dt_physics_s": 1e-4})
    assert lab.loop_steps(p)[1] == 1e-4              # dt_physics_s wins
    # 5 substeps at 1 kHz is the file's 0.2 ms: the same run, bit for bit
    a = rehearse(str(LAB), duration=0.3, seed=2, overrides={**QUIET, "loop.physics_substeps": 5})
    b = rehearse(str(LAB), duration=0.3, seed=2, overrides=QUIET)
    assert np.array_equal(a.record["table.force"], b.record["table.force"])
    c = rehearse(str(LAB), duration=0.3, seed=2, overrides={**QUIET, "loop.physics_substeps": 2})
    assert c.report["timing"]["dt_physics_s"] == pytest.approx(5e-4, rel=1e-12)
    assert not np.array_equal(c.record["table.force"], b.record["table.force"])


def test_manual_tvc_takes_a_differential_pressure_feedback():
    """``table.tvc_dp_gain``: in the manual TVC's settings and report; 0 is the kind's own TVC."""
    from vlab.labs.shake_table.commissioning import table_control
    from vlab.loading.tvc_tuning import manual_settings
    preset = load_lab_file(LAB)
    lab = preset.kind
    manual = {"table.tvc_tuning": "manual"}
    p0 = ParamSet(preset.params, manual)
    spec = lab.actuator_specs(p0)[0]
    assert table_control(lab, p0)[0] == manual_settings(p0, spec)
    p = ParamSet(preset.params, {**manual, "table.tvc_dp_gain": 2e-5, "table.dp_highpass_hz": 0.8})
    s, entry = table_control(lab, p)
    assert (s.dp_gain, s.dp_highpass_hz) == (2e-5, 0.8)
    assert entry["gains"]["dp_gain_v_n"] == 2e-5
    a = rehearse(str(LAB), duration=0.5, seed=2, overrides={**QUIET, "table.control": "tvc", **manual})
    b = rehearse(str(LAB), duration=0.5, seed=2, overrides={**QUIET, "table.control": "tvc", **manual,
                                                             "table.tvc_dp_gain": 2e-5})
    assert b.report["table_control"]["gains"]["dp_gain_v_n"] == 2e-5
    assert a.report["table_control"]["gains"]["dp_gain_v_n"] == 0.0
    assert not np.array_equal(a.record["table.valve_v"], b.record["table.valve_v"])


@pytest.mark.parametrize("old,new,message", [
    ("[table]\n", "[table]\nfriction = -5.0\n", r"\[table\] friction: .*-5.0 N"),
    ("[parameters.loop]\n", "[parameters.loop]\nphysics_substeps = 2.5\n",
     r"\[parameters.loop\] physics_substeps: loop.physics_substeps=2.5: expected a whole number"),
])
def test_a_bad_rig_value_is_a_one_line_error(tmp_path, capsys, old, new, message):
    import re
    from vlab.cli import main
    (tmp_path / "frame_on_table.xml").write_bytes((LAB.parent / "frame_on_table.xml").read_bytes())
    (tmp_path / "lab.toml").write_text(LAB.read_text().replace(old, new, 1))
    assert main(["describe", str(tmp_path / "lab.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "lab.toml" in err and re.search(message, err), err
