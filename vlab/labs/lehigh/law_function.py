"""The MR dampers *under their command law* at the loop's critical mode: a describing function.

A semi-active law (clipped-optimal, overdriven clipped-optimal) decides each damper's command
from the structure's absolute floor accelerations and the dampers' measured forces. When the
delay loop's critical mode dominates the motion — as it does once the instability has grown out
of whatever else the test leaves in the structure — the law switches the coils on and off at
the mode's own frequency, and the damper's force at that frequency is set by the law's reaction
to the mode, not by a held current.

:func:`law_describing_function` is that force's first harmonic per stroke: the whole structure
moves in the loop's critical mode (:func:`critical_mode`, the null vector of the return
difference at the crossing), the law is stepped at the loop step on the mode's absolute floor
accelerations and on the dampers' own forces (each damper — the lab's damper model, its coil
through the lab's current driver — working in its bracing, whose DOF the DBF's floors, moving
the mode's motion a delay late, and the damper's whole force drive: :func:`drive_law_in_bracing`),
and over the last half of the run the first harmonic of each damper's force per that of its
stroke is ``k_eq + jω c_eq``.
:func:`predicted_under_law` iterates it with the crossing (the mode, its frequency and the
critical delay move with the dampers' equivalents) to a fixed point.

Assumptions (stated in ``vlab stability``'s output): one harmonic — the critical mode alone
drives the law (no ground motion, no other mode: the disturbance-free law); the dampers'
strokes small (pre-yield), so the result barely depends on the amplitude; the law's decision is
homogeneous in the motion's amplitude (desired and measured forces both scale with it).
"""

from __future__ import annotations

import math

import numpy as np

from vlab.devices.damper_control import damper_law_step
from vlab.devices.mr_damper import CURRENT, damper_advance, damper_force, damper_set_command
from vlab.jit import njit

__all__ = ["critical_mode", "drive_law", "drive_law_in_bracing", "law_describing_function",
           "predicted_under_law"]


def _dbf_dynamic(lab, p, dampers, s):
    """The DBF's dynamic stiffness at ``s`` over its floors then bracing DOFs, dampers linear."""
    M, C, K = (np.array(a, float) for a in lab.specimen_matrices(p))
    nf = 3
    for j, fl in enumerate(lab.case.damper_floors):
        e = np.zeros(M.shape[0])
        e[nf + j] = 1.0
        if fl > 1:
            e[fl - 2] = -1.0
        K += dampers[j][0] * np.outer(e, e)
        C += dampers[j][1] * np.outer(e, e)
    return (M * s + C) * s + K


def critical_mode(lab, p, dampers, tau_s: float, freq_hz: float):
    """The loop's motion at its crossing: ``(x_N, strokes)``, complex amplitudes.

    ``x_N`` (analytical floors, m) is the null vector of ``D_N(jω) + E Z(jω) Eᵀ e^{−jωτ}``
    (``E`` the three DBF floors), scaled to a unit largest damper stroke; the DBF's floors
    follow ``e^{−jωτ}`` late, its bracing DOFs by the DBF's own dynamics (the Schur
    complement's right-hand part), and each damper's stroke is its bracing DOF less the floor
    below.
    """
    from vlab.labs.lehigh.planning import frame_impedance
    w = 2 * math.pi * freq_hz
    s = 1j * w
    ma, ca, ka = lab.analytical(p)
    A = (ma * s + ca) * s + ka
    z = frame_impedance(lab, p, dampers)(s)[0]
    lag = np.exp(-s * tau_s)
    A = A.astype(complex)
    A[:3, :3] += z * lag
    _, _, vh = np.linalg.svd(A)
    x = vh[-1].conj()
    u = lag * x[:3]
    D = _dbf_dynamic(lab, p, dampers, s)
    b = -np.linalg.solve(D[3:, 3:], D[3:, :3] @ u)
    strokes = np.array([b[j] - (u[fl - 2] if fl > 1 else 0.0)
                        for j, fl in enumerate(lab.case.damper_floors)])
    scale = 1.0 / np.max(np.abs(strokes))
    return x * scale, strokes * scale


def drive_law(lab, p, acc, xs, vs, substeps: int = 8):
    """The lab's law and dampers driven through prescribed motions, one row per loop step.

    The law (:meth:`LehighLab.damper_law`) is stepped on the absolute floor accelerations
    ``acc[k]`` and the dampers' last forces and currents; its commands are held over the step
    while each damper (the lab's model, from rest) is advanced through its stroke ``xs``,
    ``vs`` in ``substeps`` (velocity interpolated linearly).

    Returns
    -------
    force (n + 1, nd), command (n, nd), current (n + 1, nd) : ndarray
        N (the damper's own force), V, A.
    """
    dt, _ = lab.loop_steps(p)
    n, nd = xs.shape[0] - 1, xs.shape[1]
    law = lab.damper_law(p)
    law.reset()
    ds = [lab.damper(p) for _ in range(nd)]
    for d in ds:
        d.reset()
    ctrl, cur, volts = np.zeros(nd), np.zeros(nd), np.zeros(nd)
    force = np.zeros((n + 1, nd))
    cmd = np.zeros((n, nd))
    current = np.zeros((n + 1, nd))
    h = dt / substeps
    for k in range(n):
        law.step(np.ascontiguousarray(acc[k]), ctrl, cur, volts)
        cmd[k] = volts
        for j, d in enumerate(ds):
            d.set_command(volts[j])
            v0, v1 = vs[k, j], vs[k + 1, j]
            for q in range(substeps):
                d.advance(v0 + (v1 - v0) * q / substeps, v0 + (v1 - v0) * (q + 1) / substeps, h)
            force[k + 1, j] = d.force(xs[k + 1, j], vs[k + 1, j])
            current[k + 1, j] = d.current
        ctrl[:] = -force[k + 1]
        cur[:] = current[k + 1]
    return force, cmd, current


def drive_law_in_bracing(lab, p, acc, u, ud, udd, b0, bd0, substeps: int = 8):
    """The law and the dampers in their bracing, the DBF's floors moving as prescribed.

    As :func:`drive_law`, but each damper's stroke is not prescribed: the bracing DOFs
    (:meth:`LehighLab.specimen_matrices`: the brace's mass, the brace spring and dashpot to
    its floor) move under the floors' motion ``u, ud`` (DBF floors, m, m/s, one row per loop
    step, linear in between) and the dampers' forces, semi-implicit Euler at ``dt/substeps``
    (as the specimen is stepped); a damper's stroke is its bracing DOF less the floor below
    it. ``b0, bd0``: the bracing DOFs' initial state. ``udd`` is not used (the bracing DOFs'
    mass matrix is diagonal: the floors' acceleration does not load them). Compiled
    (:func:`_bracing_steps`).

    Returns
    -------
    force (n + 1, nd), command (n, nd), current (n + 1, nd), stroke (n + 1, nd) : ndarray
    """
    from vlab.devices.mr_damper import N_STATE
    dt, _ = lab.loop_steps(p)
    M, C, K = (np.array(m_, float) for m_ in lab.specimen_matrices(p))
    nf = 3
    if np.any(M[nf:, :nf] != 0.0):
        raise ValueError("the bracing DOFs' mass couples to the floors: not modelled here")
    floors = lab.case.damper_floors
    nd = len(floors)
    n = u.shape[0] - 1
    law = lab.damper_law(p)
    law.reset()
    ds = [lab.damper(p) for _ in range(nd)]
    states = np.zeros((nd, N_STATE))
    for j, d in enumerate(ds):
        d.reset()
        d.bind_state(states[j])
    consts = np.ascontiguousarray(np.array([d.const for d in ds]).reshape(nd, -1))
    below = np.array([fl - 2 for fl in floors], dtype=np.int64)     # −1: the ground
    force = np.zeros((n + 1, nd))
    cmd = np.zeros((n, nd))
    current = np.zeros((n + 1, nd))
    stroke = np.zeros((n + 1, nd))
    c = lambda m_: np.ascontiguousarray(m_)
    _bracing_steps(law.kernel, c(acc), c(u), c(ud), below, c(C[nf:, nf:]), c(C[nf:, :nf]),
                   c(K[nf:, nf:]), c(K[nf:, :nf]), c(np.diag(M)[nf:]), states, consts,
                   np.array(b0, float), np.array(bd0, float), int(substeps), dt / substeps,
                   force, cmd, current, stroke, np.zeros((4, nd)))
    return force, cmd, current, stroke


@njit
def _bracing_steps(law, acc, u, ud, below, cbb, cbf, kbb, kbf, m_b, states, consts, b, bd,
                   substeps: int, h: float, force, cmd, current, stroke, work) -> None:
    """The loop of :func:`drive_law_in_bracing` (a kernel)."""
    n, nd, nf = u.shape[0] - 1, b.size, u.shape[1]
    ctrl, cur, volts, fd = work[0], work[1], work[2], work[3]
    for j in range(nd):
        stroke[0, j] = b[j] - (u[0, below[j]] if below[j] >= 0 else 0.0)
    for k in range(n):
        damper_law_step(law, acc[k], ctrl, cur, volts)
        for j in range(nd):
            cmd[k, j] = volts[j]
            damper_set_command(states[j], consts[j], volts[j])
        for q in range(substeps):
            w0, w1 = q / substeps, (q + 1) / substeps
            for j in range(nd):
                r = -fd[j]
                for i in range(nd):
                    r -= cbb[j, i] * bd[i] + kbb[j, i] * b[i]
                for i in range(nf):
                    ua = u[k, i] + (u[k + 1, i] - u[k, i]) * w0
                    va = ud[k, i] + (ud[k + 1, i] - ud[k, i]) * w0
                    r -= cbf[j, i] * va + kbf[j, i] * ua
                work[0, j] = r        # ctrl is rebuilt below: a scratch row here
            for j in range(nd):
                vb0 = bd[j] - (ud[k, below[j]] + (ud[k + 1, below[j]] - ud[k, below[j]]) * w0
                               if below[j] >= 0 else 0.0)
                bd[j] += h * work[0, j] / m_b[j]
                b[j] += h * bd[j]
                i = below[j]
                ub = u[k, i] + (u[k + 1, i] - u[k, i]) * w1 if i >= 0 else 0.0
                vb = ud[k, i] + (ud[k + 1, i] - ud[k, i]) * w1 if i >= 0 else 0.0
                damper_advance(states[j], consts[j], vb0, bd[j] - vb, h)
                fd[j] = damper_force(states[j], consts[j], b[j] - ub, bd[j] - vb)
        for j in range(nd):
            force[k + 1, j] = fd[j]
            i = below[j]
            stroke[k + 1, j] = b[j] - (u[k + 1, i] if i >= 0 else 0.0)
            current[k + 1, j] = states[j, CURRENT]
            ctrl[j] = -fd[j]
            cur[j] = states[j, CURRENT]


def law_describing_function(lab, p, x_n, strokes, freq_hz: float, tau_s: float = 0.0,
                            dampers=None, stroke_m: float = 1.0e-4, cycles: int = 30,
                            substeps: int = 8, bracing: bool = True) -> list[dict]:
    """Each damper's equivalent stiffness and damping under the law in a harmonic motion.

    The analytical floors move as ``Re(a·x_n e^{jωt})`` (``a`` real: the largest damper stroke
    of the mode ``stroke_m``); the lab's law (:meth:`LehighLab.damper_law`) is stepped once per
    loop step on their absolute accelerations ``−ω² x`` and on the dampers' forces. With
    ``bracing`` (the default) the DBF's floors follow ``e^{−jωτ}`` late and each damper works
    in its bracing (:func:`drive_law_in_bracing`: the bracing DOFs respond to the damper's
    whole force, its harmonics too); without it the strokes are prescribed,
    ``Re(a·S_j e^{jωt})`` (:func:`drive_law`). Over the last half of the ``cycles`` periods
    ``F₁/X₁ = k_eq + jω c_eq`` per damper (first harmonics of its force and stroke).

    ``dampers`` (the linear pairs the mode was found with) set the bracing's initial state.

    Returns
    -------
    list of dict
        Per damper: ``k_eq_n_m``, ``c_eq_n_s_m``, ``stroke_amplitude_m``, ``on_fraction`` (of
        the steps with a command above zero), ``switches_per_cycle``, ``mean_current_a``.
    """
    dt, _ = lab.loop_steps(p)
    w = 2 * math.pi * freq_hz
    n = int(round(cycles / (freq_hz * dt)))
    t = dt * np.arange(n + 1)
    ph = np.exp(1j * w * t)
    acc = (-w * w * stroke_m * np.outer(ph, x_n)).real
    nd = len(strokes)
    if bracing:
        s = 1j * w
        U = stroke_m * np.exp(-s * tau_s) * np.asarray(x_n)[:3]
        D = _dbf_dynamic(lab, p, dampers if dampers is not None else [(0.0, 0.0)] * nd, s)
        B = -np.linalg.solve(D[3:, 3:], D[3:, :3] @ U)
        u = np.outer(ph, U)
        force, cmd, current, xs = drive_law_in_bracing(
            lab, p, acc, u.real, (s * u).real, (s * s * u).real, B.real, (s * B).real, substeps)
    else:
        xs = (stroke_m * np.outer(ph, strokes)).real
        vs = (1j * w * stroke_m * np.outer(ph, strokes)).real
        force, cmd, current = drive_law(lab, p, acc, xs, vs, substeps)
    # a whole number of periods at the end
    per = 1.0 / (freq_hz * dt)
    k0 = n - int(round(int(cycles // 2) * per))
    sel = slice(k0, n)
    e = np.exp(-1j * w * t[sel])
    out = []
    for j in range(nd):
        x1 = np.sum(xs[sel, j] * e)
        hj = np.sum(force[sel, j] * e) / x1
        on = cmd[k0:, j] > 0.0
        out.append({"k_eq_n_m": float(hj.real), "c_eq_n_s_m": float(hj.imag / w),
                    "stroke_amplitude_m": float(2 * abs(x1) / (n - k0)),
                    "on_fraction": float(np.mean(on)),
                    "switches_per_cycle": float(np.count_nonzero(np.diff(on.astype(int)))
                                                / (cycles // 2)),
                    "mean_current_a": float(np.mean(np.abs(current[sel, j])))})
    return out


def predicted_under_law(lab, p, start=None, iterations: int = 8, stroke_m: float = 1.0e-4,
                        tol_hz: float = 0.01, tol_s: float = 2.0e-5) -> dict:
    """The critical delay with the dampers described under their law at the critical mode.

    From ``start`` (the dampers' linear pairs, default: off — 0 V, the law's state at rest),
    repeat: the crossing (:func:`.planning.critical_delay`), its mode (:func:`critical_mode`),
    the law's describing function there (:func:`law_describing_function`); until the crossing
    frequency moves less than ``tol_hz`` and its delay less than ``tol_s`` (at most
    ``iterations`` times). The loop's critical delay less the partition's own lag
    (:func:`.planning.integrator_lag`).

    Returns
    -------
    dict
        As :func:`.planning.predicted_critical_delay`, ``dampers`` the law's describing
        function, ``history`` (per iteration: the loop's tau_ms, f_hz) and ``converged``.
    """
    from vlab.labs.lehigh.planning import critical_delay, damper_equivalent, integrator_lag
    if start is None:
        f0 = critical_delay(lab, p)[1]
        start = [damper_equivalent(lab, p, stroke_m, f0, 0.0)] * lab.n_dampers
    pairs = list(start)
    tau, f = critical_delay(lab, p, pairs)
    history = [(1e3 * tau, f)]
    lin = None
    done = False
    for _ in range(iterations):
        x_n, strokes = critical_mode(lab, p, pairs, tau, f)
        lin = law_describing_function(lab, p, x_n, strokes, f, tau, pairs, stroke_m)
        pairs = [(d["k_eq_n_m"], d["c_eq_n_s_m"]) for d in lin]
        tau_new, f_new = critical_delay(lab, p, pairs)
        history.append((1e3 * tau_new, f_new))
        done = abs(f_new - f) < tol_hz and abs(tau_new - tau) < tol_s
        tau, f = tau_new, f_new
        if not math.isfinite(tau) or done:
            break
    finite = math.isfinite(tau)
    lag = integrator_lag(lab, p, f) if finite else 0.0
    return {"critical_delay_s": tau - lag if finite else float("inf"),
            "loop_critical_delay_s": tau, "integrator_lag_s": lag,
            "critical_frequency_hz": f if finite else float("nan"),
            "dampers": lin, "history": history, "converged": bool(done)}
