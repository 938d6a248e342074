"""The displacement kind's path rule (vlab/labs/displacement/path.py) against Lehigh's ideal specimen.

Lehigh's former ideal loading system (seed 002; its DamperSpecimen, vlab.labs.lehigh.specimen, remains)
drove the DBF's three floors along a cubic Hermite path inside the physics
substeps while the bracing DOF behind the MR damper responds dynamically, and
reads the forces holding the floors as ``−(qfrc_passive + qfrc_applied)``. The
kind's path kernels, with the damper as a kind device (``[[device]]`` on joint
``brace1``), step the same specimen file (lehigh-3story's asset, ideal build)
along the same path: equal to Lehigh's DamperSpecimen over 600 control steps
(measured difference 0.0 in this build; asserted 1e-12 relative), and the
holding forces too. Independent of Lehigh: with the dampers passive-off and the
floors held at rest, the bracing DOF is a free linear oscillator on its spring,
whose release from a displacement matches the closed form (brace mass 300 kg,
bracing stiffness, the file's damping on that DOF) within ω·h of its amplitude
(MuJoCo's semi-implicit Euler: a phase error of about ω·h/2 = 0.0245 rad at
h = Δt/8; measured 2.46 % of the 1-mm release over 20 ms).
"""

from __future__ import annotations

import mujoco
import numpy as np

from vlab.devices.kernel import devices_command
from vlab.devices.mr_damper import CurrentDriver, SpencerParameters
from vlab.labs.displacement.devices import DeviceSpec, LabDevices
from vlab.labs.displacement.path import path_holding_forces, path_set, path_substeps, set_path
from vlab.labs.lehigh.lab import LEHIGH_3STORY
from vlab.labs.lehigh.specimen import _make_specimen
from vlab.params import ParamSet
from vlab.specimen import Specimen

FLOORS = ("floor1", "floor2", "floor3")


def _kind_side(p, law: str, volts: float):
    lab = LEHIGH_3STORY
    dt, dtp = lab.loop_steps(p)
    sp = Specimen(lab.build_physical(p, ideal=True), dt, dtp, integrator="euler")
    joints = [sp.model.joint(j).name for j in range(sp.model.njnt)]
    lehigh_damper = lab.damper(p)
    spec = DeviceSpec("damper1", "brace1", False, law, volts, SpencerParameters(),
                      lehigh_damper.driver if hasattr(lehigh_damper, "driver") else CurrentDriver(),
                      "[[device]] damper1")
    dev = LabDevices((spec,), sp.model, joints, np.eye(len(joints)), dtp)
    path = path_set(sp.model, sp.data, FLOORS, sp.nsub, dtp)
    return sp, dev, path


def test_path_rule_steps_lehigh_ideal_specimen_bitwise():
    p = ParamSet(LEHIGH_3STORY.PARAMS)
    dt, _ = LEHIGH_3STORY.loop_steps(p)
    a, dev, path = _kind_side(p, "passive-on", 2.5)
    b = _make_specimen(LEHIGH_3STORY, p, ideal=True)
    for dmp in b.dampers:
        dmp.set_command(2.5)
    amp = np.array([0.002, 0.004, 0.006])
    w = 2 * np.pi * 3.0
    x0, v0 = np.zeros(3), np.zeros(3)
    held = np.zeros((600, 3))
    worst = 0.0
    for n in range(600):
        t = (n + 1) * dt
        x1, v1 = amp * np.sin(w * t), amp * w * np.cos(w * t)
        assert devices_command(dev.kernel, n, t)
        set_path(path, x0, v0, x1, v1)
        assert path_substeps(a.kernel, dev.kernel, path, a.data.qfrc_applied)
        path_holding_forces(a.kernel, dev.kernel, path, a.data.qfrc_applied)
        b.set_path(x0, v0, x1, v1)
        b.advance()
        b.sense()
        f_b = np.array([-(b.data.qfrc_passive[k] + b.data.qfrc_applied[k]) for k in b.floor_dofs])
        np.testing.assert_allclose(path.holding, f_b, rtol=1e-12, atol=1e-9)
        worst = max(worst, float(np.max(np.abs(path.holding - f_b))))
        held[n] = path.holding
        x0, v0 = x1, v1
    np.testing.assert_allclose(a.data.qpos, b.data.qpos, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a.data.qvel, b.data.qvel, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dev.kernel.states[0], b._states[0], rtol=1e-12, atol=1e-15)
    assert np.max(np.abs(held)) > 1e5                         # the frame was loaded (N)
    assert abs(dev.kernel.force[0]) > 1e3                      # and the damper worked (N)
    brace = mujoco.mj_name2id(a.model, mujoco.mjtObj.mjOBJ_JOINT, "brace1")
    assert abs(a.data.qpos[a.model.jnt_qposadr[brace]]) > 1e-4  # the bracing DOF moved freely


def test_undriven_joint_is_a_free_oscillator_under_held_floors():
    p = ParamSet(LEHIGH_3STORY.PARAMS)
    dt, _ = LEHIGH_3STORY.loop_steps(p)
    a, dev, path = _kind_side(p, "passive-off", 0.0)
    # the bracing alone: the device given no terms (its Spencer force at 0 V is not zero)
    m = a.model
    brace = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "brace1")
    qa, da = int(m.jnt_qposadr[brace]), int(m.jnt_dofadr[brace])
    lin = LEHIGH_3STORY.specimen_matrices(p)
    mb, cb, kb = lin[0][3, 3], lin[1][3, 3], lin[2][3, 3]
    a.data.qpos[qa] = 1e-3
    zero = np.zeros(3)
    dev_off = dev.kernel._replace(ptr=np.zeros(2, dtype=np.int64))   # no device terms
    xs = []
    for n in range(20):
        set_path(path, zero, zero, zero, zero)
        assert path_substeps(a.kernel, dev_off, path, a.data.qfrc_applied)
        xs.append(a.data.qpos[qa])
    t = np.arange(1, 21) * dt
    wn = np.sqrt(kb / mb)
    z = cb / (2 * np.sqrt(kb * mb))
    wd = wn * np.sqrt(1 - z * z)
    exact = 1e-3 * np.exp(-z * wn * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t))
    # MuJoCo's semi-implicit Euler starts its velocity half a substep late: a phase error of
    # about ω·h/2 (h = Δt/8), measured 2.46e-5 m of the 1e-3 m release (ω·h/2 = 0.0245)
    h = dt / a.nsub
    err = np.max(np.abs(np.array(xs) - exact))
    assert err < wn * h * 1e-3, err
    assert abs(xs[-1]) < 1e-3 and min(xs) < -5e-4          # it oscillated, decaying
