"""vlab.linearisation against closed forms: a chained two-storey shear building in MJCF."""

import mujoco
import numpy as np
import pytest

from vlab.errors import InputError
from vlab.linearisation import chain_transform, linearise, valve_operating_gains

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


def test_valve_operating_gains_are_the_least_squares_fit_of_the_orifice_flow():
    """valve_operating_gains against an independent truth: the least-squares linear fit
    Q ≈ k_q Q_max x_v − K_c P_L of the orifice flow Q_max x_v sqrt(1 − sgn(x_v) P_L/P_s) over
    2·10⁶ jointly Gaussian samples (spool RMS 0.2, load pressure 3 % of P_s RMS, correlation
    0.4 — the statistics the rig's identifications see). Within 0.2 % on K_c and 2·10⁻⁵ on k_q
    (the sampling error is ~0.1 %; the closed form's neglected terms are of order
    (σ_p/P_s)² against K_c's, (σ_p/P_s)³ against k_q's; without its E[x_v P_L] terms K_c was
    0.8 % off, k_q 1.1·10⁻⁴)."""
    from vlab.loading.hydraulics import HydraulicActuatorSpec
    spec = HydraulicActuatorSpec(piston_area_m2=1.2e-3, oil_volume_m3=1e-3, bulk_modulus_pa=1.4e9,
                                 supply_pressure_pa=21e6, rated_flow_m3_s=1.2e-3,
                                 valve_time_constant_s=0.002, leakage_m3_s_pa=1e-12, stroke_m=0.15)
    sx, sp, rho = 0.2, 0.03 * spec.supply_pressure_pa, 0.4
    rng = np.random.default_rng(5)
    a, b = rng.standard_normal((2, 2_000_000))
    x, pl = sx * a, sp * (rho * a + np.sqrt(1 - rho ** 2) * b)
    q = spec.rated_flow_m3_s * x * np.sqrt(1 - np.sign(x) * pl / spec.supply_pressure_pa)
    ps, qmax = spec.supply_pressure_pa, spec.rated_flow_m3_s
    coef = np.linalg.lstsq(np.column_stack([x, -pl / ps]), q / qmax, rcond=None)[0]
    kq, kc = valve_operating_gains([spec], [sx], [sp], [rho * sx * sp])
    print(f"k_q {kq[0]:.6f} (fit {coef[0]:.6f}), K_c {kc[0]:.4e} (fit {coef[1] * qmax / ps:.4e})")
    assert kc[0] == pytest.approx(coef[1] * qmax / ps, rel=0.002)
    assert kq[0] == pytest.approx(coef[0], abs=2e-5)
    assert kc[0] > 4 * spec.leakage_m3_s_pa           # not small against the leakage it adds to
    assert [float(g[0]) for g in valve_operating_gains([spec], [0.0], [0.0], [0.0])] == [1.0, 0.0]


def test_mujoco_semi_implicit_velocity_is_the_last_steps_mean():
    """What the rig linearisations assume of a velocity transducer on MuJoCo's Euler and
    implicitfast integrators: x_{n+1} = x_n + h v_{n+1}, i.e. the velocity read is the mean
    over the last physics step, (1 − e^{−sh})/(sh) of the true one (half a step late)."""
    for integrator in ("Euler", "implicitfast"):
        model = mujoco.MjModel.from_xml_string(XML.replace(
            '<option timestep="0.0005"/>',
            f'<option timestep="0.0005" integrator="{integrator}"/>'))
        data = mujoco.MjData(model)
        data.qpos[:] = [1e-3, -2e-3]
        for _ in range(50):
            before = data.qpos.copy()
            mujoco.mj_step(model, data)
            np.testing.assert_allclose((data.qpos - before) / model.opt.timestep, data.qvel,
                                       rtol=1e-9, atol=1e-12)
