"""The specimen stiffness a site answers (getTangentStiff, getInitialStiff, and its tangent answers).

``identified`` (the default): measured at commissioning, on a twin of the
site's loading system (the same specimen, compensator and random draws; the
served one stays at rest): each interface DOF in turn follows a slow sine,
``x_j = A sin(2π f t)`` with a raised-cosine envelope (``A`` the smaller of
5 mm and 2 % of the channel's stroke, ``f`` = 1 Hz, 2 s), the others held at
zero, and column ``j`` of ``K`` is the least-squares fit of the forces the
site would answer on the measured displacement, the target velocity and
acceleration (``f_i = K_ij x_j + C_ij v_j + M_ij a_j + b_i``); ``K`` is
then symmetrised. ``nominal``: the lab's nominal specimen stiffness
(:mod:`vlab.serve.interface`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["STIFFNESS_SOURCES", "PROBE_FREQ_HZ", "PROBE_S", "identify_stiffness"]

STIFFNESS_SOURCES = ("identified", "nominal")
PROBE_FREQ_HZ = 1.0
PROBE_S = 2.0
PROBE_AMPLITUDE_M = 5e-3
PROBE_STROKE_FRACTION = 0.02
#: loop steps per probe interval (the path is quadratic over each)
PROBE_LOOP_STEPS = 4


def identify_stiffness(build, n: int, dt: float, strokes) -> dict:
    """Identify the interface stiffness on a twin site.

    Parameters
    ----------
    build : callable
        ``build(n_steps)`` returns ``(path, test, record, meas_cols)`` of a fresh twin
        (a :class:`~vlab.serve.site.TrialPath`, its
        :class:`~vlab.hybrid.loop.HybridTest`, record and the channels' measured-
        displacement columns).
    n : int
        Interface DOFs.
    dt : float
        Loop step, s.
    strokes : sequence of float
        Each channel's stroke, m.

    Returns
    -------
    dict
        ``stiffness`` (n, n) N/m (None when the probe stopped); ``amplitude_m``,
        ``freq_hz``, ``duration_s`` (per DOF), ``fit_r2`` (per DOF, of the force on
        the probed DOF), ``aborted`` (reason or None).
    """
    m = PROBE_LOOP_STEPS
    n_int = int(round(PROBE_S / (m * dt)))            # intervals per DOF
    path, test, rec, meas_cols = build(n * n_int * m)
    amps = [min(PROBE_AMPLITUDE_M, PROBE_STROKE_FRACTION * s) for s in strokes]
    tk = m * dt * np.arange(n * n_int + 1)
    trial = np.zeros((n * n_int + 1, n))
    w = 2 * math.pi * PROBE_FREQ_HZ
    for j in range(n):
        seg = slice(j * n_int, (j + 1) * n_int + 1)
        tau = tk[seg] - tk[j * n_int]
        trial[seg, j] = amps[j] * np.sin(w * tau) * np.sin(math.pi * tau / PROBE_S) ** 2
    done = 0
    for k in range(1, n * n_int + 1):
        prev = (tk[k - 2], trial[k - 2]) if k >= 2 else (None, None)
        path.set_interval(tk[k - 1], trial[k - 1], tk[k], trial[k], *prev)
        done, reason = test.run_steps(done, k * m)
        if reason is not None:
            return {"stiffness": None, "aborted": reason}
    data = rec.data[:done]
    K = np.zeros((n, n))
    r2 = []
    for j in range(n):
        rows = slice(j * n_int * m + 2 * m, (j + 1) * n_int * m)
        d = path.dofs[j]
        vel = data[rows, rec.col(f"trial.{d}.vel")]
        A = np.column_stack([data[rows, meas_cols[j]], vel, np.gradient(vel, dt),
                             np.ones(len(vel))])
        for i in range(n):
            f = data[rows, rec.col(f"interface.{path.dofs[i]}.force")]
            coef, *_ = np.linalg.lstsq(A, f, rcond=None)
            K[i, j] = coef[0]
            if i == j:
                res = f - A @ coef
                r2.append(float(1 - res.var() / f.var()))
    return {"stiffness": 0.5 * (K + K.T), "amplitude_m": amps, "freq_hz": PROBE_FREQ_HZ,
            "duration_s": PROBE_S, "fit_r2": r2, "aborted": None}
