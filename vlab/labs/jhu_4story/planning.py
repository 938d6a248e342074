"""jhu-4story before lab time: identification of the force loop and the stability prediction.

The force-based partition (seed 001). Storey 1 is physical,
``D_p(s) = m s² + c s + k`` relative to the (ideal) table; the computed
storeys ``D_c(s) = M_c s² + C_c s + K_c``, relative to floor 1, are driven by
floor 1's absolute acceleration and return the first computed storey's force
``f = (k + c s) y_1``. Eliminating ``y`` in free vibration,
``f = −Q(s) x_1`` with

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
from typing import Optional

import numpy as np

from vlab.planning import compensator_factory, delay_verdict, loop_delay_figures

__all__ = ["jhu_identify", "jhu_stability", "jhu_interface_impedance", "plan_demands",
           "force_loop_frf", "PLAN_ASSUMPTIONS"]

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


JHU_IDENTIFICATION_S = 40.0
JHU_FORCE_RMS_N = 100.0
JHU_BAND_HZ = (0.0, 50.0)
JHU_FIT_BAND_HZ = (0.5, 50.0)


def _jhu_force_loop_run(p, target: np.ndarray, compensator=None, seed: int = 1) -> np.ndarray:
    """Run jhu-4story's force loop (table held at rest) on a force target; return the load cell."""
    from vlab.controllers.base import Compensator, PlantModel
    from vlab.labs import jhu_4story as jhu
    dt, _ = jhu.loop_steps(p)
    dsg, _ = jhu.design(p)
    n = len(target)
    if compensator is None:
        compensator = Compensator()
        compensator.reset(PlantModel(dt=dt))
    else:
        compensator.reset(jhu.force_plant_model(p, dsg))
    loading = jhu.TableForceLoading(p, np.zeros(n + 1), compensator, dsg, n,
                                    np.random.default_rng(seed))
    loading.disp_ref = np.zeros(n + 1)
    loading.vel_ref = np.zeros(n + 1)
    targets = np.zeros(2)
    out = np.empty(n)
    for k in range(n):
        targets[1] = target[k]
        loading.drive(k, (k + 1) * dt, targets)
        loading.specimen.advance()
        loading.measure(k)
        out[k] = loading.f_meas
    return out


def jhu_identify(p, seed: Optional[int] = None) -> dict:
    """Identify jhu-4story's closed force loop (force command → load cell) with the specimen.

    The force actuator under its designed C_f + C_D, the table servo holding
    the table at rest, band-limited white noise (0–50 Hz, 100 N RMS, 40 s) on
    the force command; H1 at 0.25 Hz resolution; a rational fit of degrees
    2/4 over 0.5–50 Hz (2/2, then 0/2 if that fails).

    Parameters
    ----------
    p : ParamSet
    seed : int, optional
        Seed of the excitation (sensor noise ``seed + 1``); 12345 by default.

    Returns
    -------
    dict
        As :func:`vlab.labs.vrths_benchmark.identify`.
    """
    from vlab import identification as ident
    from vlab.labs import jhu_4story as jhu
    dt, _ = jhu.loop_steps(p)
    s = 12345 if seed is None else int(seed)
    n = int(round(JHU_IDENTIFICATION_S / dt))
    f_hi = min(JHU_BAND_HZ[1], 0.45 / dt)
    r = ident.band_limited_noise(n, dt, f_hi, rms=JHU_FORCE_RMS_N, seed=s)
    fm = _jhu_force_loop_run(p, r, None, s + 1)
    nper = int(2 ** round(math.log2(4.0 / dt)))
    frf = ident.h1_frf(r, fm, dt, nperseg=nper, fmax=min(100.0, 0.45 / dt))
    lo, hi = JHU_FIT_BAND_HZ[0], min(JHU_FIT_BAND_HZ[1], 0.9 * f_hi)
    tf, err = ident.best_fit(frf, ((2, 4), (2, 2), (0, 2)), lo, hi, 5.0)
    delay = ident.coherence_weighted_delay(frf)
    return {"frf": frf, "model": tf, "delay_s": delay,
            "equivalent_delay_s": ident.equivalent_delay(frf, 0.5, 10.0),
            "fit_error_pct": err, "fit_band_hz": [lo, hi], "channel": "force",
            "input": "force command f_c, N", "output": "load-cell force f_m, N",
            "excitation": {"kind": "band-limited white noise", "band_hz": [0.0, f_hi],
                           "rms_n": JHU_FORCE_RMS_N, "duration_s": JHU_IDENTIFICATION_S,
                           "seed": s},
            "assumptions": IDENTIFY_ASSUMPTIONS + f"; fit band {lo:g}-{hi:g} Hz"}


def force_loop_frf(p, freq_hz: np.ndarray) -> np.ndarray:
    """jhu-4story's closed force loop's own linearisation: force command → load cell.

    The rig as :func:`_jhu_force_loop_run` runs it (the table servo holding the
    table at rest, no compensator): the specimen file linearised over every
    joint (table, storey 1, load cell: :func:`vlab.linearisation.linearise`), both
    oil columns ``F = k_h (s_p − L q)`` on their transmissions ``L`` (the
    force actuator's tendon), each piston driven by its valve's flow (rated
    flow × spool, leakage; the pressure drop linearised at zero load) through
    the spool lag and a zero-order hold; the table's PID with the high-passed
    ΔP feedback, the force controller ``C_f`` (its Tustin discretisation) on
    the load-cell error plus the decoupling ``C_D`` of the table valve's model
    flow; the load cell read at the end of the step (the run's alignment).

    Parameters
    ----------
    p : ParamSet
        jhu-4story parameters.
    freq_hz : ndarray
        Frequencies, Hz (> 0).

    Returns
    -------
    ndarray (complex)
        N/N.
    """
    from vlab.linearisation import actuator_moments, hydraulic_rig_matrix, linearise
    from vlab.labs import jhu_4story as jhu
    from vlab.identification import _evaluate
    dt, _ = jhu.loop_steps(p)
    model = jhu.build_physical(p).compile()
    joints = [model.joint(j).name for j in range(model.njnt)]
    M, C, K = linearise(model, joints)
    L = actuator_moments(model)
    specs = jhu.actuator_specs(p)              # table, force (the order of the actuators)
    names = [model.actuator(a).name for a in range(model.nu)]
    it, jf = names.index("table"), names.index("force")
    order = [specs[0] if n == "table" else specs[1] for n in names]
    kh = np.array([float(model.actuator_gainprm[a, 0]) for a in range(model.nu)])
    qa = np.array([sp.rated_flow_m3_s / sp.piston_area_m2 for sp in order])
    tv = np.array([sp.valve_time_constant_s for sp in order])
    umax = np.array([sp.voltage_limit_v for sp in order])
    lc = [x for x in jhu.sensors(p, False) if x.name == "force.load_cell"][0]
    i_lc = int(model.jnt_dofadr[int(model.sensor_objid[model.sensor(lc.mujoco_sensor).id])])
    i_tab = joints.index("table")
    st = jhu.table_servo_settings(p)
    dsg, _ = jhu.design(p)
    nv, nu = M.shape[0], model.nu
    s = 2j * np.pi * np.asarray(freq_hz, float)
    z = np.exp(s * dt)
    s_t = (2.0 / dt) * (1.0 - 1.0 / z) / (1.0 + 1.0 / z)      # Tustin: the digital filters
    f_t = np.imag(s_t) / (2 * np.pi)                           # (s_t is imaginary)
    cf = _evaluate(dsg.cf, f_t)
    cd = _evaluate(dsg.decoupling, np.asarray(freq_hz, float)) if p["force.decoupling"] else 0 * s
    w_hp = 2 * np.pi * st.dp_highpass_hz
    hp = s_t / (s_t + w_hp)
    hold = (1.0 - 1.0 / z) / (s * dt)
    out = np.empty(s.size, complex)
    # unknowns: q (nv), F (nu), s_p (nu), x_v (nu), u (nu: table, force)
    n = nv + 4 * nu
    iq, iF, iu = 0, nv, nv + 3 * nu
    for k, sk in enumerate(s):
        A = hydraulic_rig_matrix(sk, hold[k], M, C, K, L, kh, order)
        b = np.zeros(n, complex)
        # table: u_d = −kp·x_table − k_dp·HP(F_table)  (reference at rest)
        A[iu + it, iu + it] = 1.0
        A[iu + it, iq + i_tab] = st.kp + st.ki / sk
        A[iu + it, iF + it] = st.dp_gain * hp[k]
        # force: u_f = C_f (f_c − f_m) + C_D · (model flow of u_d), f_m = scale·q_lc
        A[iu + jf, iu + jf] = 1.0
        A[iu + jf, iq + i_lc] = cf[k] * lc.scale
        A[iu + jf, iu + it] = -cd[k] * qa[it] / ((tv[it] * sk + 1.0) * umax[it])
        b[iu + jf] = cf[k]
        w = np.linalg.solve(A, b)
        out[k] = z[k] * lc.scale * w[iq + i_lc]
    return out


def jhu_interface_impedance(p):
    """``Q(s)`` of jhu-4story: the computed storeys seen from floor 1 through the force.

    ``f = −Q(s) x_1`` with ``Q(s) = s² (k + c s) [D_c(s)⁻¹ M_c ι]_1`` (module
    docstring), for the storeys above the physical one.

    Parameters
    ----------
    p : ParamSet
        jhu-4story parameters.

    Returns
    -------
    callable
        ``Q(s)`` for complex ``s`` (array), N/m.
    """
    from vlab.hybrid.structure import shear_building
    from vlab.labs import jhu_4story as jhu
    m, k, c = (p["structure.storey_mass"], p["structure.storey_stiffness"],
               p["structure.storey_damping"])
    nc = jhu.N_STOREYS - 1
    comp = shear_building([m] * nc, [k] * nc, [c] * nc)
    M, C, K = comp.M, comp.C, comp.K
    b = M @ comp.iota

    def q(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        D = (M[None] * s[:, None, None] + C[None]) * s[:, None, None] + K[None]
        y = np.linalg.solve(D, np.broadcast_to(b, (s.size, nc))[..., None])[:, 0, 0]
        return (k + c * s) * s * s * y

    return q


def jhu_stability(p, compensator=None, seed: Optional[int] = None,
                  n_samples: int = 200, scheduler: Optional[str] = None) -> dict:
    """Delay stability of jhu-4story's force-based partition (module docstring).

    Critical delay of ``D_p + e^{−sτ} Q = 0`` (an ideal force actuator with a
    pure delay); the expected delay is the phase delay, at the critical
    frequency, of the force loop with the chosen compensator, measured on the
    virtual set-up (force target: band-limited noise 0.3–15 Hz, 100 N RMS,
    30 s). With the identified closed force loop ``G_f`` (no compensator) the
    margin is also checked directly: the extra pure delay that
    ``D_p + e^{−sτ} G_f Q = 0`` tolerates (``delay_margin_with_plant_ms``).

    Parameters
    ----------
    p : ParamSet
    compensator : str, Compensator or None
        Force-channel compensator (default: the preset's).
    seed : int, optional
        Seed of the measurement's excitation.
    n_samples : int
        Unused: the preset declares no parameter uncertainty (``monte_carlo``
        is None).
    scheduler : str, optional
        Unused: there is no Monte Carlo to distribute.

    Returns
    -------
    dict
        See :func:`stability_lab`.
    """
    from vlab import identification as ident
    from vlab.labs import get_preset
    from vlab.labs import jhu_4story as jhu
    from vlab.stability import critical_delay_interface
    preset = get_preset("jhu-4story")
    comp = compensator_factory(preset, compensator)()
    name = getattr(comp, "name", type(comp).__name__)
    m, k, c = (p["structure.storey_mass"], p["structure.storey_stiffness"],
               p["structure.storey_damping"])
    q = jhu_interface_impedance(p)
    tau, f_cr = critical_delay_interface([[m]], [[c]], [[k]], 0, q)
    dt, _ = jhu.loop_steps(p)
    s = 21 if seed is None else int(seed)
    n = int(round(30.0 / dt))
    target = ident.band_limited_noise(n, dt, 15.0, rms=JHU_FORCE_RMS_N, f_lo=0.3, seed=s)
    measured = _jhu_force_loop_run(p, target, None if name == "none" else comp, s + 1)
    fig = loop_delay_figures(target, measured, dt, f_cr, skip_s=2.0)
    ident_res = jhu_identify(p, None)
    gf = ident_res["model"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        extra, _ = critical_delay_interface(
            [[m]], [[c]], [[k]], 0,
            lambda sv: q(sv) * ident._evaluate(gf, np.imag(sv) / (2 * np.pi)))
    unstable0 = any("unstable root" in str(w.message) for w in caught)
    return {
        "lab": "jhu-4story",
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
        "monte_carlo_note": "jhu-4story declares no parameter uncertainty",
    }


def plan_demands(p, ground: np.ndarray, dt: float):
    """jhu-4story's demands for ``vlab plan`` (:meth:`vlab.labs.kind.LabKind.plan_demands`)."""
    from vlab.demand_plan import Demand, actuator_demands
    from vlab.hybrid.reference import simulate_linear
    from vlab.labs import jhu_4story as jhu
    from vlab.loading.table import displacement_reference
    x, v, a_abs = simulate_linear(jhu.whole_structure(p), ground, dt)
    xt, vt, at = displacement_reference(ground, dt, p["table.highpass_hz"])
    k, c = p["structure.storey_stiffness"], p["structure.storey_damping"]
    f = k * (x[:, 1] - x[:, 0]) + c * (v[:, 1] - v[:, 0])      # the force actuator's target
    a1 = a_abs[:, 0]
    model = jhu.build_physical(p).compile()
    c_roll = float(model.dof_damping[model.joint("table").dofadr[0]])
    m_p, m_1, m_ram = p["table.platform_mass"], p["structure.storey_mass"], p["force.ram_mass"]
    table, force = jhu.actuator_specs(p)
    # the table carries the platform, storey 1 and the ram; the force actuator holds f
    f_table = m_p * at + c_roll * vt + m_1 * a1 - f
    f_force = f + m_ram * a1

    def demands(scale: float) -> list[Demand]:
        return (actuator_demands("table", table, scale * xt, scale * vt, scale * f_table)
                + actuator_demands("force", force, scale * (xt + x[:, 0]), scale * (vt + v[:, 0]),
                                   scale * f_force))
    return demands, False
