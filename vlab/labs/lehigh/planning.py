"""The Lehigh labs before lab time: the demands ``vlab plan`` predicts from the reference simulation."""

from __future__ import annotations

import math
import warnings
from typing import Optional

import numpy as np

from vlab.demand_plan import Demand, actuator_demands

__all__ = ["plan_demands", "identify", "frame_impedance", "stability"]


def plan_demands(lab, p, ground: np.ndarray, dt: float):
    """The Lehigh lab ``lab``'s demands for ``vlab plan``: actuators and storey drifts.

    The reference simulation with the MR dampers and their law is nonlinear:
    one simulation a scale.
    """
    from vlab.labs.lehigh import N_DBF_FLOORS, simulate_reference
    ug = lab.applied_ground(p, ground, dt)       # the lab's explicit --set factors, if any
    nf, nd = lab.case.n_floors, lab.n_dampers
    idx = list(range(N_DBF_FLOORS)) + [nf + j for j in range(nd)]
    m, c, k = lab.dbf_matrices(p)
    gamma = lab.whole(p).gamma[idx][:N_DBF_FLOORS]
    specs = lab.actuator_specs(p)
    limit = p["limits.drift"]

    def demands(scale: float) -> list[Demand]:
        ref = simulate_reference(lab, p, scale * ug, dt, lab.damper_law(p), p["reference.substeps"])
        x, v = ref["x"][:, idx], ref["v"][:, idx]
        a = np.gradient(v, dt, axis=0)
        # the force each actuator pushes on its DBF floor: inertia, frame and bracing
        # restoring and damping forces, and the dampers' reactions on the floor below
        force = (a @ m.T + v @ c.T + x @ k.T)[:, :N_DBF_FLOORS] + ref["damper_force"] @ gamma.T
        out = []
        for i, (ch, spec) in enumerate(zip(lab.ACTUATORS, specs)):
            out += actuator_demands(ch, spec, x[:, i], v[:, i], force[:, i])
        floors = np.column_stack([np.zeros(len(x)), x[:, :N_DBF_FLOORS]])
        drift = np.abs(np.diff(floors, axis=1))
        out += [Demand(f"storey{i + 1}.drift", drift[:, i], limit, "m") for i in range(N_DBF_FLOORS)]
        return out
    return demands, True


# ---------------------------------------------------------------------------------- identify
#: the band a Lehigh test uses (Hz): the frame's modes (≈ 1.1–12 Hz on the 3-storey DBF) and
#: the compensators' fit band (tracking.fit_hz, 20 Hz by default) sit inside 0.5–20 Hz
IDENT_BAND_HZ = (0.5, 20.0)


def identify(lab, p, seed: Optional[int] = None) -> dict:
    """The 3 × 3 transfer matrix of the three coupled actuators with the specimen on.

    The commissioning's servo identification (:func:`.commissioning.servo_identification_run`:
    independent band-limited noises on the three displacement commands at once,
    ``identification.rms_m`` RMS for ``identification.duration_s``, the
    dampers held at :func:`.commissioning.identification_damper_command`),
    ``H = S_ry S_ru⁻¹`` (:func:`vlab.identification.mimo_frf`) — what the MIMO
    compensation is designed from; act1's diagonal fitted by a rational model
    (0/3, as the SISO compensators are given), the matrix model's fit under
    ``plant``.

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    seed : int, optional
        Seed of the excitation and the sensor noise (default: the commissioning's, cached).

    Returns
    -------
    dict
        As :meth:`vlab.labs.kind.LabKind.identify`, with ``pairs`` (the nine
        command → LVDT responses, ``frf.csv``'s column groups).
    """
    from vlab import identification as ident
    from vlab.labs.lehigh.commissioning import identification_damper_command
    from vlab.labs.lehigh.compensation import _channel_delays, mimo_plant
    from vlab.labs.lehigh.parameters import ACTUATORS
    dt, _ = lab.loop_steps(p)
    if seed is None:
        f, h, coh = lab.servo_identification(p)
    else:
        from vlab.labs.lehigh.commissioning import servo_identification_run
        u, d, _ = servo_identification_run(lab, p, None, int(seed))
        skip = int(round(1.0 / dt))
        nper = 1 << int(round(math.log2(2.0 / dt)))
        f, h, coh = ident.mimo_frf(u[skip:], u[skip:], d[skip:], dt, nperseg=nper)
    keep = (f > 0) & (f <= min(100.0, 0.45 / dt))
    f, h, coh = f[keep], h[keep], coh[keep]
    pairs = {f"{a_in}.command->{a_out}.lvdt": ident.FrequencyResponse(f, h[:, i, j], coh[:, i])
             for j, a_in in enumerate(ACTUATORS) for i, a_out in enumerate(ACTUATORS)}
    lo, hi = IDENT_BAND_HZ[0], min(IDENT_BAND_HZ[1], 0.4 / dt)
    frf = pairs["act1.command->act1.lvdt"]
    tf, err = ident.best_fit(frf, ((0, 3), (0, 2), (1, 3)), lo, hi, 5.0)
    delay = ident.coherence_weighted_delay(frf)
    sel = (f >= lo) & (f <= hi)
    off = np.abs(h[sel]) * (1 - np.eye(3))[None]
    mimo = mimo_plant(p, f, h, coh, dt)
    matrix = None
    if mimo.ss is not None:
        resp = np.array([mimo.ss(2j * np.pi * q) for q in f[sel]]).reshape(-1, 3, 3)
        h_c = h[sel] * np.exp(-1j * np.pi * f[sel] * dt)[:, None, None]
        matrix = float(100 * np.linalg.norm(resp - h_c) / np.linalg.norm(h_c))
    return {"frf": frf, "model": tf, "delay_s": delay,
            "equivalent_delay_s": ident.equivalent_delay(frf, 0.5, 10.0),
            "fit_error_pct": err, "fit_band_hz": [lo, hi], "channel": "act1",
            "input": "displacement commands of act1, act2, act3, m (excited at once)",
            "output": "actuator LVDTs, m",
            "pairs": pairs,
            "plant": {"channel_equivalent_delay_ms": {
                          a: 1e3 * dly for a, (_, dly) in zip(ACTUATORS, _channel_delays(f, h, coh, dt, hi))},
                      "largest_coupling": float(np.max(off)),
                      "matrix_model_order": int(p["tracking.ff_order"]),
                      "matrix_model_fit_error_pct": matrix,
                      "damper_command_v": identification_damper_command(p)},
            "excitation": {"kind": "independent band-limited white noises on the three commands",
                           "band_hz": [0.1, min(50.0, 0.4 / dt)], "rms_m": p["identification.rms_m"],
                           "duration_s": p["identification.duration_s"],
                           "seed": 12345 if seed is None else int(seed)},
            "assumptions": ("the specimen on (frame, bracing, dampers at the identification "
                            "command); the three loops closed (P + differential pressure); "
                            "H = S_ry S_ru^-1 from the independent excitations; fit band "
                            f"{lo:g}-{hi:g} Hz")}


# --------------------------------------------------------------------------------- stability
#: the compensated loops' delay is measured on a short rehearsal of the lab's default motion (s)
LOOP_S = 6.0
LOOP_SKIP_S = 2.0


def frame_impedance(lab, p):
    """``Z(s)``: the DBF's force per displacement at its three floors, N/m, shape ``(n, 3, 3)``.

    The Schur complement of the specimen's linearisation (floors, then bracing
    DOFs; :meth:`LehighLab.specimen_matrices`) onto the floors: the frame, the
    floors' mass and the bracing, **dampers removed** (their nonlinear force
    is not in the linear model).
    """
    M, C, K = (np.asarray(a, float) for a in lab.specimen_matrices(p))
    nf = 3

    def z(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        D = (M[None] * s[:, None, None] + C[None]) * s[:, None, None] + K[None]
        if D.shape[1] == nf:
            return D
        x = np.linalg.solve(D[:, nf:, nf:], D[:, nf:, :nf])
        return D[:, :nf, :nf] - D[:, :nf, nf:] @ x

    return z


def stability(lab, p, compensator=None, seed: Optional[int] = None, n_samples: int = 200,
              scheduler: Optional[str] = None) -> dict:
    """Delay stability of a Lehigh partition with three actuators (``vlab stability``).

    The critical delay — the same pure delay on the three actuators — of
    ``D_N(s) + Z(s) e^{−sτ}`` at the three DBF floors (``D_N`` the analytical
    floors, :func:`frame_impedance` the DBF): the generalised Nyquist
    criterion on the return difference ``I + Z H_I e^{−sτ}``, whose
    eigenvalues ``λ(jω)`` of ``Z H_I`` cross the unit circle
    (:func:`vlab.stability.critical_delay_interface`). The expected delay:
    each actuator's phase delay at the critical frequency, target → LVDT,
    measured on a short rehearsal with the chosen compensation
    (``LOOP_S`` s of the default motion); the largest of the three.

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    compensator : str, MIMO controller or None
        The actuator control (default: the preset's, ``mimo-model-based``).
    seed : int, optional
        Seed of the rehearsal (sensor noise).
    n_samples, scheduler
        Unused: the preset declares no parameter uncertainty.
    """
    from vlab.labs.lehigh.parameters import ACTUATORS
    from vlab.planning import loop_delay_figures
    from vlab.rehearsal import rehearse
    from vlab.stability import critical_delay_interface
    ma, ca, ka = lab.analytical(p)
    z = frame_impedance(lab, p)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tau, f_cr = critical_delay_interface(ma, ca, ka, [0, 1, 2], z)
    note = "; ".join(str(w.message) for w in caught if issubclass(w.category, RuntimeWarning))
    finite = math.isfinite(tau)
    f_read = f_cr if finite else 1.0
    r = rehearse(lab.case.id, duration=LOOP_S, seed=1 if seed is None else int(seed),
                 overrides=p.changed(), compensator=compensator)
    dt, _ = lab.loop_steps(p)
    per = {}
    for a in ACTUATORS:
        fig = loop_delay_figures(r.record[f"{a}.target"], r.record[f"{a}.measured"], dt, f_read,
                                 skip_s=LOOP_SKIP_S)
        per[a] = 1e3 * fig["phase_delay_at_critical_s"]
    expected = max(per.values()) * 1e-3
    name = r.report["compensator"]
    return {
        "lab": lab.case.id,
        "analysis": "three actuators, the same pure delay: det(I + Z(s) H_I(s) e^{-s tau}) = 0, "
                    "H_I the analytical floors' receptance at the DBF floors, Z the DBF's "
                    "impedance; generalised Nyquist criterion (eigenvalues of Z H_I crossing "
                    "the unit circle, vlab.stability.critical_delay_interface)",
        "assumptions": ("linearised DBF from the specimen file with the MR dampers removed; "
                        "analytical floors linear; the same pure delay on every actuator; the "
                        "expected delay measured on a short rehearsal (the loops' phase delay "
                        "at the critical frequency, the largest of the three)"),
        "compensator": name,
        "critical_delay_ms": 1e3 * tau if finite else float("inf"),
        "critical_frequency_hz": f_cr if finite else float("nan"),
        "stable_for_any_delay": bool(not finite and not note),
        "expected_delay_ms": 1e3 * expected,
        "expected_delay_per_actuator_ms": per,
        "expected_delay_definition": "largest phase delay of the three compensated actuator "
                                     "loops at the critical frequency, on a short rehearsal",
        "stable": bool(expected < tau) and not note,
        "margin_ms": 1e3 * (tau - expected) if finite else float("inf"),
        "delay_ratio": expected / tau if finite and tau > 0 else 0.0 if not finite else float("inf"),
        "monte_carlo": None,
        "monte_carlo_note": f"{lab.case.id} declares no parameter uncertainty",
        **({"note": note} if note else {}),
    }
