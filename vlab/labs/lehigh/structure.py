"""The whole structure of a Lehigh case (analytical + DBF) and the reference simulation
with its MR dampers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from vlab.devices.damper_control import ControlledStructure
from vlab.devices.damper_frame import linear_frame_substeps
from vlab.devices.mr_damper import N_STATE
from vlab.hybrid.reference import foh_propagators
from vlab.hybrid.structure import LinearStructure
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
    volts = np.zeros(nd)
    cur = np.zeros(nd)
    acc_rows = (minv @ np.hstack([-w.K, -w.C]))[:nf]
    acc_f = (minv @ w.gamma)[:nf]
    ctrl = np.zeros(nd)
    # the dampers' states as rows of one matrix, for the compiled substeps
    states = np.zeros((nd, N_STATE))
    for j, dmp in enumerate(dampers):
        dmp.bind_state(states[j])
    consts = np.array([dmp.const for dmp in dampers]).reshape(nd, -1)
    sx, sv = np.ascontiguousarray(sx), np.ascontiguousarray(sv)
    phi, g0, g1 = (np.ascontiguousarray(m) for m in (phi, g0, g1))
    work = np.zeros((8, max(2 * ndof, 1 + nd)))
    saved = np.zeros((nd, N_STATE))

    for k in range(n + 1):
        np.negative(fd, out=ctrl)
        out_x[k], out_v[k] = z[:ndof], z[ndof:]
        out_a[k] = acc_rows @ z + acc_f @ ctrl
        out_f[k] = fd
        for j, dmp in enumerate(dampers):
            cur[j] = dmp.current
        out_i[k] = cur
        if k == n:
            break
        law.step(out_a[k], ctrl, cur, volts)
        for j, dmp in enumerate(dampers):
            dmp.set_command(volts[j])
        out_c[k] = volts
        linear_frame_substeps(z, phi, g0, g1, sx, sv, states, consts, fd, float(ground_acc[k]),
                              float(ground_acc[k + 1]), substeps, h, work, saved)
    return {"x": out_x, "v": out_v, "abs_acc": out_a, "damper_force": out_f, "current": out_i,
            "command": out_c}
