"""A frame with MR dampers between its DOFs, stepped substep by substep in one compiled call.

Each physics substep (``h = Δt/nsub``): the damper forces of the present
strokes, stroke velocities and damper states are applied as generalised forces
(``qfrc_applied``: minus the force on the damper's upper DOF, plus on the DOF
below it, none for the strong floor), MuJoCo takes one step (``mj_step``), the
prescribed DOFs (if any: an ideal loading system) are put on their cubic
Hermite path between the control step's end states, and every damper advances
its internal states with the stroke velocity at both ends of the substep
(:func:`vlab.devices.mr_damper.damper_advance`).

:func:`frame_substeps` runs all ``nsub`` substeps of a control step without
returning to the interpreter (:mod:`vlab.jit`); run interpreted it is the
plain-Python reference the tests compare with. Arrays are MuJoCo's own
(``qpos``, ``qvel``, ``qfrc_applied`` views) and the dampers' state matrix
(one row per damper, :meth:`MRDamper.bind_state`).
"""

from __future__ import annotations

import numpy as np

from vlab.devices.mr_damper import damper_advance, damper_force
from vlab.jit import matvec as _matvec
from vlab.jit import mj_step, njit

__all__ = ["frame_kinematics", "frame_forces", "frame_substeps", "linear_frame_substeps"]


@njit
def frame_kinematics(qpos: np.ndarray, qvel: np.ndarray, up: np.ndarray, lo: np.ndarray,
                     stroke: np.ndarray, velocity: np.ndarray) -> None:
    """Damper strokes (m) and stroke velocities (m/s) from the joint state.

    Parameters
    ----------
    qpos, qvel : ndarray
        MuJoCo's joint positions and velocities.
    up, lo : ndarray of int
        Per damper, the DOF of its upper end and of its lower end (−1: the strong floor).
    stroke, velocity : ndarray
        Filled, one value per damper.
    """
    for j in range(up.size):
        if lo[j] >= 0:
            stroke[j] = qpos[up[j]] - qpos[lo[j]]
            velocity[j] = qvel[up[j]] - qvel[lo[j]]
        else:
            stroke[j] = qpos[up[j]]
            velocity[j] = qvel[up[j]]


@njit
def frame_forces(qpos: np.ndarray, qvel: np.ndarray, qfrc: np.ndarray, up: np.ndarray,
                 lo: np.ndarray, states: np.ndarray, consts: np.ndarray, stroke: np.ndarray,
                 velocity: np.ndarray, force: np.ndarray) -> None:
    """Damper forces of the present state into ``qfrc`` (zeroed first), and into ``force`` (N).

    Parameters
    ----------
    qpos, qvel, qfrc : ndarray
        MuJoCo's joint positions, velocities and applied generalised forces.
    up, lo : ndarray of int
        Damper ends, as in :func:`frame_kinematics`.
    states, consts : ndarray, shape (n_dampers, ·)
        The dampers' states and constants (:class:`~vlab.devices.mr_damper.MRDamper`).
    stroke, velocity, force : ndarray
        Filled, one value per damper.
    """
    frame_kinematics(qpos, qvel, up, lo, stroke, velocity)
    qfrc[:] = 0.0
    for j in range(up.size):
        f = damper_force(states[j], consts[j], stroke[j], velocity[j])
        force[j] = f
        qfrc[up[j]] -= f
        if lo[j] >= 0:
            qfrc[lo[j]] += f


@njit
def frame_substeps(m, d, nsub: int, h: float, qpos: np.ndarray, qvel: np.ndarray,
                   qfrc: np.ndarray, up: np.ndarray, lo: np.ndarray, states: np.ndarray,
                   consts: np.ndarray, stroke: np.ndarray, velocity: np.ndarray,
                   force: np.ndarray, velocity_before: np.ndarray, prescribed: np.ndarray,
                   hermite_pos: np.ndarray, hermite_vel: np.ndarray, path: np.ndarray) -> None:
    """One control step of ``nsub`` substeps: damper forces, ``mj_step``, path, damper states.

    Parameters
    ----------
    m, d
        The model and data, as :func:`vlab.jit.address` gives them.
    nsub : int
        Substeps per control step.
    h : float
        Substep, s.
    qpos, qvel, qfrc, up, lo, states, consts, stroke, velocity, force
        As in :func:`frame_forces`.
    velocity_before : ndarray
        Scratch, one value per damper.
    prescribed : ndarray of int
        DOFs on a prescribed path (empty: none).
    hermite_pos, hermite_vel : ndarray, shape (nsub, 4)
        Cubic Hermite weights of position and velocity at the end of each substep.
    path : ndarray, shape (4, len(prescribed))
        Start position, start velocity, end position, end velocity of each prescribed DOF.
    """
    dtc = h * nsub
    for k in range(nsub):
        frame_forces(qpos, qvel, qfrc, up, lo, states, consts, stroke, velocity, force)
        velocity_before[:] = velocity
        mj_step(m, d)
        for i in range(prescribed.size):
            x0, v0, x1, v1 = path[0, i], path[1, i], path[2, i], path[3, i]
            cp, cv = hermite_pos[k], hermite_vel[k]
            dof = prescribed[i]
            qpos[dof] = cp[0] * x0 + cp[1] * dtc * v0 + cp[2] * x1 + cp[3] * dtc * v1
            qvel[dof] = (cv[0] * x0 + cv[1] * dtc * v0 + cv[2] * x1 + cv[3] * dtc * v1) / dtc
        frame_kinematics(qpos, qvel, up, lo, stroke, velocity)
        for j in range(up.size):
            damper_advance(states[j], consts[j], velocity_before[j], velocity[j], h)


@njit
def linear_frame_substeps(z: np.ndarray, phi: np.ndarray, g0: np.ndarray, g1: np.ndarray,
                          sx: np.ndarray, sv: np.ndarray, states: np.ndarray, consts: np.ndarray,
                          fd: np.ndarray, ga: float, gb: float, substeps: int, h: float,
                          work: np.ndarray, saved: np.ndarray) -> None:
    """One loop step of a *linear* structure with MR dampers, propagated exactly per substep.

    The structure's state ``z = [x; v]`` is propagated over each substep by
    first-order-hold propagators (``z ← Φ z + Γ0 u0 + Γ1 u1``, inputs
    ``u = [ü_g; −F_d]``); the damper forces at the end of a substep come from a
    predictor–corrector: predict with the forces held, advance the dampers on
    the predicted stroke velocities, correct with the end forces, and
    re-advance the dampers (from their saved states) on the corrected path.

    Parameters
    ----------
    z : ndarray, shape (2·n_dof,)
        State, updated in place.
    phi, g0, g1 : ndarray
        Propagators of one substep (:func:`vlab.hybrid.reference.foh_propagators`).
    sx, sv : ndarray, shape (n_dampers, 2·n_dof)
        Damper strokes and stroke velocities from the state.
    states, consts : ndarray, shape (n_dampers, ·)
        The dampers' states (updated) and constants.
    fd : ndarray, shape (n_dampers,)
        Damper forces F_d at the start (in) and at the end of the step (out), N.
    ga, gb : float
        Ground acceleration at the start and end of the loop step, m/s².
    substeps : int
        Substeps per loop step.
    h : float
        Substep, s.
    work : ndarray, shape (8, max(2·n_dof, 1 + n_dampers))
        Scratch.
    saved : ndarray, shape (n_dampers, N_STATE)
        Scratch for the dampers' states.
    """
    nz, nd = z.shape[0], fd.shape[0]
    u0, u1, free, z_pred = work[0, :1 + nd], work[1, :1 + nd], work[2, :nz], work[3, :nz]
    v_start, v_end, tmp, f_end = work[4, :nd], work[5, :nd], work[6, :nz], work[7, :nd]
    for s in range(substeps):
        _matvec(sv, z, v_start)
        u0[0] = ga + (gb - ga) * s / substeps
        u1[0] = ga + (gb - ga) * (s + 1) / substeps
        for j in range(nd):
            u0[1 + j] = -fd[j]
            u1[1 + j] = -fd[j]
        _matvec(phi, z, free)
        _matvec(g0, u0, tmp)
        for i in range(nz):
            free[i] += tmp[i]
        _matvec(g1, u1, tmp)
        for i in range(nz):
            z_pred[i] = free[i] + tmp[i]
        _matvec(sv, z_pred, v_end)
        for j in range(nd):
            saved[j] = states[j]
            damper_advance(states[j], consts[j], v_start[j], v_end[j], h)
        _damper_forces(sx, sv, z_pred, states, consts, f_end)
        for j in range(nd):
            u1[1 + j] = -f_end[j]
        _matvec(g1, u1, tmp)
        for i in range(nz):
            z[i] = free[i] + tmp[i]
        _matvec(sv, z, v_end)
        for j in range(nd):
            states[j] = saved[j]
            damper_advance(states[j], consts[j], v_start[j], v_end[j], h)
        _damper_forces(sx, sv, z, states, consts, fd)


@njit
def _damper_forces(sx, sv, z, states, consts, out) -> None:
    for j in range(out.shape[0]):
        x = 0.0
        v = 0.0
        for i in range(z.shape[0]):
            x += sx[j, i] * z[i]
            v += sv[j, i] * z[i]
        out[j] = damper_force(states[j], consts[j], x, v)
