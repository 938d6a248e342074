"""The whole structure of a Lehigh case (analytical + DBF) and the reference simulation
with its MR dampers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from vlab.devices.damper_control import ControlledStructure, damper_law_step
from vlab.devices.damper_frame import linear_frame_substeps
from vlab.devices.mr_damper import CURRENT, N_STATE, damper_set_command
from vlab.errors import InputError
from vlab.hybrid.reference import foh_propagators
from vlab.hybrid.structure import LinearStructure
from vlab.jit import matvec, njit
from vlab.params import ParamSet

if TYPE_CHECKING:
    from .lab import LehighLab


@dataclass(frozen=True)
class WholeStructure:
    """The whole structure: floors, then the bracing DOFs of the dampers.

    Attributes
    ----------
    M, C, K : ndarray
        kg, N·s/m, N/m (dampers removed).
    iota : ndarray
        Ground influence (1 everywhere).
    gamma : ndarray, shape (n, n_dampers)
        Placement of the control forces (on the bracing DOF, reaction on the
        floor below).
    n_floors : int
        Floors (the first DOFs).
    stroke : ndarray, shape (n_dampers, n)
        Damper stroke as a combination of the DOFs (bracing DOF minus floor below).
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    iota: np.ndarray
    gamma: np.ndarray
    n_floors: int
    stroke: np.ndarray

    def linear(self) -> LinearStructure:
        """As a :class:`LinearStructure` (dampers removed)."""
        return LinearStructure(self.M, self.C, self.K, self.iota)

    def design_model(self) -> ControlledStructure:
        """The damper regulator's design model (absolute floor accelerations regulated)."""
        return ControlledStructure(self.M, self.C, self.K, self.iota, self.gamma,
                                   tuple(range(self.n_floors)))


def frame_storey_stiffness(k_frame: np.ndarray) -> np.ndarray:
    """Equivalent storey stiffnesses of a condensed frame: storey shear / drift, inverted-triangle load.

    Parameters
    ----------
    k_frame : ndarray, shape (n, n)
        Condensed lateral stiffness, N/m.

    Returns
    -------
    ndarray, shape (n,)
        N/m.
    """
    n = k_frame.shape[0]
    load = np.arange(1, n + 1, dtype=float)
    x = np.linalg.solve(k_frame, load)
    drift = np.diff(np.concatenate([[0.0], x]))
    shear = np.cumsum(load[::-1])[::-1]
    return shear / drift


def _chain(k: np.ndarray) -> np.ndarray:
    n = k.size
    out = np.zeros((n, n))
    for i in range(n):
        out[i, i] += k[i]
        if i > 0:
            out[i - 1, i - 1] += k[i]
            out[i, i - 1] -= k[i]
            out[i - 1, i] -= k[i]
    return out


def simulate_reference(lab: LehighLab, p: ParamSet, ground_acc: np.ndarray, dt: float, law,
                       substeps: int = 8) -> dict:
    """Whole structure + MR dampers + the same command law, noise-free, at a fine step.

    The linear structure is propagated exactly over each substep for inputs
    linear in time (first-order hold of the ground acceleration and of the
    damper forces); the damper forces at the end of a substep come from a
    predictor–corrector: predict the structure with the forces held, advance
    the dampers with the predicted stroke velocities, correct the structure
    with the end forces, and re-advance the dampers on the corrected path.
    The law runs once per loop step on the exact absolute floor accelerations
    and damper forces, and its commands are held over the step (as in the
    hybrid test).

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    ground_acc : ndarray, shape (n + 1,)
        Applied ground acceleration at the loop rate, m/s².
    dt : float
        Loop step, s.
    law : PassiveLaw, ClippedOptimalLaw or OverdrivenClippedOptimalLaw
        A law of its own (not shared with the hybrid run).
    substeps : int
        Substeps per loop step.

    Returns
    -------
    dict
        ``x``, ``v`` (n+1, n_dof); ``abs_acc`` (n+1, floors); ``damper_force``
        (n+1, dampers) in N (the damper's own force F_d); ``current``,
        ``command`` (n+1, dampers).
    """
    w = lab.whole(p)
    nd = lab.n_dampers
    nf = lab.case.n_floors
    ndof = w.M.shape[0]
    minv = np.linalg.inv(w.M)
    a = np.block([[np.zeros((ndof, ndof)), np.eye(ndof)], [-minv @ w.K, -minv @ w.C]])
    b = np.hstack([np.concatenate([np.zeros(ndof), -w.iota])[:, None],
                   np.vstack([np.zeros((ndof, nd)), minv @ w.gamma])])
    h = dt / substeps
    phi, g0, g1 = foh_propagators(a, b, h)
    sx = np.hstack([w.stroke, np.zeros((nd, ndof))])
    sv = np.hstack([np.zeros((nd, ndof)), w.stroke])
    dampers = [lab.damper(p) for _ in range(nd)]
    law.reset()
    n = len(ground_acc) - 1
    z = np.zeros(2 * ndof)
    out_x = np.zeros((n + 1, ndof))
    out_v = np.zeros((n + 1, ndof))
    out_a = np.zeros((n + 1, nf))
    out_f = np.zeros((n + 1, nd))
    out_i = np.zeros((n + 1, nd))
    out_c = np.zeros((n + 1, nd))
    fd = np.zeros(nd)            # damper forces F_d
    acc_rows = np.ascontiguousarray((minv @ np.hstack([-w.K, -w.C]))[:nf])
    acc_f = np.ascontiguousarray((minv @ w.gamma)[:nf])
    # the dampers' states as rows of one matrix, for the compiled substeps
    states = np.zeros((nd, N_STATE))
    for j, dmp in enumerate(dampers):
        dmp.bind_state(states[j])
    consts = np.array([dmp.const for dmp in dampers]).reshape(nd, -1)
    sx, sv = np.ascontiguousarray(sx), np.ascontiguousarray(sv)
    phi, g0, g1 = (np.ascontiguousarray(m) for m in (phi, g0, g1))
    work = np.zeros((8, max(2 * ndof, 1 + nd)))
    saved = np.zeros((nd, N_STATE))
    scratch = np.zeros((2, nf))
    signals = np.zeros((3, nd))
    kernel = law.kernel
    if kernel is None:
        raise InputError(f"damper law {law.name!r}: the reference needs vlab's LQG regulator in it")
    reference_steps(kernel, np.ascontiguousarray(ground_acc, dtype=float), z, phi, g0, g1, sx,
                    sv, states, consts, fd, substeps, h, work, saved, acc_rows, acc_f, scratch,
                    signals, out_x, out_v, out_a, out_f, out_i, out_c)
    return {"x": out_x, "v": out_v, "abs_acc": out_a, "damper_force": out_f, "current": out_i,
            "command": out_c}


@njit
def reference_steps(law, ground, z, phi, g0, g1, sx, sv, states, consts, fd, substeps: int,
                    h: float, work, saved, acc_rows, acc_f, scratch, signals, out_x, out_v, out_a,
                    out_f, out_i, out_c) -> None:
    """The loop of :func:`simulate_reference` (a kernel): law, dampers' commands, substeps.

    Parameters
    ----------
    law : tuple
        The damper law's ``kernel`` (:func:`vlab.devices.damper_control.damper_law_step`).
    ground : ndarray, shape (n + 1,)
        Ground acceleration at the loop rate, m/s².
    z, phi, g0, g1, sx, sv, states, consts, fd, substeps, h, work, saved
        As :func:`vlab.devices.damper_frame.linear_frame_substeps` takes them.
    acc_rows, acc_f : ndarray
        Absolute floor accelerations from the state and from the control forces.
    scratch : ndarray, shape (2, n_floors)
    signals : ndarray, shape (3, n_dampers)
        Scratch: control forces, currents, commands.
    out_x, out_v, out_a, out_f, out_i, out_c : ndarray
        Filled, one row per sample (:func:`simulate_reference`'s outputs).
    """
    n = ground.size - 1
    ndof = out_x.shape[1]
    ctrl, cur, volts = signals[0], signals[1], signals[2]
    acc_z, acc_c = scratch[0], scratch[1]
    for k in range(n + 1):
        for j in range(fd.size):
            ctrl[j] = -fd[j]
        for i in range(ndof):
            out_x[k, i] = z[i]
            out_v[k, i] = z[ndof + i]
        matvec(acc_rows, z, acc_z)
        matvec(acc_f, ctrl, acc_c)
        for i in range(acc_z.size):
            out_a[k, i] = acc_z[i] + acc_c[i]
        for j in range(fd.size):
            out_f[k, j] = fd[j]
            cur[j] = states[j, CURRENT]
            out_i[k, j] = cur[j]
        if k == n:
            break
        damper_law_step(law, out_a[k], ctrl, cur, volts)
        for j in range(fd.size):
            damper_set_command(states[j], consts[j], volts[j])
            out_c[k, j] = volts[j]
        linear_frame_substeps(z, phi, g0, g1, sx, sv, states, consts, fd, ground[k], ground[k + 1],
                              substeps, h, work, saved)
