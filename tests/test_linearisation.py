"""vlab.linearisation against closed forms: a chained two-storey shear building in MJCF."""

import mujoco
import numpy as np
import pytest

from vlab.errors import InputError
from vlab.linearisation import chain_transform, linearise

M1, M2, K1, K2, C1, C2 = 1200.0, 800.0, 2.0e6, 1.5e6, 900.0, 400.0

XML = f"""
<mujoco>
  <option timestep="0.0005"/>
  <worldbody>
    <body name="floor1">
      <joint name="storey1" type="slide" axis="1 0 0" stiffness="{K1}" damping="{C1}"/>
      <geom type="box" size=".2 .2 .02" mass="{M1}"/>
      <body name="floor2" pos="0 0 1">
        <joint name="storey2" type="slide" axis="1 0 0" stiffness="{K2}" damping="{C2}"/>
        <geom type="box" size=".2 .2 .02" mass="{M2}"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_chained_shear_building_matrices_equal_the_closed_form():
    model = mujoco.MjModel.from_xml_string(XML)
    m, c, k = linearise(model, ["storey1", "storey2"], chain_transform(2))
    # absolute floor displacements: the textbook shear-building matrices
    k_exact = np.array([[K1 + K2, -K2], [-K2, K2]])
    c_exact = np.array([[C1 + C2, -C2], [-C2, C2]])
    m_exact = np.diag([M1, M2])
    assert np.allclose(k, k_exact, rtol=1e-10, atol=1e-6 * K2)
    assert np.allclose(c, c_exact, rtol=1e-10, atol=1e-6 * C2)
    assert np.allclose(m, m_exact, rtol=1e-10, atol=1e-9 * M2)
    # first mode of the building: the closed form of the 2-DOF eigenproblem
    w2 = np.linalg.eigvals(np.linalg.solve(m, k))
    a, b, cc = M1 * M2, -(M1 * K2 + M2 * (K1 + K2)), K1 * K2
    exact = (-b - np.sqrt(b * b - 4 * a * cc)) / (2 * a)
    assert min(w2.real) == pytest.approx(exact, rel=1e-10)


def test_unknown_joint_is_a_clear_error():
    model = mujoco.MjModel.from_xml_string(XML)
    with pytest.raises(InputError, match="no joint 'storey3'"):
        linearise(model, ["storey3"])
