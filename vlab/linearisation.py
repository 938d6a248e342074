"""The linear model of a MuJoCo specimen at rest: its M, C and K on chosen joints.

The reference simulation of a lab is assembled from the same specimen file as
its physical half (PRODUCT.md, "Labs as data"): an edited joint stiffness, a
tendon's damping or a body's mass changes both. :func:`linearise` reads them
from the compiled model:

* ``M`` — the joint-space inertia (``mj_fullM``) at the reference configuration;
* ``K`` and ``C`` — minus the derivatives of the passive forces
  (``qfrc_passive``: joint and tendon springs and dampers) with respect to the
  joint positions and velocities, by central differences. On slide joints and
  fixed tendons the springs and dampers are linear, so the differences are
  exact to rounding (tests: a chained shear building against its closed-form
  matrices); elsewhere they are the tangent to O(step²).

The joints may be chained (each joint's position relative to its parent
body, as in a shear building whose storeys stand on each other); ``transform``
maps those joint coordinates ``q`` to the structure's DOFs ``x = T q`` (for a
chain, ``T`` is lower triangular of ones), and the matrices are returned in
``x``: ``T⁻ᵀ M T⁻¹`` and likewise.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from vlab.errors import InputError

__all__ = ["linearise", "chain_transform", "actuator_moments", "hydraulic_rig_matrix",
           "valve_operating_gains", "valve_operating_point"]


def chain_transform(n: int) -> np.ndarray:
    """``T`` of a chain of ``n`` joints: absolute DOF ``i`` is the sum of joints ``0 … i``.

    Parameters
    ----------
    n : int
        Joints in the chain, from the ground up.
    """
    return np.tril(np.ones((n, n)))


def linearise(model: mujoco.MjModel, joints, transform: np.ndarray | None = None,
              step: float = 1e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, damping and stiffness of the specimen on ``joints``, at rest.

    Parameters
    ----------
    model : mujoco.MjModel
        The compiled specimen (other joints are held at their reference positions).
    joints : sequence of str
        Names of one-DOF joints (slide or hinge).
    transform : ndarray, shape (n, n), optional
        ``x = T q`` from the joint coordinates to the DOFs wanted (default: identity).
    step : float
        Central-difference step, in the joints' units (m or rad; m/s or rad/s).

    Returns
    -------
    M, C, K : ndarray, shape (n, n)
        kg, N·s/m and N/m for slide joints (in the DOFs of ``transform``).

    Raises
    ------
    InputError
        For a joint the model does not have, or one that is not a slide or hinge joint.
    """
    dofs = []
    for name in joints:
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise InputError(f"the specimen has no joint {name!r}")
        if int(model.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)):
            raise InputError(f"joint {name!r} is not a slide or hinge joint (one DOF)")
        dofs.append((int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])))
    data = mujoco.MjData(model)
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    dof_index = [d for _, d in dofs]
    mass = full[np.ix_(dof_index, dof_index)]

    def passive() -> np.ndarray:
        mujoco.mj_forward(model, data)
        return data.qfrc_passive[dof_index].copy()

    n = len(dofs)
    stiffness, damping = np.zeros((n, n)), np.zeros((n, n))
    for col, (qadr, dadr) in enumerate(dofs):
        for arr, index, out in ((data.qpos, qadr, stiffness), (data.qvel, dadr, damping)):
            ref = arr[index]
            arr[index] = ref + step
            plus = passive()
            arr[index] = ref - step
            minus = passive()
            arr[index] = ref
            out[:, col] = -(plus - minus) / (2.0 * step)
    if transform is not None:
        t_inv = np.linalg.inv(np.asarray(transform, float))
        mass, damping, stiffness = (t_inv.T @ a @ t_inv for a in (mass, damping, stiffness))
    return tuple(0.5 * (a + a.T) for a in (mass, damping, stiffness))


def actuator_moments(model: mujoco.MjModel) -> np.ndarray:
    """``L`` (nu × nv): each actuator's length per unit joint position, at rest (central differences).

    Parameters
    ----------
    model : mujoco.MjModel
        A model whose actuators have linear transmissions (joints or tendons).
    """
    data = mujoco.MjData(model)
    data.qpos[:] = 0.0
    L = np.zeros((model.nu, model.nv))
    h = 1e-6
    for j in range(model.nv):
        data.qpos[j] = h
        mujoco.mj_forward(model, data)
        plus = data.actuator_length.copy()
        data.qpos[j] = -h
        mujoco.mj_forward(model, data)
        L[:, j] = (plus - data.actuator_length) / (2 * h)
        data.qpos[j] = 0.0
    return L


def hydraulic_rig_matrix(sk: complex, hold: complex, M, C, K, L, kh, specs,
                         valve_gains=None) -> np.ndarray:
    """The plant rows of a servo-hydraulic rig's linear equations at ``s = sk``.

    Unknowns, in order: the joint positions ``q`` (nv), the oil-column forces
    ``F``, the piston positions ``s_p``, the spools ``x_v`` and the valve
    commands ``u`` (nu each). Rows: the specimen ``(M s² + C s + K) q = Lᵀ F``;
    each oil column ``F = k_h (s_p − L q)``; each piston ``s s_p = k_q q_a x_v −
    (c_l + K_c/A²) F`` (rated flow per piston area times the spool, leakage, and
    the valve's pressure–flow coefficient ``K_c = −∂Q/∂P_L`` with its flow-gain
    factor ``k_q``: the orifice's ``sqrt(1 − sgn(x_v) P_L/P_s)`` linearised about
    the operating point, :func:`valve_operating_gains`; at zero load and a
    closed spool ``K_c = 0``, ``k_q = 1``, the default); each spool ``x_v =
    hold·u / ((τ_v s + 1) u_max)`` (a zero-order hold, the spool lag). The
    ``nu`` rows of ``u`` are left zero for the caller's controllers.

    Parameters
    ----------
    sk : complex
        The Laplace variable, 1/s.
    hold : complex
        The zero-order hold at ``sk``, ``(1 − z⁻¹)/(s Δt)``.
    M, C, K : ndarray (nv × nv)
        The linearised specimen (:func:`linearise`).
    L : ndarray (nu × nv)
        The actuators' transmissions (:func:`actuator_moments`).
    kh : array_like (nu)
        The oil columns' stiffnesses, N/m.
    specs : sequence of HydraulicActuatorSpec
        The actuators, in the order of ``L``'s rows.
    valve_gains : tuple of array_like (nu), optional
        ``(k_q, K_c)``: flow-gain factor (1) and pressure–flow coefficient, m³/(s·Pa),
        per actuator (default: the zero-load linearisation, ``(1, 0)``).
    """
    nv, nu = M.shape[0], len(specs)
    area = np.array([sp.piston_area_m2 for sp in specs])
    qa = np.array([sp.rated_flow_m3_s for sp in specs]) / area
    cl = np.array([sp.leakage_m3_s_pa for sp in specs]) / area ** 2
    if valve_gains is not None:
        qa = qa * np.asarray(valve_gains[0], float)
        cl = cl + np.asarray(valve_gains[1], float) / area ** 2
    iq, iF, isp, ixv, iu = 0, nv, nv + nu, nv + 2 * nu, nv + 3 * nu
    A = np.zeros((nv + 4 * nu, nv + 4 * nu), complex)
    A[iq:iq + nv, iq:iq + nv] = (M * sk + C) * sk + K
    A[iq:iq + nv, iF:iF + nu] = -L.T
    for a, sp in enumerate(specs):
        A[iF + a, iF + a] = 1.0
        A[iF + a, isp + a] = -kh[a]
        A[iF + a, iq:iq + nv] = kh[a] * L[a]
        A[isp + a, isp + a] = sk
        A[isp + a, ixv + a] = -qa[a]
        A[isp + a, iF + a] = cl[a]
        A[ixv + a, ixv + a] = 1.0
        A[ixv + a, iu + a] = -hold / ((sp.valve_time_constant_s * sk + 1.0) * sp.voltage_limit_v)
    return A


def valve_operating_gains(specs, spool_rms, load_rms,
                          spool_load_cov) -> tuple[np.ndarray, np.ndarray]:
    """``(k_q, K_c)`` of each valve's orifice about a zero-mean Gaussian operating point.

    The valve's flow ``Q = Q_max x_v sqrt(1 − sgn(x_v) P_L/P_s)``
    (:mod:`vlab.loading.hydraulics`) has, at a closed spool and zero load, no
    pressure–flow term; driven by noise it has one. For zero-mean jointly
    Gaussian ``x_v`` and ``P_L`` the least-squares linear model ``Q ≈ k_q Q_max
    x_v − K_c P_L`` (statistical linearisation, Booton) has the expected
    partial derivatives as its gains (Stein's lemma); to second order in
    ``P_L/P_s``::

        K_c = Q_max/(2 P_s) · (E|x_v| + E[x_v P_L]/(2 P_s)),   E|x_v| = σ_x sqrt(2/π)
        k_q = 1 − E[sgn(x_v) P_L]/(2 P_s) − σ_p²/(8 P_s²)
        E[sgn(x_v) P_L] = sqrt(2/π) E[x_v P_L]/σ_x

    Parameters
    ----------
    specs : sequence of HydraulicActuatorSpec
    spool_rms : array_like
        ``σ_x``, RMS of each spool, fraction of full opening.
    load_rms : array_like
        ``σ_p``, RMS of each load pressure, Pa.
    spool_load_cov : array_like
        ``E[x_v P_L]``, Pa.

    Returns
    -------
    k_q, K_c : ndarray
        Flow-gain factor and pressure–flow coefficient, m³/(s·Pa).
    """
    sx = np.asarray(spool_rms, float)
    sp = np.asarray(load_rms, float)
    cov = np.asarray(spool_load_cov, float)
    ps = np.array([s.supply_pressure_pa for s in specs])
    qmax = np.array([s.rated_flow_m3_s for s in specs])
    c = math.sqrt(2.0 / math.pi)
    kc = qmax / (2.0 * ps) * (c * sx + cov / (2.0 * ps))
    with np.errstate(invalid="ignore", divide="ignore"):
        kq = 1.0 - np.where(sx > 0, c * cov / (2.0 * sx * ps), 0.0) - sp ** 2 / (8.0 * ps ** 2)
    return kq, kc


def valve_operating_point(solve, specs, rms, band_hz, nv: int, points: int = 3000,
                          iterations: int = 30) -> dict:
    """The valves' ``(k_q, K_c)`` at the statistics a noise excitation itself gives them.

    Independent flat-spectrum noises (one-sided density ``rms²/(f_hi − f_lo)``
    over ``band_hz``) on the rig's inputs; each spool's variance, its load
    pressure's and their covariance are the integrals of the linear responses
    over the band; the gains follow from them (:func:`valve_operating_gains`)
    and the two are iterated to a fixed point (statistical linearisation).

    Parameters
    ----------
    solve : callable
        ``solve(freq_hz, valve_gains) -> (nf, n, n_inputs)``: every unknown of
        :func:`hydraulic_rig_matrix`'s system per input.
    specs : sequence of HydraulicActuatorSpec
        The actuators, in the system's order.
    rms : array_like (n_inputs)
        Each input's RMS, in its unit.
    band_hz : (f_lo, f_hi)
        The noises' flat band, Hz.
    nv : int
        Joints in the system (the oil forces' rows start at ``nv``).
    points : int
        Midpoints over the band for the integrals.
    iterations : int
        At most.

    Returns
    -------
    dict
        ``valve_gains`` ``(k_q, K_c)``, ``spool_rms``, ``load_pressure_rms_pa``.
    """
    nu = len(specs)
    f_lo, f_hi = band_hz
    df = (f_hi - f_lo) / points
    grid = f_lo + (np.arange(points) + 0.5) * df
    dens = np.asarray(rms, float) ** 2 / (f_hi - f_lo) * df       # per input, per grid step
    area = np.array([sp.piston_area_m2 for sp in specs])
    gains = (np.ones(nu), np.zeros(nu))
    for _ in range(iterations):
        w = solve(grid, gains)
        hx = w[:, nv + 2 * nu:nv + 3 * nu, :]                     # spools (nf, nu, inputs)
        hp = w[:, nv:nv + nu, :] / area[None, :, None]            # load pressures
        sx = np.sqrt(np.einsum("fai,i->a", np.abs(hx) ** 2, dens))
        sp = np.sqrt(np.einsum("fai,i->a", np.abs(hp) ** 2, dens))
        cov = np.einsum("fai,i->a", np.real(hx * np.conj(hp)), dens)
        new = valve_operating_gains(specs, sx, sp, cov)
        done = (np.allclose(new[1], gains[1], rtol=1e-4, atol=0)
                and np.allclose(new[0], gains[0], rtol=1e-6, atol=0))
        gains = new
        if done:
            break
    return {"valve_gains": gains, "spool_rms": sx, "load_pressure_rms_pa": sp}
