"""Seed 002's evaluation criteria J1–J8."""

from __future__ import annotations

import numpy as np

from .parameters import KN


def evaluation_criteria(x: np.ndarray, acc: np.ndarray, force: np.ndarray, x_unc: np.ndarray,
                        acc_unc: np.ndarray, storey_height: float) -> dict:
    """The seed's J1–J8 for one motion (Table 5), forces in kN.

    Parameters
    ----------
    x, acc : ndarray, shape (n, floors)
        Floor displacements (m) and absolute accelerations (m/s²), controlled.
    force : ndarray, shape (n, dampers)
        Damper forces, N.
    x_unc, acc_unc : ndarray, shape (n, floors)
        The same, uncontrolled.
    storey_height : float
        m (drift ratios).

    Returns
    -------
    dict
        ``{"J1": …, …, "J8": …}``: J1–J3 peak and J5–J7 RMS ratios of floor
        displacement, inter-storey drift ratio and absolute acceleration;
        J4 peak and J8 largest RMS damper force, kN.
    """
    def drift(d):
        return np.diff(np.column_stack([np.zeros(d.shape[0]), d]), axis=1) / storey_height

    def pk(a):
        return float(np.max(np.abs(a)))

    def rmsmax(a):
        return float(np.max(np.sqrt(np.mean(a ** 2, axis=0))))

    return {"J1": round(pk(x) / pk(x_unc), 4),
            "J2": round(pk(drift(x)) / pk(drift(x_unc)), 4),
            "J3": round(pk(acc) / pk(acc_unc), 4),
            "J4": round(pk(force) / KN, 2),
            "J5": round(rmsmax(x) / rmsmax(x_unc), 4),
            "J6": round(rmsmax(drift(x)) / rmsmax(drift(x_unc)), 4),
            "J7": round(rmsmax(acc) / rmsmax(acc_unc), 4),
            "J8": round(rmsmax(force) / KN, 2)}
