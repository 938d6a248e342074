"""vlab.drive: a table displacement drive file, checked against the motion, played in place of the reference."""

import json

import numpy as np
import pytest

from vlab import drive as drives
from vlab.errors import InputError
from vlab.loading.table import displacement_reference
from vlab.rehearsal import rehearse

DT = 1e-3


def test_write_then_read_round_trips(tmp_path):
    d = 0.01 * np.sin(np.linspace(0, 6, 101))
    path = drives.write_drive(tmp_path / "drive.csv", d, DT)
    assert path.read_text().splitlines()[0] == "time,drive"
    # 9 significant digits: 1e-9 relative is the file's resolution
    assert np.allclose(drives.read_drive(path, 101, DT), d, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("n, dt, why", [(100, DT, "samples"), (101, 2e-3, "every")])
def test_a_drive_off_the_motions_grid_is_refused_in_one_line(tmp_path, n, dt, why):
    path = drives.write_drive(tmp_path / "drive.csv", np.zeros(n), dt)
    with pytest.raises(InputError) as exc:
        drives.read_drive(path, 101, DT)
    msg = str(exc.value)
    assert "\n" not in msg and "101 every 1 ms" in msg and why in msg


def test_a_file_without_the_header_is_refused(tmp_path):
    path = tmp_path / "drive.csv"
    path.write_text("t,x\n0,0\n0.001,0\n")
    with pytest.raises(InputError, match="time,drive"):
        drives.read_drive(path, 2, DT)


def test_apply_drive_replaces_the_reference_in_place_with_its_derivative():
    class Loading:
        disp_ref, vel_ref = np.zeros(50), np.zeros(50)
    lo = Loading()
    ref_ids = id(lo.disp_ref), id(lo.vel_ref)
    d = 0.002 * np.arange(50) * DT
    drives.apply_drive(object(), lo, d, DT, "lab")
    assert (id(lo.disp_ref), id(lo.vel_ref)) == ref_ids        # the compiled blocks hold these
    assert np.allclose(lo.disp_ref, d) and np.allclose(lo.vel_ref, 0.002)


def test_a_lab_without_a_table_reference_is_refused():
    with pytest.raises(InputError, match="no table displacement reference"):
        drives.apply_drive(object(), object(), np.zeros(3), DT, "lab")


def test_jhu_the_reference_as_a_drive_changes_nothing_and_half_of_it_halves_the_table(tmp_path):
    """Played drive = the lab's own reference: the same run to round-off (the PID's velocity
    feed-forward is the same central difference; TVC's reference generator differentiates
    the command stream, whatever it is); half of it: the table's stroke halves
    (within 3 %: the servo is linear but the valve's square-root law is not quite)."""
    base = rehearse("jhu-4story", duration=2.0)
    dt = base.report["timing"]["dt_control_s"]
    ground = np.r_[0.0, base.record["ground_acc"]]
    ref = displacement_reference(ground, dt, base.params["table.highpass_hz"])[0]
    path = drives.write_drive(tmp_path / "drive.csv", ref, dt)
    same = rehearse("jhu-4story", duration=2.0, drive=str(path))
    # TVC (the default) differentiates the command twice: the file's 9 digits reach the
    # table's true stroke at 1e-9 m, and now and then one LVDT quantum (3 µm) flips
    assert np.allclose(same.record["table.stroke"], base.record["table.stroke"], atol=1e-8)
    pid = {"table.control": "pid"}
    base_pid = rehearse("jhu-4story", duration=2.0, overrides=pid)
    same_pid = rehearse("jhu-4story", duration=2.0, drive=str(path), overrides=pid)
    assert np.allclose(same_pid.record["table.disp_measured"],
                       base_pid.record["table.disp_measured"], atol=1e-8)
    assert same.report["drive"]["path"] == str(path) and len(same.report["drive"]["sha256"]) == 64
    json.dumps(same.report)
    half = rehearse("jhu-4story", duration=2.0, drive=0.5 * ref)
    ratio = np.max(np.abs(half.record["table.stroke"])) / np.max(np.abs(base.record["table.stroke"]))
    assert ratio == pytest.approx(0.5, rel=0.03)
    assert "path" not in half.report["drive"]


def test_drive_with_ideal_is_refused():
    with pytest.raises(InputError, match="--ideal"):
        rehearse("jhu-4story", duration=0.5, ideal=True, drive=np.zeros(501))


def test_cli_refuses_a_drive_of_another_duration_in_one_line(tmp_path):
    import subprocess
    import sys
    path = drives.write_drive(tmp_path / "drive.csv", np.zeros(1001), DT)
    p = subprocess.run([sys.executable, "-m", "vlab", "rehearse", "jhu-4story", "--duration", "2",
                        "--drive", str(path)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "2001 every 1 ms" in lines[0] and "Traceback" not in p.stderr


# ---------------------------------------------------------------- tables under a computed support
@pytest.mark.parametrize("lab", ["berkeley-insulator", "ub-3story"])
def test_a_computed_support_the_ground_part_as_a_drive_changes_nothing(lab):
    """The drive replaces the ground part of the table's command (the computed part is added
    online): the lab's own ground part played as a drive gives the same run to round-off."""
    from vlab.iterate import reference_drive
    d0, dt = reference_drive(lab, duration=2.0)
    base = rehearse(lab, duration=2.0)
    same = rehearse(lab, duration=2.0, drive=d0)
    assert len(d0) == base.record.n + 1 and dt == base.report["timing"]["dt_control_s"]
    assert np.allclose(same.record["table.command"], base.record["table.command"], atol=1e-12)
    assert np.allclose(same.record["table.acc_true"], base.record["table.acc_true"], atol=1e-9)
    assert same.report["drive"]["peak_m"] == pytest.approx(float(np.max(np.abs(d0))))


def test_berkeley_a_drive_moves_the_ground_part_of_the_table_target_in_the_compiled_loop():
    """berkeley-insulator: table target = drive + the computed support's displacement. A slow
    1 mm bump (half a sine over 2 s: the insulator's inertial force on the support, and so the
    support's reaction, is quasi-static, 5e-5 of it measured) added to the drive moves the
    table target by the bump (within 0.5 %), with the compiled blocks running."""
    from vlab.iterate import reference_drive
    base = rehearse("berkeley-insulator", duration=2.0)
    n = base.record.n + 1
    d0, _ = reference_drive("berkeley-insulator", duration=2.0)
    assert len(d0) == n
    bump = 1e-3 * np.sin(np.linspace(0, np.pi, n))
    moved = rehearse("berkeley-insulator", duration=2.0, drive=d0 + bump)
    assert moved.report["timing"]["compiled_steps"] == n - 1
    dx = moved.record["table.disp_target"] - base.record["table.disp_target"]
    assert float(np.dot(dx, bump[1:]) / np.dot(bump[1:], bump[1:])) == pytest.approx(1.0, rel=5e-3)


def _ub_ground_weight(overrides):
    from vlab.labs import get_preset
    from vlab.params import ParamSet
    preset = get_preset("ub-3story")
    part, _, _ = preset.kind.assemble(ParamSet(preset.params, overrides), np.zeros(101), None,
                                      True, np.random.default_rng(0))
    return drives.ground_weight(part)


def test_ub_a_drive_is_the_ground_part_of_the_tables_reference():
    """ub-3story: x_ref = w·drive + the computed state, w = alpha_l + alpha_p·m_carried/m_p;
    the drive goes into the partition's own ground-displacement array (the one its compiled
    kernel reads). At rest (the first step of a motion that starts at rest) the state is 0, so
    the table is asked for w·drive."""
    from vlab.labs import get_preset
    from vlab.params import ParamSet
    preset = get_preset("ub-3story")
    part, _, _ = preset.kind.assemble(ParamSet(preset.params, {"partition.alpha_p": 0.3}),
                                      np.zeros(101),
                                      None, True, np.random.default_rng(0))
    w = drives.ground_weight(part)
    assert 0.3 < w < 1.0 and w == part.table_ground_weight
    ref = part.ground_disp
    d = 1e-3 * np.arange(101)
    drives.apply_drive(part, object(), d, DT, "ub-3story")
    assert part.ground_disp is ref and any(a is ref for a in part.kernel)
    targets = np.zeros(2)
    part.propose(0, targets)
    assert part.table_disp == pytest.approx(w * d[1], rel=1e-12)


def test_ub_without_a_ground_part_a_drive_is_refused():
    over = {"partition.alpha_l": 0.0, "partition.alpha_p": 0.0}
    assert _ub_ground_weight(over) == 0.0
    with pytest.raises(InputError, match="no ground part"):
        rehearse("ub-3story", duration=0.5, overrides=over, drive=np.zeros(501))


@pytest.mark.parametrize("lab", ["berkeley-insulator", "ub-3story"])
def test_a_computed_support_drive_off_the_motions_grid_is_refused(tmp_path, lab):
    path = drives.write_drive(tmp_path / "drive.csv", np.zeros(1001), DT)
    with pytest.raises(InputError) as exc:
        rehearse(lab, duration=2.0, drive=str(path))
    msg = str(exc.value)
    assert "\n" not in msg and "1001 samples" in msg and "2001 every 1 ms" in msg
    path = drives.write_drive(tmp_path / "drive.csv", np.zeros(2001), 2 * DT)
    with pytest.raises(InputError, match="every 2 ms"):
        rehearse(lab, duration=2.0, drive=str(path))


def test_cli_refuses_a_ub_drive_of_another_duration_in_one_line(tmp_path):
    import subprocess
    import sys
    path = drives.write_drive(tmp_path / "drive.csv", np.zeros(1001), DT)
    p = subprocess.run([sys.executable, "-m", "vlab", "rehearse", "ub-3story", "--duration", "2",
                        "--drive", str(path)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "2001 every 1 ms" in lines[0] and "Traceback" not in p.stderr
