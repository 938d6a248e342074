"""A shake-table lab's ``vlab stability``: the partition's critical delay, the loop's expected one.

The partition closes one loop through one delayed channel, at one DOF ``i``
of a part ``N`` of the whole structure (:meth:`ShakeTableLab.whole_structure`):

* ``partition.type = "table"`` with a ``[substructure]``: ``N`` is the
  computed support, the table (delayed) reproduces the motion of its DOF
  ``[partition] dof`` and the specimen's base force (load cell: storeys and
  base plate) is fed back;
* ``partition.type = "force"``: ``N`` is the physical storeys on the (ideal)
  table, the force actuator (delayed) applies the first computed storey's
  force at the top physical floor, whose measured acceleration drives the
  computed storeys;
* no ``[substructure]`` (a conventional shake-table test): nothing is fed
  back, so no delay destabilises the test (the loop gain is zero).

The other part's dynamic stiffness seen from DOF ``i``, ``z(s)``, is the
Schur complement of the whole structure's ``M s² + C s + K`` onto ``N``'s
DOFs less ``N``'s own, at ``i`` (so at zero delay the roots of
``D_N(s) + z(s) e_i e_iᵀ`` are the whole structure's), and the critical delay
is the smallest root crossing of ``D_N(s) + z(s) e^{−sτ} e_i e_iᵀ = 0``
(:func:`vlab.stability.critical_delay_interface`); ``inf`` — stable for any
delay — when the loop gain ``|z [D_N⁻¹]_ii|`` stays below one. The expected
delay: the phase delay of the compensated channel, at the critical
frequency (at the whole structure's first mode when there is none),
measured on the virtual set-up with the specimen on (:func:`.identify.rig_run`).
"""

from __future__ import annotations

import math
import warnings
from typing import Optional

import numpy as np

from vlab.params import ParamSet

__all__ = ["interface_problem", "stability", "STABILITY_S"]

#: the delay measurement: length (s), the target's band (Hz), adaptation skipped (s); RMS as
#: the identification's
STABILITY_S = 16.384
STABILITY_BAND_HZ = (0.3, 15.0)
STABILITY_SKIP_S = 2.0


def interface_problem(lab, p: ParamSet):
    """``(M_N, C_N, K_N, i, z)`` of the lab's loop (module docstring), or None without one.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet

    Returns
    -------
    tuple or None
        ``N``'s matrices (kg, N·s/m, N/m), the interface DOF (0-based) and
        ``z(s)`` (callable of complex ``s``, rad/s; N/m).
    """
    from .specimen import linear_specimen
    cfg = lab.cfg
    sub = cfg.substructure
    if sub is None:
        return None
    whole = lab.whole_structure(p)
    if cfg.partition == "table":
        Mn, Cn, Kn = (np.asarray(a, float) for a in (sub.M, sub.C, sub.K))
        i = int(cfg.dof)
    else:
        Mn, Cn, Kn = linear_specimen(cfg, p)
        i = len(cfg.joints) - 1
    n = Mn.shape[0]
    M, C, K = (np.asarray(a, float) for a in (whole.M, whole.C, whole.K))
    dn = (Mn[i, i], Cn[i, i], Kn[i, i])

    def z(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        D = (M[None] * s[:, None, None] + C[None]) * s[:, None, None] + K[None]
        x = np.linalg.solve(D[:, n:, n:], D[:, n:, i:i + 1])[..., 0]
        schur = D[:, i, i] - np.einsum("fr,fr->f", D[:, i, n:], x)
        return schur - ((dn[0] * s + dn[1]) * s + dn[2])

    return Mn, Cn, Kn, i, z


def _expected(lab, p: ParamSet, comp, name: str, f_hz: float, seed: int) -> dict:
    """Delay figures of the compensated channel the loop delays (table or force), specimen on."""
    from vlab import identification as ident
    from vlab.planning import loop_delay_figures

    from .identify import IDENT_FORCE_RMS, IDENT_TABLE_RMS_M, rig_run
    from .specimen import actuator_specs
    dt, _ = lab.loop_steps(p)
    n = int(round(STABILITY_S / dt))
    use = None if name == "none" else comp
    if lab.force_channel:
        cap = actuator_specs(lab.cfg, p)[1].force_capacity_n
        target = ident.band_limited_noise(n, dt, STABILITY_BAND_HZ[1], rms=IDENT_FORCE_RMS * cap,
                                          f_lo=STABILITY_BAND_HZ[0], seed=seed)
        if use is not None:
            use.reset(lab.force_plant(p))
        y = rig_run(lab, p, np.zeros(n), target, seed + 1, force_compensator=use)[:, 2]
    else:
        target = ident.band_limited_noise(n, dt, STABILITY_BAND_HZ[1], rms=IDENT_TABLE_RMS_M,
                                          f_lo=STABILITY_BAND_HZ[0], seed=seed)
        if use is not None:
            use.reset(lab.table_plant(p))
        y = rig_run(lab, p, target, None, seed + 1, table_compensator=use)[:, 0]
    return loop_delay_figures(target, y, dt, f_hz, skip_s=STABILITY_SKIP_S)


def stability(lab, p: ParamSet, compensator=None, seed: Optional[int] = None,
              n_samples: int = 200, scheduler: Optional[str] = None) -> dict:
    """Delay stability of the lab's partition with its loading system (module docstring).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    compensator : str, object or None
        The delayed channel's compensator (default: the lab's).
    seed : int, optional
        Seed of the delay measurement's target (sensor noise ``seed + 1``); 21 by default.
    n_samples, scheduler
        Unused: a lab file declares no parameter uncertainty (``monte_carlo`` is None).

    Returns
    -------
    dict
        See :func:`vlab.planning.stability_lab`; ``critical_delay_ms`` is
        ``inf`` (``null`` in JSON) with ``stable_for_any_delay`` when no
        delay destabilises the partition.
    """
    from vlab.planning import compensator_factory, delay_verdict
    from vlab.stability import critical_delay_interface, loop_gain
    cfg = lab.cfg
    comp = compensator_factory(lab.preset, compensator)()
    name = getattr(comp, "name", type(comp).__name__)
    s = 21 if seed is None else int(seed)
    prob = interface_problem(lab, p)
    channel = lab.force_channel or "table"
    note = ""
    if prob is None:
        tau, f_cr, peak = math.inf, math.nan, 0.0
        analysis = ("conventional shake-table test (no [substructure]): nothing measured is fed "
                    "back, so a delay of the table only shifts the test in time")
    else:
        Mn, Cn, Kn, i, z = prob
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            tau, f_cr = critical_delay_interface(Mn, Cn, Kn, i, z)
        note = "; ".join(str(w.message) for w in caught if issubclass(w.category, RuntimeWarning))
        w_max = max(200.0, 2.0 * float(lab.modes_hz(p)[-1]))
        peak = float(np.max(np.abs(loop_gain(Mn, Cn, Kn, i, z, np.geomspace(0.05, w_max, 4000)))))
        if cfg.partition == "table":
            analysis = (f"displacement partition on the table: D_s(s) + z(s) e^(-s tau) at the "
                        f"support's DOF {i + 1}, D_s the computed support, z the specimen's base "
                        "force (storeys and base plate) per unit table displacement, the Schur "
                        "complement of the whole structure (vlab.stability.critical_delay_interface)")
        else:
            analysis = (f"force-based partition: D_p(s) + e^(-s tau) Q(s) at floor {i + 1}, D_p "
                        f"the physical storeys on an ideal table, Q the computed storeys' force "
                        f"per unit displacement of floor {i + 1} (driven by its acceleration), "
                        "the Schur complement of the whole structure "
                        "(vlab.stability.critical_delay_interface)")
    finite = math.isfinite(tau)
    f_read = f_cr if finite else float(lab.modes_hz(p)[0])
    fig = _expected(lab, p, comp, name, f_read, s)
    assumptions = ("linearised specimen (the MJCF's joint-space mass, springs and dampers at rest), "
                   "the nominal lab-file parameters; one pure delay on the "
                   + ("force actuator, the table ideal" if lab.force_channel else "table")
                   + "; the expected delay measured on the realistic loading system with the "
                   f"compensator '{name}' (specimen on)")
    out = {"lab": lab.preset.id, "analysis": analysis, "assumptions": assumptions,
           "compensator": name, "channel": channel}
    if finite:
        out.update(delay_verdict(tau, f_cr, fig, f"{channel} loop"))
        out["stable"] = out["stable"] and not note
    else:
        expected = fig["phase_delay_at_critical_s"]
        out.update({
            "critical_delay_ms": math.inf, "critical_frequency_hz": math.nan,
            "expected_delay_ms": 1e3 * expected,
            "expected_delay_definition": (f"phase delay of the compensated {channel} loop at the "
                                          f"whole structure's first mode, {f_read:.3g} Hz, "
                                          "measured on the virtual set-up"),
            "expected_delay_xcorr_ms": 1e3 * fig["xcorr_delay_s"],
            "stable": not note, "margin_ms": math.inf, "delay_ratio": 0.0})
    out["peak_loop_gain"] = peak
    out["stable_for_any_delay"] = bool(not finite and not note)
    if out["stable_for_any_delay"]:
        out["critical_delay_note"] = (
            "no delay destabilises the partition: " + (
                "nothing is fed back (no computed part)" if prob is None else
                f"the loop gain peaks at {peak:.3g} < 1"))
    if note:
        out["note"] = note
    out["monte_carlo"] = None
    out["monte_carlo_note"] = "a shake-table lab file declares no parameter uncertainty"
    return out
