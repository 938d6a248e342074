"""The device kernel protocol (vlab/devices/kernel.py) against Lehigh's frame kernel.

The displacement kind's devices step MuJoCo with the same sequence as the
Lehigh labs' compiled frame (:func:`vlab.devices.damper_frame.frame_substeps`:
damper forces into ``qfrc_applied``, ``mj_step``, strokes, ``damper_advance``).
Two floors on absolute slide joints, a damper from the ground to floor 1
(joint ``floor1``) and one between the floors (fixed tendon ``floor2 − floor1``,
coefficients ±1): released from a displaced, moving state with the dampers
passive-on, both kernels give the same joint and damper states over 400
control steps: identical in this build (difference 0.0), asserted to 1e-12
relative (the tendon's ``1·a + (−1)·b`` against Lehigh's ``a − b`` is exact in
IEEE arithmetic).
"""

from __future__ import annotations

import mujoco
import numpy as np

from vlab.devices.damper_frame import frame_substeps
from vlab.devices.kernel import devices_command, devices_measure, devices_substeps
from vlab.devices.mr_damper import CurrentDriver, MRDamper, SpencerParameters
from vlab.labs.displacement.devices import DeviceSpec, LabDevices
from vlab.specimen import Specimen

XML = """
<mujoco>
  <option timestep="0.000125" integrator="Euler"/>
  <worldbody>
    <body name="f1"><joint name="floor1" type="slide" axis="1 0 0" stiffness="2e7" damping="1e4"/>
      <geom type="box" size="0.1 0.1 0.1" mass="3000"/></body>
    <body name="f2" pos="0 0 1"><joint name="floor2" type="slide" axis="1 0 0" stiffness="1e7"/>
      <geom type="box" size="0.1 0.1 0.1" mass="3000"/></body>
  </worldbody>
  <tendon><fixed name="drift2"><joint joint="floor2" coef="1"/><joint joint="floor1" coef="-1"/></fixed></tendon>
</mujoco>
"""
DT = 1.0 / 1024


def _specimen() -> Specimen:
    sp = Specimen(mujoco.MjSpec.from_string(XML), DT, DT / 8, integrator="euler")
    sp.data.qpos[:] = [0.01, 0.02]
    sp.data.qvel[:] = [0.3, -0.2]
    return sp


def test_device_kernel_steps_the_frame_as_lehigh_frame_kernel():
    p, d = SpencerParameters(), CurrentDriver()
    # the kind's devices
    a = _specimen()
    specs = (DeviceSpec("d1", "floor1", False, "passive-on", 2.5, p, d, "[[device]] d1"),
             DeviceSpec("d2", "drift2", True, "passive-on", 2.5, p, d, "[[device]] d2"))
    dev = LabDevices(specs, a.model, ("floor1", "floor2"), np.eye(2), DT / 8)
    # Lehigh's frame kernel on its own copy
    b = _specimen()
    dampers = [MRDamper(p, d), MRDamper(p, d)]
    states = np.zeros((2, dampers[0].state.size))
    for j, dm in enumerate(dampers):
        dm.bind_state(states[j])
        dm.set_command(2.5)
    consts = np.ascontiguousarray([dm.const for dm in dampers])
    up, lo = np.array([0, 1], dtype=np.int64), np.array([-1, 0], dtype=np.int64)
    s, v, f, vb = (np.zeros(2) for _ in range(4))
    empty, herm, path = np.zeros(0, dtype=np.int64), np.zeros((8, 4)), np.zeros((4, 0))
    m_b, d_b = b.kernel[0], b.kernel[1]
    for n in range(400):
        assert devices_command(dev.kernel, n, (n + 1) * DT)
        assert devices_substeps(a.kernel, dev.kernel, a.data.qfrc_applied)
        frame_substeps(m_b, d_b, 8, DT / 8, b.data.qpos, b.data.qvel, b.data.qfrc_applied, up, lo,
                       states, consts, s, v, f, vb, empty, herm, herm, path)
    devices_measure(dev.kernel, a.data.qpos, a.data.qvel)
    np.testing.assert_allclose(a.data.qpos, b.data.qpos, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a.data.qvel, b.data.qvel, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(dev.kernel.states, states, rtol=1e-12, atol=1e-15)
    assert float(np.max(np.abs(dev.kernel.force))) > 1e4      # the dampers worked (N)
    assert np.all(dev.kernel.current > 2.4)                  # currents risen to 2.5 A
    assert abs(a.data.qvel[0]) < 0.3                           # and damped the motion
