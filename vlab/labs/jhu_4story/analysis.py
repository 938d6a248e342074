"""jhu-4story's own analysis on its shake-table lab file (seed 001, Stehman & Nakata 2014).

The rig is a lab file of the shake-table kind (``partition.type = "force"``,
the force channel under ``controller = "loop-shaping"``: C_f + C_D designed at
commissioning, :mod:`vlab.labs.shake_table.loop_shaping`). What the seed adds
is here, as :class:`JhuAnalysis` (``[lab] analysis``, the kind's
:class:`~vlab.labs.shake_table.seed.SeedAnalysis` hooks):

* the report: no ``structure`` or ``table`` section (the preset's report has
  the force loop's design and the table's controller only);
* ``identify``: the closed force loop (force command → load cell) with the
  table held at rest, 40 s of band-limited noise (:func:`identify`);
* ``stability``: the force-based partition's critical delay, the expected
  delay measured on the virtual set-up, and the margin with the identified
  force loop (:func:`stability`, the characteristic equation below);
* ``plan``: the table carries the platform, storey 1 and the ram; the force
  actuator holds the first computed storey's force (:func:`plan_demands`);
* the interaction step test of the seed's Fig. 3 (:func:`interaction_step_test`).

The stability analysis. Storey 1 is physical, ``D_p(s) = m s² + c s + k``
relative to the (ideal) table; the computed storeys ``D_c(s) = M_c s² + C_c s
+ K_c``, relative to floor 1, are driven by floor 1's absolute acceleration and
return the first computed storey's force ``f = (k + c s) y_1``. Eliminating
``y`` in free vibration, ``f = −Q(s) x_1`` with

    Q(s) = s² (k + c s) [D_c(s)⁻¹ M_c ι]_1,

and a delay τ of the force actuator gives the characteristic equation

    D_p(s) + e^{−sτ} G_f(s) Q(s) = 0

(``G_f`` the closed force loop, 1 for an ideal actuator). At τ = 0 and
``G_f = 1`` it is the whole 4-storey building's. This is the single-interface
form of :func:`vlab.stability.critical_delay_interface` with the storey as
the "numerical" part and ``Q`` (``G_f Q``) as a callable impedance; the
acceleration feedback has no delay (accelerometer), the table is taken as
ideal and the control–structure interaction the decoupling controller removes
is ignored.
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple, Optional

import numpy as np

from vlab.controllers.base import Compensator, PlantModel
from vlab.labs.shake_table.seed import SeedAnalysis
from vlab.params import ParamSet

__all__ = ["JhuAnalysis", "force_loop_run", "identify", "interface_impedance", "stability",
           "plan_demands", "InteractionStep", "interaction_step_test"]

IDENTIFY_ASSUMPTIONS = ("the physical storey on the table (the specimen on), the table servo "
                        "holding the table at rest, the force actuator under its designed force "
                        "controller C_f and decoupling C_D, sensor noise, no compensator; H1 of "
                        "force command -> load cell")
STABILITY_ASSUMPTIONS = ("linear force-based partition: the physical storey (linearised from its "
                         "MJCF) against the computed storeys, one pure delay on the interface "
                         "force, the table ideal (the control-structure interaction the "
                         "decoupling controller removes is ignored), nominal parameters; the "
                         "expected delay measured on the virtual set-up with the compensator "
                         "'{}'; delay_margin_with_plant_ms with the identified force loop")
PLAN_ASSUMPTIONS = ("the reference simulation (the whole 4-storey building, linear) with an "
                    "ideal table and force actuator along it: the force target is the first "
                    "computed storey's restoring force, the table carries the platform, storey "
                    "1 and the ram; nominal parameters")

IDENTIFICATION_S = 40.0
FORCE_RMS_N = 100.0
BAND_HZ = (0.0, 50.0)
FIT_BAND_HZ = (0.5, 50.0)


class JhuAnalysis(SeedAnalysis):
    """jhu-4story's analysis (module docstring)."""

    plan_assumptions = PLAN_ASSUMPTIONS

    def run_report(self, lab, p, ideal: bool) -> dict:
        """No sections before the run (the preset's report has no ``structure``)."""
        return {}

    def loading_report(self, lab, p, ideal: bool, info: dict) -> dict:
        """The kind's sections less ``table`` (its oil column and servo crossover)."""
        return {k: v for k, v in info.items() if k != "table"}

    def identify(self, lab, p, seed=None) -> dict:
        """The closed force loop with the specimen (:func:`identify`)."""
        return identify(lab, p, seed)

    def stability(self, lab, p, compensator=None, seed=None, n_samples: int = 200,
                  scheduler=None) -> dict:
        """The force-based partition's delay stability (:func:`stability`)."""
        return stability(lab, p, compensator, seed)

    def plan_demands(self, lab, p, ground: np.ndarray, dt: float):
        """The table and force actuator's demands (:func:`plan_demands`)."""
        return plan_demands(lab, p, ground, dt)


def _loading(lab, p: ParamSet, n: int, compensator, rng):
    from vlab.labs.shake_table.loading import TableLoading
    return TableLoading(lab, p, None, np.zeros(n + 1), None, compensator, n, rng)


def force_loop_run(lab, p: ParamSet, target: np.ndarray, compensator=None,
                   seed: int = 1) -> np.ndarray:
    """The force loop (the table held at rest) on a force target; the load cell, N.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    target : ndarray
        Force target per loop step, N.
    compensator : Compensator, optional
        On the force command (reset on the lab's force plant); None: the target itself.
    seed : int
        Sensor noise.
    """
    dt, _ = lab.loop_steps(p)
    n = len(target)
    if compensator is None:
        compensator = Compensator()
        compensator.reset(PlantModel(dt=dt))
    else:
        compensator.reset(lab.force_plant(p))
    loading = _loading(lab, p, n, compensator, np.random.default_rng(seed))
    loading.disp_ref = np.zeros(n + 1)
    loading.vel_ref = np.zeros(n + 1)
    targets = np.zeros(2)
    out = np.empty(n)
    for k in range(n):
        targets[1] = target[k]
        loading.drive(k, (k + 1) * dt, targets)
        loading.specimen.advance()
        loading.measure(k)
        out[k] = loading.sig[3]
    return out


def identify(lab, p: ParamSet, seed: Optional[int] = None) -> dict:
    """Identify the closed force loop (force command → load cell) with the specimen on.

    The force actuator under its designed C_f + C_D, the table servo holding
    the table at rest, band-limited white noise (0–50 Hz, 100 N RMS, 40 s) on
    the force command; H1 at 0.25 Hz resolution; a rational fit of degrees
    2/4 over 0.5–50 Hz (2/2, then 0/2 if that fails).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    seed : int, optional
        Seed of the excitation (sensor noise ``seed + 1``); 12345 by default.
    """
    from vlab import identification as ident
    dt, _ = lab.loop_steps(p)
    s = 12345 if seed is None else int(seed)
    n = int(round(IDENTIFICATION_S / dt))
    f_hi = min(BAND_HZ[1], 0.45 / dt)
    r = ident.band_limited_noise(n, dt, f_hi, rms=FORCE_RMS_N, seed=s)
    fm = force_loop_run(lab, p, r, None, s + 1)
    nper = int(2 ** round(math.log2(4.0 / dt)))
    frf = ident.h1_frf(r, fm, dt, nperseg=nper, fmax=min(100.0, 0.45 / dt))
    lo, hi = FIT_BAND_HZ[0], min(FIT_BAND_HZ[1], 0.9 * f_hi)
    tf, err = ident.best_fit(frf, ((2, 4), (2, 2), (0, 2)), lo, hi, 5.0)
    delay = ident.coherence_weighted_delay(frf)
    return {"frf": frf, "model": tf, "delay_s": delay,
            "equivalent_delay_s": ident.equivalent_delay(frf, 0.5, 10.0),
            "fit_error_pct": err, "fit_band_hz": [lo, hi], "channel": lab.force_channel,
            "input": "force command f_c, N", "output": "load-cell force f_m, N",
            "excitation": {"kind": "band-limited white noise", "band_hz": [0.0, f_hi],
                           "rms_n": FORCE_RMS_N, "duration_s": IDENTIFICATION_S, "seed": s},
            "assumptions": IDENTIFY_ASSUMPTIONS + f"; fit band {lo:g}-{hi:g} Hz"}


def _physical_storey(lab, p: ParamSet) -> tuple[float, float, float]:
    """Mass, damping, stiffness of the physical storey, from the MJCF (kg, N·s/m, N/m)."""
    from vlab.labs.shake_table.specimen import linear_specimen
    M, C, K = linear_specimen(lab.cfg, p)
    return float(M[0, 0]), float(C[0, 0]), float(K[0, 0])


def interface_impedance(lab):
    """``Q(s)``: the computed storeys seen from floor 1 through the force (module docstring).

    ``f = −Q(s) x_1`` with ``Q(s) = s² (k + c s) [D_c(s)⁻¹ M_c ι]_1``, ``k``,
    ``c`` the first computed storey's.

    Parameters
    ----------
    lab : ShakeTableLab
    """
    sub = lab.cfg.substructure
    k, c = float(lab.cfg.storey_k[0]), float(lab.cfg.storey_c[0])
    M, C, K = sub.M, sub.C, sub.K
    nc = M.shape[0]
    b = M @ sub.iota

    def q(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        D = (M[None] * s[:, None, None] + C[None]) * s[:, None, None] + K[None]
        y = np.linalg.solve(D, np.broadcast_to(b, (s.size, nc))[..., None])[:, 0, 0]
        return (k + c * s) * s * s * y

    return q


def stability(lab, p: ParamSet, compensator=None, seed: Optional[int] = None) -> dict:
    """Delay stability of the force-based partition (the module docstring's equation).

    Critical delay of ``D_p + e^{−sτ} Q = 0`` (an ideal force actuator with a
    pure delay); the expected delay is the phase delay, at the critical
    frequency, of the force loop with the chosen compensator, measured on the
    virtual set-up (force target: band-limited noise 0.3–15 Hz, 100 N RMS,
    30 s). With the identified closed force loop ``G_f`` (no compensator) the
    margin is also checked directly: the extra pure delay that
    ``D_p + e^{−sτ} G_f Q = 0`` tolerates (``delay_margin_with_plant_ms``).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    compensator : str, Compensator or None
        Force-channel compensator (default: the preset's).
    seed : int, optional
        Seed of the measurement's excitation.
    """
    from vlab import identification as ident
    from vlab.planning import compensator_factory, delay_verdict, loop_delay_figures
    from vlab.stability import critical_delay_interface
    comp = compensator_factory(lab.preset, compensator)()
    name = getattr(comp, "name", type(comp).__name__)
    m, c, k = _physical_storey(lab, p)
    q = interface_impedance(lab)
    tau, f_cr = critical_delay_interface([[m]], [[c]], [[k]], 0, q)
    dt, _ = lab.loop_steps(p)
    s = 21 if seed is None else int(seed)
    n = int(round(30.0 / dt))
    target = ident.band_limited_noise(n, dt, 15.0, rms=FORCE_RMS_N, f_lo=0.3, seed=s)
    measured = force_loop_run(lab, p, target, None if name == "none" else comp, s + 1)
    fig = loop_delay_figures(target, measured, dt, f_cr, skip_s=2.0)
    gf = identify(lab, p, None)["model"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        extra, _ = critical_delay_interface(
            [[m]], [[c]], [[k]], 0,
            lambda sv: q(sv) * ident._evaluate(gf, np.imag(sv) / (2 * np.pi)))
    unstable0 = any("unstable root" in str(w.message) for w in caught)
    return {
        "lab": lab.preset.id,
        "analysis": "force-based partition: D_p(s) + e^{-s tau} G_f(s) Q(s) = 0, D_p the "
                    "physical storey, Q(s) = s^2 (k + c s) [D_c^-1 M_c iota]_1 the computed "
                    "storeys driven by floor 1's acceleration; pure delay on the interface "
                    "force (vlab.stability.critical_delay_interface, callable impedance)",
        "assumptions": STABILITY_ASSUMPTIONS.format(name),
        "compensator": name,
        **delay_verdict(tau, f_cr, fig, "force loop"),
        "delay_margin_with_plant_ms": 0.0 if unstable0 else 1e3 * extra,
        "stable_with_plant_model": not unstable0,
        "plant_model": "closed force loop identified on the virtual set-up (uncompensated)",
        "monte_carlo": None,
        "monte_carlo_note": f"{lab.preset.id} declares no parameter uncertainty",
    }


def plan_demands(lab, p: ParamSet, ground: np.ndarray, dt: float):
    """The table's and force actuator's demands for ``vlab plan``.

    The whole building's exact response; the force actuator holds the first
    computed storey's force plus the ram's inertia; the table carries the
    platform (its rollers' damping), the storey and the ram, less that force.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    ground : ndarray
        Ground acceleration at the loop rate, m/s².
    dt : float
        Control step, s.
    """
    from vlab.demand_plan import Demand, actuator_demands
    from vlab.hybrid.reference import simulate_linear
    from vlab.labs.shake_table.specimen import actuator_specs, build_physical, rigid_masses
    from vlab.loading.table import displacement_reference
    cfg = lab.cfg
    x, v, a_abs = simulate_linear(lab.whole_structure(p), ground, dt)
    xt, vt, at = displacement_reference(ground, dt, p["table.highpass_hz"])
    k, c = float(cfg.storey_k[0]), float(cfg.storey_c[0])
    f = k * (x[:, 1] - x[:, 0]) + c * (v[:, 1] - v[:, 0])      # the force actuator's target
    a1 = a_abs[:, 0]
    model = build_physical(cfg, p).compile()
    c_roll = float(model.dof_damping[model.joint(cfg.table["joint"]).dofadr[0]])
    m_p = rigid_masses(cfg, p)[0]
    m_1 = _physical_storey(lab, p)[0]
    ram = cfg.channel["ram_joint"]
    m_ram = float(model.body_subtreemass[model.jnt_bodyid[model.joint(ram).id]]) if ram else 0.0
    table, force = actuator_specs(cfg, p)
    ch = lab.force_channel
    # the table carries the platform, storey 1 and the ram; the force actuator holds f
    f_table = m_p * at + c_roll * vt + m_1 * a1 - f
    f_force = f + m_ram * a1

    def demands(scale: float) -> list[Demand]:
        return (actuator_demands("table", table, scale * xt, scale * vt, scale * f_table)
                + actuator_demands(ch, force, scale * (xt + x[:, 0]), scale * (vt + v[:, 0]),
                                   scale * f_force))
    return demands, False


class InteractionStep(NamedTuple):
    """Result of :func:`interaction_step_test` (forces after the step, N)."""

    peak_measured_n: float
    peak_physical_n: float
    measured_n: np.ndarray
    physical_n: np.ndarray


def interaction_step_test(lab, p: ParamSet, decoupling: bool, step_m: float = 0.005,
                          duration_s: float = 1.0, control: str = "pid") -> InteractionStep:
    """Seed 001, Fig. 3: a table displacement step with a zero force reference.

    The force actuator should hold zero force while the table moves the
    specimen under it; the decoupling controller C_D removes most of the
    disturbance. The step is taken at t = 0.1 s.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    decoupling : bool
        With or without C_D.
    step_m : float
        Table displacement step, m.
    duration_s : float
        Length of the test, s.
    control : {"pid", "tvc"}
        The table's controller: the seed's PID servo (its test), or the lab's
        TVC (with ``p``'s tuning; the step has no velocity or acceleration
        reference, so its feed-forward is idle). C_D acts on the table valve's
        signal, whichever controller makes it.

    Returns
    -------
    InteractionStep
        The load-cell force as measured (with the sensor's noise: its peak
        has a floor of about three noise RMS) and the physical force in the
        load cell, from the step on, with their peaks.
    """
    dt, _ = lab.loop_steps(p)
    n = int(round(duration_s / dt))
    ch = lab.force_channel
    q = ParamSet(lab.PARAMS, {**p.values, f"{ch}.decoupling": decoupling, "table.control": control})
    comp = Compensator()
    comp.reset(PlantModel(dt=dt))
    loading = _loading(lab, q, n, comp, np.random.default_rng(0))
    start = int(round(0.1 / dt))
    loading.disp_ref[:] = np.where(np.arange(n + 1) >= start, step_m, 0.0)
    loading.vel_ref[:] = 0.0
    targets = np.zeros(2)
    measured, physical = np.zeros(n), np.zeros(n)
    true_values, i_cell = loading.sensors.true_values, loading.sensors.index(f"{ch}.load_cell")
    for k in range(n):
        loading.drive(k, (k + 1) * dt, targets)
        loading.specimen.advance()
        loading.measure(k)
        measured[k] = loading.sig[3]
        physical[k] = true_values[i_cell]
    measured, physical = measured[start:], physical[start:]
    return InteractionStep(float(np.max(np.abs(measured))), float(np.max(np.abs(physical))),
                           measured, physical)
