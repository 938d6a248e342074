"""ub-3story before lab time: the demands ``vlab plan`` predicts from the reference simulation.

From the exact response of the whole shear building to the test's motion
(the record high-passed at ``table.highpass_hz``, :func:`.structure.test_motion`)
the unified partition's targets follow in closed form
(:mod:`vlab.hybrid.unified`), with ``ü1`` the absolute acceleration of
floor 1, ``x21`` the drift of the experimental storey and ``f_t`` the force
of the storey above it:

* table: ``u_T = α_l (u_g + x1) + (α_p / m^p) Σ_top m_j (u_g + x_j)``
  (its second derivative is ``ü_T = α_l ü1 − α_p f_t / m^p``); the table
  actuator pushes the platform (``m_T ü_T``), the rollers (``c_T u̇_T``)
  and the storey's shear back (``− (k2 x21 + c2 ẋ21)``);
* actuator: the force target
  ``f_a = −(1 − α_l) m^p ü1 − m^v ü2 + (1 − α_p) f_t``; its piston follows
  the floor's absolute position plus the load cell's (or series spring's)
  extension ``f_a / k_c``, and pushes the ram (``m_r`` times the floor's
  acceleration) besides ``f_a``.

Assumptions (stated in the plan): ideal tracking — the built floor moves as
the whole structure's floor 2, the loading system adds no error — nominal
parameters, the full top model (no missing mass).
"""

from __future__ import annotations

import math
import warnings
from typing import Optional

import numpy as np

from vlab.demand_plan import Demand, actuator_demands

__all__ = ["plan_demands", "target_histories", "identify", "rig_frf", "identification_spectra",
           "specimen_load", "specimen_loads",
           "critical_delay_scale", "splitting_region", "format_splitting_region", "stability",
           "PLAN_ASSUMPTIONS"]

class _Rigs:
    """ub-3story's figures from its lab file (the shake-table kind's unified partition)."""

    def __init__(self, lab):
        self.lab = lab
        self.N_BASE = lab.cfg.unified["base_storeys"]

    def test_motion(self, p, ground):
        """The record high-passed at ``table.highpass_hz``: ``(u_g, v_g, a_g)``."""
        from vlab.loading.table import displacement_reference
        return displacement_reference(np.asarray(ground, float), self.lab.loop_steps(p)[0],
                                      p["table.highpass_hz"])

    def three_way(self, p):
        from vlab.labs.shake_table.unified import three_way
        return three_way(self.lab, p)

    def whole_structure(self, p):
        return self.three_way(p).whole

    def split(self, p):
        from vlab.labs.shake_table.unified import split
        return split(p)

    def top_model(self, p):
        from vlab.hybrid.unified import reduce_top
        kind, top = p["partition.top_model"], self.three_way(p).top
        return reduce_top(top, kind, None if kind == "full"
                          else min(int(p["partition.top_reduced_dofs"]), top.n_dof))

    def storey(self, p):
        """``(m_b, k2, c2)``: the built floor's mass and the storey as the specimen file says."""
        from vlab.labs.shake_table.unified import storey
        m, c, k = storey(self.lab, p)
        return m, k, c

    def experimental_storey(self, p):
        return self.storey(p)[1:]

    def built_mass(self, p):
        return self.storey(p)[0]

    def build_physical(self, p):
        return self.lab.build_physical(p)

    def loop_steps(self, p):
        return self.lab.loop_steps(p)

    def actuator_specs(self, p):
        from vlab.labs.shake_table.specimen import actuator_specs
        return actuator_specs(self.lab.cfg, p)

    def platform_mass(self, p):
        from vlab.labs.shake_table.specimen import rigid_masses
        return rigid_masses(self.lab.cfg, p)[0]

    def coupling_stiffness(self, p):
        """The series spring's (or load cell's) stiffness: the load cell's scale, N/m."""
        return abs(float(self.lab.cfg.channel["load_cell_scale"]))

    def ram_mass(self, p):
        """The mass on the load cell's (series spring's) joint: the actuator's ram, kg."""
        model = self.build_physical(p).compile()
        s = model.sensor(self.lab.cfg.channel["load_cell"]).id
        return float(model.body_subtreemass[model.jnt_bodyid[model.sensor_objid[s]]])

    def channel_delays(self, p):
        from .seed_analysis import channel_delays
        return channel_delays(self.lab, p)


def _with(p, **values):
    """``p`` with more parameters set (``partition.alpha_m`` … as ``alpha_m=…``)."""
    from vlab.params import ParamSet
    return ParamSet(list(p.declared.values()),
                    {**p.changed(), **{f"partition.{k}": v for k, v in values.items()}})


PLAN_ASSUMPTIONS = ("reference: the whole shear building under the test's motion (the record "
                    "high-passed at table.highpass_hz); ideal tracking (the built floor moves as "
                    "the whole structure's floor 2); the unified partition's targets in closed "
                    "form; nominal parameters")


def target_histories(lab, p, ground: np.ndarray, dt: float) -> dict:
    """The table's and the actuator's motion and force histories from the reference.

    Parameters
    ----------
    p : ParamSet
    ground : ndarray
        The applied ground acceleration at the loop rate, m/s² (the raw record:
        the high-pass is applied here, as the test does).
    dt : float
        Control step, s.

    Returns
    -------
    dict
        ``table_disp``, ``table_vel``, ``table_acc``, ``table_force``,
        ``actuator_disp``, ``actuator_vel``, ``actuator_force`` (piston),
        ``force_target`` (``f_a``), ``drift`` (m, m/s, m/s², N).
    """
    from vlab.hybrid.reference import simulate_linear
    ub = _Rigs(lab)
    u_g, v_g, a_g = ub.test_motion(p, ground)
    parts = ub.three_way(p)
    whole = ub.whole_structure(p)
    x, v, a_abs = simulate_linear(whole, a_g, dt)
    e = ub.N_BASE                                    # the experimental floor's index
    x1, v1, a1 = x[:, e - 1], v[:, e - 1], a_abs[:, e - 1]
    x21, v21 = x[:, e] - x1, v[:, e] - v1
    a2 = a_abs[:, e]
    k2, c2 = ub.experimental_storey(p)
    k3, c3 = -float(whole.K[e, e + 1]), -float(whole.C[e, e + 1])     # the storey above (shear chain)
    f_t = k3 * (x[:, e + 1] - x[:, e]) + c3 * (v[:, e + 1] - v[:, e])
    sp = ub.split(p)
    m_p, m_v = sp.masses(parts.mass)
    m_top = np.diag(whole.M)[e + 1:]
    # the table's displacement reference (drift-free, as the partition builds it)
    u_t = sp.alpha_l * (u_g + x1) + sp.alpha_p / m_p * ((u_g[:, None] + x[:, e + 1:]) @ m_top)
    v_t = sp.alpha_l * (v_g + v1) + sp.alpha_p / m_p * ((v_g[:, None] + v[:, e + 1:]) @ m_top)
    a_t = sp.alpha_l * a1 - sp.alpha_p * f_t / m_p
    f_a = -(1.0 - sp.alpha_l) * m_p * a1 - m_v * a2 + (1.0 - sp.alpha_p) * f_t
    model = ub.build_physical(p).compile()
    c_roll = float(model.dof_damping[model.joint(lab.cfg.table["joint"]).dofadr[0]])
    shear = k2 * x21 + c2 * v21
    f_table = ub.platform_mass(p) * a_t + c_roll * v_t - shear
    k_c = ub.coupling_stiffness(p)
    x_a = u_t + x21 + f_a / k_c
    v_a = np.gradient(x_a, dt)
    f_piston = f_a + ub.ram_mass(p) * np.gradient(v_a, dt)
    return {"table_disp": u_t, "table_vel": v_t, "table_acc": a_t, "table_force": f_table,
            "actuator_disp": x_a, "actuator_vel": v_a, "actuator_force": f_piston,
            "force_target": f_a, "drift": x21}


def plan_demands(lab, p, ground: np.ndarray, dt: float):
    """ub-3story's demands for ``vlab plan`` (:meth:`vlab.labs.kind.LabKind.plan_demands`).

    Linear: the responses scale with the motion (one reference simulation).
    """
    ub = _Rigs(lab)
    h = target_histories(lab, p, ground, dt)
    table, act = ub.actuator_specs(p)

    def demands(scale: float) -> list[Demand]:
        return (actuator_demands("table", table, scale * h["table_disp"], scale * h["table_vel"],
                                 scale * h["table_force"])
                + actuator_demands("actuator", act, scale * h["actuator_disp"],
                                   scale * h["actuator_vel"], scale * h["actuator_force"]))
    return demands, False


# ---------------------------------------------------------------------------------- identify
#: identification: length of the commissioning run (s), its Welch segments (s), the band the
#: lab uses (Hz: the excitation's 0.3–12 Hz covers the structure's modes 2.2, 6.3 and 9.1 Hz)
IDENT_S = 24.0
IDENT_SEGMENT_S = 2.048
IDENT_BAND_HZ = (0.5, 10.0)
IDENT_ASSUMPTIONS = ("both channels excited at once by independent band-limited noises "
                     "(0.3-12 Hz; table 1 mm RMS, actuator 20 N RMS) with the specimen on; "
                     "H = S_ry S_ru^-1 over the 2 x 2 loop; fit band 0.5-10 Hz")


#: the identification's references: band-limited noise (4th-order Butterworth band-pass run
#: forward and back) over this band, Hz, at these RMS (table m, actuator N) — what
#: :func:`.commissioning._identification_run` draws
IDENT_NOISE_BAND_HZ = (0.3, 12.0)
IDENT_RMS = (1e-3, 20.0)


class _Rig:
    """ub-3story's loading system with the specimen on, as linear equations (:func:`rig_frf`).

    The specimen file linearised on its slide joints (:func:`vlab.linearisation.linearise`:
    the platform with the rollers' damping, the built floor on the table, the ram on its
    series-spring joint; the columns' spring–dashpot actuator added from its bias), both oil
    columns on their transmissions, both valves (spool lag, the orifice about its operating
    point), the table's PID servo (discrete PID, the backward-difference velocity and spool-lead
    feed-forward, the ΔP force through its Tustin high-pass) and the series-spring inner loop
    (``u = K_d (x_c − x_p) + k_ff Δ(LP x_c)/Δt + K_acc ẍ_floor − K_dp HP(F)``, ``x_c = x_floor
    + f_c/k_s``, the low-pass and high-pass by Tustin, as the controller's filters); a
    zero-order hold on the valve commands, the readings of the step's end used the next step.
    """

    def __init__(self, lab, p):
        from vlab.controllers.linear import PID
        from vlab.controllers.series_spring import SeriesSpringForceControl
        from vlab.errors import InputError
        from vlab.linearisation import actuator_moments, linearise
        ub = _Rigs(lab)
        from vlab.labs.shake_table.loading import table_servo_settings
        from vlab.labs.shake_table.unified import inner_controller
        if p["table.control"] != "pid":
            raise InputError(f"table.control={p['table.control']}: the rig's linearisation "
                             f"models the PID table servo only (allowed: pid)")
        self.inner = inner_controller(lab, p)
        if not isinstance(self.inner, SeriesSpringForceControl):
            raise InputError(f"actuator.control={p[f'{lab.force_channel}.control']}: the rig's "
                             f"linearisation models the series-spring inner loop only "
                             f"(allowed: series-spring)")
        self.dt, _ = ub.loop_steps(p)
        model = ub.build_physical(p).compile()
        joints = [model.joint(j).name for j in range(model.njnt)]
        self.M, self.C, self.K = linearise(model, joints)
        Lall = actuator_moments(model)
        col = model.actuator("columns").id
        bias = model.actuator_biasprm[col]
        lc = Lall[col]
        self.K = self.K - bias[1] * np.outer(lc, lc)
        self.C = self.C - bias[2] * np.outer(lc, lc)
        cfg = lab.cfg
        ids = [model.actuator(a).id for a in ("table", lab.force_channel)]
        self.L = Lall[ids]
        self.kh = np.array([float(model.actuator_gainprm[i, 0]) for i in ids])
        self.specs = ub.actuator_specs(p)
        cell = model.joint(int(model.sensor_objid[model.sensor(cfg.channel["load_cell"]).id])).name
        self.i_table, self.i_floor, self.i_cell = (joints.index(j) for j in
                                                   (cfg.table["joint"], cfg.joints[0], cell))
        self.k_s = ub.coupling_stiffness(p)
        st = table_servo_settings(p)
        tspec = self.specs[0]
        self.st = st
        self.k_vf = st.velocity_feedforward / tspec.velocity_capacity_m_s * tspec.voltage_limit_v
        self.pid_a = PID(st.kp, st.ki, st.kd, self.dt, limit=tspec.voltage_limit_v)._a
        self.lead = self.specs[0].valve_time_constant_s if p["table.valve_lead"] else 0.0
        self.dp_hz_a = p[f"{lab.force_channel}.dp_highpass_hz"]
        self.nv = self.M.shape[0]

    def solve(self, freq_hz, valve_gains=None) -> np.ndarray:
        """Every unknown of :func:`~vlab.linearisation.hydraulic_rig_matrix` per input, (nf, n, 2)."""
        from vlab.linearisation import hydraulic_rig_matrix
        st, dt, nv, ss = self.st, self.dt, self.nv, self.inner
        iF, iu = nv, nv + 6
        it, jf, jc = self.i_table, self.i_floor, self.i_cell
        freq = np.atleast_1d(np.asarray(freq_hz, float))
        out = np.empty((freq.size, nv + 8, 2), complex)
        w_t = 2 * math.pi * st.dp_highpass_hz
        a = self.pid_a
        for k, f in enumerate(freq):
            sk = 2j * np.pi * f
            zi = np.exp(-sk * dt)
            diff = (1.0 - zi) / dt
            sw = 2.0 / dt * (1.0 - zi) / (1.0 + zi)                 # Tustin's s
            A = hydraulic_rig_matrix(sk, (1.0 - zi) / (sk * dt), self.M, self.C, self.K, self.L,
                                     self.kh, self.specs, valve_gains)
            B = np.zeros((A.shape[0], 2), complex)
            # table: u = PID(r − x) + k_vf (v + τ_lead a)(r) − k_dp HP(F_table)
            c_pid = st.kp + st.ki * dt / (1.0 - zi) + st.kd * (1.0 - a) * diff / (1.0 - a * zi)
            A[iu, iu] = 1.0
            A[iu, it] = c_pid
            A[iu, iF] = st.dp_gain * sw / (sw + w_t)
            B[iu, 0] = c_pid + self.k_vf * diff * (1.0 + self.lead * diff)
            # actuator: u = G x_c − K_d x_p + K_acc s² x_floor − K_dp HP(F_act), x_c = x_floor + f_c/k_s
            if ss.ff_filter_hz:
                wl = 2 * math.pi * ss.ff_filter_hz
                lp = wl * wl / (sw * sw + math.sqrt(2.0) * wl * sw + wl * wl)
            else:
                lp = 1.0
            g = ss.kd + ss.kff * diff * lp
            hp = ss.k_dp * sw / (sw + 2 * math.pi * self.dp_hz_a)
            row = iu + 1
            A[row, row] = 1.0
            for j in (it, jf):
                A[row, j] += -g - ss.k_acc * sk * sk + ss.kd
            A[row, jc] += ss.kd
            A[row, iF + 1] = hp
            B[row, 1] = g / self.k_s
            out[k] = np.linalg.solve(A, B)
        return out

    def readings(self, freq_hz, w) -> np.ndarray:
        """``(nf, 3, 2)``: table LVDT (m), load cell (N), table accelerometer (m/s²) per input."""
        freq = np.asarray(freq_hz, float)
        z = np.exp(2j * np.pi * freq * self.dt)[:, None]
        s2 = (2j * np.pi * freq[:, None]) ** 2
        out = np.empty((freq.size, 3, 2), complex)
        out[:, 0] = z * w[:, self.i_table]
        out[:, 1] = z * self.k_s * w[:, self.i_cell]
        out[:, 2] = z * s2 * w[:, self.i_table]
        return out


def identification_spectra(freq_hz) -> np.ndarray:
    """The one-sided spectral densities of the identification's two references, ``(nf, 2)``.

    m²/Hz and N²/Hz: the band-pass run forward and back (``|H_bp|⁴``), scaled to
    :data:`IDENT_RMS` (the ramp of the first half second left out).

    Parameters
    ----------
    freq_hz : ndarray
        Frequencies, Hz (> 0).
    """
    from scipy import signal
    lo, hi = IDENT_NOISE_BAND_HZ
    sos = signal.butter(4, [lo, hi], btype="bandpass", fs=1000.0, output="sos")
    fine = np.linspace(0.0, 100.0, 200001)[1:]
    _, h = signal.sosfreqz(sos, worN=fine, fs=1000.0)
    total = np.sum(np.abs(h) ** 4) * (fine[1] - fine[0])
    _, h = signal.sosfreqz(sos, worN=np.asarray(freq_hz, float), fs=1000.0)
    shape = np.abs(h) ** 4 / total
    return shape[:, None] * np.asarray(IDENT_RMS) ** 2


def rig_frf(lab, p, freq_hz, operating_point: Optional[dict] = None) -> np.ndarray:
    """ub-3story's loading system linearised at the identification's operating point.

    Every reference → reading pair of :func:`identify` (inputs: the table's displacement
    reference, the actuator's force reference; outputs: the table LVDT, the load cell, the
    table accelerometer), in its alignment (the reading at the end of the step the reference
    is due at). The valves' orifices linearised about the spool and load statistics the
    identification's own references give (:func:`vlab.linearisation.valve_operating_point`,
    the flat noises reshaped to the references' spectra, :func:`identification_spectra`).

    Parameters
    ----------
    p : ParamSet
    freq_hz : ndarray
        Frequencies, Hz (> 0).
    operating_point : dict, optional
        Filled with the operating point (``valve_gains``, ``spool_rms``,
        ``load_pressure_rms_pa``).

    Returns
    -------
    ndarray, shape (nf, 3, 2), complex
        ``H[:, output, input]``: m/m, N/m, (m/s²)/m; m/N, N/N, (m/s²)/N.
    """
    from vlab.linearisation import valve_operating_point
    rig = _Rig(lab, p)
    band = (0.02, 60.0)
    rms = np.asarray(IDENT_RMS, float)

    def shaped(grid, gains):
        # flat densities rms²/(f_hi − f_lo) reweighted to the references' own spectra
        weight = np.sqrt(identification_spectra(grid) * (band[1] - band[0]) / rms ** 2)
        return rig.solve(grid, gains) * weight[:, None, :]

    op = valve_operating_point(shaped, rig.specs, rms, band, rig.nv, points=6000)
    if operating_point is not None:
        operating_point.update(op)
    return rig.readings(freq_hz, rig.solve(freq_hz, op["valve_gains"]))


def identify(lab, p, seed: Optional[int] = None) -> dict:
    """Identify ub-3story's table and actuator loops with the specimen on (``vlab identify``).

    The commissioning run (:func:`.commissioning._identification_run`) for
    ``IDENT_S`` seconds: independent band-limited noises on the table's
    displacement reference and the actuator's force reference at once; the
    2 × 2 matrix response reference → (table LVDT, load cell)
    (:func:`vlab.identification.mimo_frf`) and reference → table
    accelerometer. The table's displacement loop is fitted by a rational
    model (2/2 over 0.5–10 Hz: the structure of
    :func:`.loading.table_closed_loop_tf`).

    Parameters
    ----------
    p : ParamSet
    seed : int, optional
        Seed of the excitation and the sensor noise (2024 by default, the commissioning's).

    Returns
    -------
    dict
        As :meth:`vlab.labs.kind.LabKind.identify`, with ``pairs`` (every
        input–output response, written as column groups of ``frf.csv``).
    """
    from vlab import identification as ident
    from .seed_analysis import identification_run
    s = 2024 if seed is None else int(seed)
    xr, xm, fr, fm, dt, am = identification_run(lab, p, IDENT_S, s, table_acc=True)
    skip = int(round(1.0 / dt))
    nper = int(round(IDENT_SEGMENT_S / dt))
    r = np.column_stack([xr, fr])[skip:]
    y = np.column_stack([xm, fm, am])[skip:]
    f, h, coh = ident.mimo_frf(r, r, y, dt, nperseg=nper)
    keep = (f > 0) & (f <= 20.0)
    f, h, coh = f[keep], h[keep], coh[keep]
    names = (("table.target", "table.disp"), ("actuator.target", "table.disp"),
             ("table.target", "actuator.force"), ("actuator.target", "actuator.force"),
             ("table.target", "table.acc"), ("actuator.target", "table.acc"))
    pairs = {}
    for k, (u, out) in enumerate(names):
        i_out, i_in = divmod(k, 2)
        pairs[f"{u}->{out}"] = ident.FrequencyResponse(f, h[:, i_out, i_in], coh[:, i_out])
    frf = pairs["table.target->table.disp"]
    lo, hi = IDENT_BAND_HZ
    tf, err = ident.best_fit(frf, ((2, 2), (1, 2), (0, 2), (1, 1), (0, 1)), lo, hi, 2.0)
    delay = ident.coherence_weighted_delay(frf)
    act = pairs["actuator.target->actuator.force"]
    return {"frf": frf, "model": tf, "delay_s": delay,
            "equivalent_delay_s": ident.equivalent_delay(frf, 0.5, 10.0),
            "fit_error_pct": err, "fit_band_hz": [lo, hi], "channel": "table",
            "input": "table displacement reference x_ref, m (actuator excited at once)",
            "output": "table LVDT, m (and the table accelerometer, m/s², in frf.csv)",
            "pairs": pairs,
            "plant": {"actuator_equivalent_delay_ms": 1e3 * ident.equivalent_delay(act, 0.5, 10.0),
                      "actuator_gain_at_1hz": float(np.interp(1.0, f, np.abs(act.H))),
                      "control": p[f"{lab.force_channel}.control"]},
            "excitation": {"kind": "band-limited white noise on both references",
                           "band_hz": [0.3, 12.0], "rms": {"table_m": 1e-3, "actuator_n": 20.0},
                           "duration_s": IDENT_S, "seed": s},
            "assumptions": IDENT_ASSUMPTIONS}


# --------------------------------------------------------------------------------- stability
STABILITY_ASSUMPTIONS = ("linear partition (the unified formulation with equilibrium virtual "
                         "inertia and displacement coupling of the top, computed parts exact in "
                         "continuous time); critical_delay_ms: the same pure delay on the "
                         "table's acceleration and the actuator's force; identified_delays and "
                         "splitting_region: the identified table and actuator delays "
                         "scaled by one factor, over a grid of alpha_m, alpha_l, alpha_p; the "
                         "built storey as the specimen file says")


def specimen_loads(lab, p, storey=None):
    """``(L_T(s), L_A(s))``: the table's and the actuator's parts of the load on the built
    storey per unit drift, N/m (:func:`specimen_load` is their sum).

    ``L_T = −m_b ü_T`` (the table's acceleration target on the built mass) and
    ``L_A = f_a`` (the actuator's force target), each per unit drift. With a
    delay ``τ_T`` on the table and ``τ_A`` on the actuator the loop closes as
    ``D_p(s) − L_T(s) e^{−sτ_T} − L_A(s) e^{−sτ_A} = 0``.

    ``storey``: ``(m_b, k2, c2)`` if already known (:func:`_storey`; they
    depend on ``alpha_m`` only, and building them compiles the specimen).
    """
    ub = _Rigs(lab)
    parts = ub.three_way(p)
    top = ub.top_model(p)
    sp = ub.split(p)
    m_p, m_v = sp.masses(parts.mass)
    m_v += top.missing_mass
    m_total = parts.mass + top.missing_mass
    m_b, k2, c2 = _storey(lab, p) if storey is None else storey
    st = top.structure
    mi = st.M @ st.iota
    kf, cf = np.asarray(top.force_stiffness, float), np.asarray(top.force_damping, float)
    base = parts.base

    def targets(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        f21 = k2 + c2 * s                                   # per unit drift
        if base is not None:
            D = (base.M[None] * s[:, None, None] + base.C[None]) * s[:, None, None] + base.K[None]
            e = np.zeros(base.n_dof)
            e[-1] = 1.0
            x1 = np.linalg.solve(D, np.broadcast_to(e, (s.size, base.n_dof))[..., None])[:, -1, 0] * f21
        else:
            x1 = np.zeros_like(s)
        a1 = s * s * x1
        x2 = x1 + 1.0
        Dt = (st.M[None] * s[:, None, None] + st.C[None]) * s[:, None, None] + st.K[None]
        xt = np.linalg.solve(Dt, np.broadcast_to(mi, (s.size, st.n_dof))[..., None])[..., 0]
        xt = -(s * s * x2)[:, None] * xt
        ft = xt @ kf + s * (xt @ cf)
        a2 = (ft - f21) / m_total
        a_t = sp.alpha_l * a1 - sp.alpha_p * ft / m_p
        f_a = -(1.0 - sp.alpha_l) * m_p * a1 - m_v * a2 + (1.0 - sp.alpha_p) * ft
        return -m_b * a_t, f_a

    return (lambda s: targets(s)[0]), (lambda s: targets(s)[1])


def _storey(lab, p):
    """``(m_b, k2, c2)``: the built mass and the experimental storey as the specimen file says."""
    return _Rigs(lab).storey(p)


def specimen_load(lab, p):
    """``L(s)``: the load the partition puts on the built storey per unit drift, N/m.

    The built storey obeys ``D_p(s) x21 = −m_b ü_T + f_a``
    (``D_p = m_b s² + c2 s + k2``, ``m_b`` the built mass); the partition
    computes ``ü_T`` and ``f_a`` from the measured shear ``f21 = (k2 + c2 s) x21``
    and drift (:mod:`vlab.hybrid.unified`): the base under the shear,
    ``x1 = [D_b⁻¹]_{ee} f21``; the top base-excited by ``x2 = x1 + x21``,
    ``x_t = −s² D_t⁻¹ M_t ι x2``, ``f_t = (K_t ι + s C_t ι)ᵀ x_t``; the
    equilibrium ``ü2 = (f_t − f21)/m_2``; then the load split. With a delay τ
    on both targets the loop closes as ``D_p(s) − L(s) e^{−sτ} = 0``.

    Returns
    -------
    callable
        ``L(s)`` for complex ``s`` (array), N/m.
    """
    l_t, l_a = specimen_loads(lab, p)
    return lambda s: l_t(s) + l_a(s)


#: frequency grid of the two-delay criterion, Hz (the storey's loop lives below 100 Hz; the
#: phase of the return difference is tracked on it)
TWO_DELAY_GRID_HZ = (0.01, 200.0, 8000)


def _unstable_roots(d_p, l_t, l_a, w, tau_t, tau_a) -> int:
    """Roots of ``D_p − L_T e^{−sτ_T} − L_A e^{−sτ_A}`` in the right half-plane.

    The argument principle on the return difference ``1 − G(jω)``,
    ``G = (L_T e^{−sτ_T} + L_A e^{−sτ_A})/D_p``: ``D_p`` and the computed
    parts in ``L`` are stable, so the unstable roots are the winding number of
    ``1 − G`` about 0 over −∞ < ω < ∞ — twice its phase change over
    ``ω ≥ 0`` (conjugate symmetry) over 2π. Valid while ``|G(j∞)| < 1``
    (checked by the caller through the zero-delay roots and the grid's end).
    """
    g = (l_t * np.exp(-1j * w * tau_t) + l_a * np.exp(-1j * w * tau_a)) / d_p
    ph = np.unwrap(np.angle(1.0 - g))
    return int(round(-(ph[-1] - ph[0]) / np.pi))


def critical_delay_scale(lab, p, tau_t: float, tau_a: float, kappa_max: float = 100.0,
                         rel_tol: float = 1e-3, storey=None):
    """The smallest factor κ on both delays at which the unified partition goes unstable.

    The table's delay ``κ τ_T`` and the actuator's ``κ τ_A`` (their ratio
    kept), :func:`specimen_loads`; the roots in the right half-plane counted
    by :func:`_unstable_roots` on a log grid of κ (the first change from
    the stable zero-delay loop), then bisected to ``rel_tol``. The frequency of
    the crossing: where the return difference ``|1 − G(jω)|`` is smallest at κ.

    Parameters
    ----------
    p : ParamSet
    tau_t, tau_a : float
        Table and actuator delays, s (≥ 0, not both 0).
    kappa_max : float
        Largest factor searched.
    storey : tuple, optional
        ``(m_b, k2, c2)`` (:func:`specimen_loads`).

    Returns
    -------
    (kappa, f_hz) : (float, float)
        ``(inf, nan)`` when no factor up to ``kappa_max`` destabilises the loop.
    """
    lo_hz, hi_hz, n = TWO_DELAY_GRID_HZ
    w = 2 * np.pi * np.geomspace(lo_hz, hi_hz, int(n))
    s = 1j * w
    storey = _storey(lab, p) if storey is None else storey
    m_b, k2, c2 = storey
    d_p = m_b * s * s + c2 * s + k2
    lt_f, la_f = specimen_loads(lab, p, storey)
    l_t, l_a = lt_f(s), la_f(s)

    def unstable(kappa):
        return _unstable_roots(d_p, l_t, l_a, w, kappa * tau_t, kappa * tau_a) > 0

    # the first change from the stable zero-delay loop on a log grid (κ steps of 1.26×), then
    # bisected: the grid resolves stability switches wider than a step
    grid = np.concatenate([[0.0], np.geomspace(1e-2, kappa_max, 41)])
    prev = 0.0
    for k in grid[1:]:
        if unstable(k):
            lo, hi = prev, k
            while hi - lo > rel_tol * hi:
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
            kappa = 0.5 * (lo + hi)
            g = (l_t * np.exp(-s * kappa * tau_t) + l_a * np.exp(-s * kappa * tau_a)) / d_p
            return float(kappa), float(w[np.argmin(np.abs(1.0 - g))] / (2 * np.pi))
        prev = k
    return float("inf"), float("nan")


#: the α grid of the stable region (vlab stability's ``splitting_region``)
REGION_ALPHA_M = (0.0, 0.25, 0.5, 0.77)
REGION_ALPHA_L = (0.0, 0.25, 0.5, 0.75, 1.0)
REGION_ALPHA_P = (0.0, 0.25, 0.5, 0.75, 1.0)


def splitting_region(lab, p, tau_t: float, tau_a: float, alpha_m=REGION_ALPHA_M,
                     alpha_l=REGION_ALPHA_L, alpha_p=REGION_ALPHA_P) -> list[dict]:
    """The critical delay factor over a grid of splitting factors, the delays ``τ_T``, ``τ_A``.

    For every ``(α_m, α_l, α_p)`` (the rest of ``p`` kept):
    :func:`critical_delay_scale` — the factor κ on the identified delays at
    which the partition goes unstable; stable at the identified delays when
    ``κ > 1``.

    Returns
    -------
    list of dict
        ``alpha_m``, ``alpha_l``, ``alpha_p``, ``critical_scale`` (inf: none up
        to 100), ``critical_frequency_hz``, ``stable`` (κ > 1).
    """
    out = []
    for am in alpha_m:
        storey = _storey(lab, _with(p, alpha_m=am))
        for al in alpha_l:
            for ap in alpha_p:
                q = _with(p, alpha_m=am, alpha_l=al, alpha_p=ap)
                k, f = critical_delay_scale(lab, q, tau_t, tau_a, storey=storey)
                out.append({"alpha_m": am, "alpha_l": al, "alpha_p": ap,
                            "critical_scale": k, "critical_frequency_hz": f,
                            "stable": bool(k > 1.0)})
    return out


def format_splitting_region(region: list[dict]) -> str:
    """The region as text: per α_m, a table of κ over α_l (rows) and α_p (columns)."""
    lines = []
    for am in sorted({r["alpha_m"] for r in region}):
        rows = [r for r in region if r["alpha_m"] == am]
        aps = sorted({r["alpha_p"] for r in rows})
        lines.append(f"alpha_m = {am:g}: critical delay factor on the identified delays "
                     "(> 1 stable; * unstable)")
        lines.append("  alpha_l \\ alpha_p " + "".join(f"{a:>8g}" for a in aps))
        for al in sorted({r["alpha_l"] for r in rows}):
            cells = []
            for ap in aps:
                r = next(x for x in rows if x["alpha_l"] == al and x["alpha_p"] == ap)
                k = r["critical_scale"]
                cells.append(f"{'inf' if not math.isfinite(k) else f'{k:.3g}'}{'' if r['stable'] else '*':1}".rjust(8))
            lines.append(f"  {al:>17g} " + "".join(cells))
    return "\n".join(lines)


def _by_alpha_m(lab, p, values=(0.0, 0.25, 0.5, 0.77, 0.9)) -> dict:
    """Critical delay (ms; inf: none) for mass splittings ``alpha_m`` (the rest of ``p`` kept)."""
    ub = _Rigs(lab)
    from vlab.stability import critical_delay_interface
    out = {}
    for a in values:
        q = _with(p, alpha_m=a)
        k2, c2 = ub.experimental_storey(q)
        L = specimen_load(lab, q)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tau, _ = critical_delay_interface([[ub.built_mass(q)]], [[c2]], [[k2]], 0,
                                              lambda s, L=L: -L(s))
        out[f"{a:g}"] = 1e3 * tau if math.isfinite(tau) else float("inf")
    return out


def stability(lab, p, compensator=None, seed: Optional[int] = None, n_samples: int = 200,
              scheduler: Optional[str] = None) -> dict:
    """Delay stability of ub-3story's unified partition (``vlab stability``).

    The critical pure delay of ``D_p(s) − L(s) e^{−sτ} = 0`` (:func:`specimen_load`;
    :func:`vlab.stability.critical_delay_interface` with the storey as the
    "numerical" part and ``−L`` as a callable impedance: a SISO phase
    crossover) for the splitting factors of ``p``; the expected delay is the
    larger of the table's and the actuator's delays identified on the virtual
    set-up (:func:`.commissioning.channel_delays`, phase slope 0.5–10 Hz),
    less what the compensator leads (a cross-compensator's or Smith
    predictor's delay). ``inf`` when no delay destabilises the partition
    (the loop gain stays below one).

    Parameters
    ----------
    p : ParamSet
    compensator : str or None
        The actuator's compensator (default: the preset's, ``none``).
    seed, n_samples, scheduler
        Unused: ub-3story declares no parameter uncertainty.

    Returns
    -------
    dict
        See :func:`vlab.planning.stability_lab`.
    """
    ub = _Rigs(lab)
    from vlab.planning import compensator_factory
    from vlab.stability import critical_delay_interface
    comp = compensator_factory(lab.preset, compensator)()
    name = getattr(comp, "name", type(comp).__name__)
    m_b = ub.built_mass(p)
    k2, c2 = ub.experimental_storey(p)
    L = specimen_load(lab, p)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tau, f_cr, crossings = critical_delay_interface([[m_b]], [[c2]], [[k2]], 0,
                                                        lambda s: -L(s), return_all=True)
    note = "; ".join(str(w.message) for w in caught if issubclass(w.category, RuntimeWarning))
    tau_t, tau_a = ub.channel_delays(p)
    expected = max(tau_t, tau_a)
    lead = 0.0
    if name in ("smith", "cross"):
        lead = expected                 # both compensate the identified delays (model-based)
    expected_c = max(expected - lead, 0.0)
    sp = ub.split(p)
    w = 2 * np.pi * np.geomspace(0.1, 200.0, 4000)
    gain = np.abs(L(1j * w) / (m_b * (1j * w) ** 2 + c2 * 1j * w + k2))
    finite = math.isfinite(tau)
    out = {
        "lab": "ub-3story",
        "analysis": "unified partition: D_p(s) - L(s) e^{-s tau} = 0, D_p the built storey, L(s) "
                    "the load the partition applies per unit drift (vlab.labs.ub_3story.planning."
                    "specimen_load); SISO phase crossover (vlab.stability.critical_delay_interface)",
        "assumptions": STABILITY_ASSUMPTIONS,
        "splitting": {"alpha_m": sp.alpha_m, "alpha_l": sp.alpha_l, "alpha_p": sp.alpha_p,
                      "kind": sp.kind},
        "compensator": name,
        "critical_delay_ms": 1e3 * tau if finite else float("inf"),
        "critical_frequency_hz": f_cr if finite else float("nan"),
        "stable_for_any_delay": bool(not finite and not note),
        "peak_loop_gain": float(np.max(gain)),
        "expected_delay_ms": 1e3 * expected_c,
        "expected_delay_definition": ("the larger of the table's and the actuator's delays "
                                      "identified on the virtual set-up (phase slope 0.5-10 Hz)"
                                      + (", led by the compensator" if lead else "")),
        "table_delay_ms": 1e3 * tau_t, "actuator_delay_ms": 1e3 * tau_a,
        "stable": bool(expected_c < tau) if not note else False,
        "margin_ms": 1e3 * (tau - expected_c) if finite else float("inf"),
        "delay_ratio": expected_c / tau if finite and tau > 0 else 0.0 if not finite else float("inf"),
        "monte_carlo": None,
        "monte_carlo_note": "ub-3story declares no parameter uncertainty",
    }
    out["critical_delay_by_alpha_m_ms"] = _by_alpha_m(lab, p)
    out["splitting_note"] = ("with the same delay on both channels and the built mass m^p, the "
                             "load on the storey is -m^p u1'' - m^v u2'' + f_t whatever alpha_l "
                             "and alpha_p: only alpha_m moves the critical delay "
                             "(critical_delay_by_alpha_m_ms, the other parameters as given); "
                             "with the identified, different delays all three do "
                             "(splitting_region)")
    kappa, f_k = critical_delay_scale(lab, p, tau_t, tau_a)
    region = splitting_region(lab, p, tau_t, tau_a)
    stable = [r for r in region if r["stable"]]
    least = min(region, key=lambda r: r["critical_scale"])
    out["identified_delays"] = {
        "table_ms": 1e3 * tau_t, "actuator_ms": 1e3 * tau_a,
        "critical_scale": kappa, "critical_frequency_hz": f_k,
        "critical_table_delay_ms": 1e3 * kappa * tau_t,
        "critical_actuator_delay_ms": 1e3 * kappa * tau_a,
        "definition": ("D_p(s) - L_T(s) e^{-s k tau_T} - L_A(s) e^{-s k tau_A} = 0: the smallest "
                       "factor k on the identified table and actuator delays (their ratio "
                       "kept) at which a root reaches the imaginary axis (argument principle on "
                       "the return difference); stable at the identified delays when k > 1")}
    out["splitting_region"] = {
        "grid": region,
        "summary": (f"{len(stable)} of {len(region)} splits stable at the identified delays "
                    f"(table {1e3 * tau_t:.3g} ms, actuator {1e3 * tau_a:.3g} ms); the least "
                    f"factor {least['critical_scale']:.3g} at alpha_m={least['alpha_m']:g}, "
                    f"alpha_l={least['alpha_l']:g}, alpha_p={least['alpha_p']:g}"),
        "table": format_splitting_region(region)}
    if note:
        out["note"] = note
    if not finite and not note:
        out["critical_delay_note"] = (f"no delay destabilises this split: the loop gain |L/D_p| "
                                      f"peaks at {out['peak_loop_gain']:.3g} < 1")
    return out
