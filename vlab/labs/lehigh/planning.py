"""The Lehigh labs before lab time: the demands ``vlab plan`` predicts from the reference simulation."""

from __future__ import annotations

import math
import warnings
from typing import Optional

import numpy as np

from vlab.demand_plan import Demand, actuator_demands

__all__ = ["plan_demands", "identify", "frame_impedance", "damper_equivalent", "damper_increment",
           "damper_operating_point",
           "linearised_dampers", "critical_delay", "integrator_lag", "predicted_critical_delay",
           "stability"]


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


def damper_equivalent(lab, p, amplitude_m: float, freq_hz: float, volts: float,
                      cycles: int = 12, per_cycle: int = 256) -> tuple[float, float]:
    """Equivalent stiffness and viscous damping of one MR damper at a harmonic stroke.

    The damper model's own law (:class:`vlab.devices.mr_damper.MRDamper`, the
    lab's driver and coil; :func:`~vlab.devices.mr_damper.simulate_prescribed`)
    driven through ``x = X sin ωt`` with the command ``volts`` held, from rest,
    for ``cycles`` periods; over the last four, the first harmonic of the force
    per that of the stroke (the describing function):
    ``F₁/X₁ = k_eq + jω c_eq``.

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    amplitude_m : float
        Stroke amplitude X, m (> 0).
    freq_hz : float
        Frequency, Hz (> 0).
    volts : float
        Command held on the current driver, V.

    Returns
    -------
    (k_eq, c_eq) : tuple of float
        N/m, N·s/m.
    """
    from vlab.devices.mr_damper import simulate_prescribed
    d = lab.damper(p)
    d.reset()
    w = 2 * np.pi * freq_hz
    t = np.arange(cycles * per_cycle + 1) / (per_cycle * freq_hz)
    x, v = amplitude_m * np.sin(w * t), amplitude_m * w * np.cos(w * t)
    f, _ = simulate_prescribed(d, t, x, v, volts, substeps=4)
    sel = slice((cycles - 4) * per_cycle, cycles * per_cycle)
    e = np.exp(-1j * w * t[sel])
    h = np.sum(f[sel] * e) / np.sum(x[sel] * e)
    return float(h.real), float(h.imag / w)


def frame_impedance(lab, p, dampers=None):
    """``Z(s)``: the DBF's force per displacement at its three floors, N/m, shape ``(n, 3, 3)``.

    The Schur complement of the specimen's linearisation (floors, then bracing
    DOFs; :meth:`LehighLab.specimen_matrices`) onto the floors: the frame, the
    floors' mass and the bracing; the MR dampers removed (``dampers`` None) or
    as linear elements ``k_eq + c_eq s`` on their strokes (bracing DOF minus
    the floor below).

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    dampers : sequence of (k_eq, c_eq), optional
        One pair per damper (N/m, N·s/m; :func:`damper_equivalent`).
    """
    M, C, K = (np.array(a, float) for a in lab.specimen_matrices(p))
    nf = 3
    if dampers is not None:
        for j, fl in enumerate(lab.case.damper_floors):
            e = np.zeros(M.shape[0])
            e[nf + j] = 1.0
            if fl > 1:
                e[fl - 2] = -1.0
            k_eq, c_eq = dampers[j]
            K += k_eq * np.outer(e, e)
            C += c_eq * np.outer(e, e)

    def z(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        D = (M[None] * s[:, None, None] + C[None]) * s[:, None, None] + K[None]
        if D.shape[1] == nf:
            return D
        x = np.linalg.solve(D[:, nf:, nf:], D[:, nf:, :nf])
        return D[:, :nf, :nf] - D[:, :nf, nf:] @ x

    return z


def critical_delay(lab, p, dampers=None):
    """``(tau_s, f_cr_hz)``: the loop's critical delay, continuous time (:func:`frame_impedance`)."""
    from vlab.stability import critical_delay_interface
    ma, ca, ka = lab.analytical(p)
    return critical_delay_interface(ma, ca, ka, [0, 1, 2], frame_impedance(lab, p, dampers))


def integrator_lag(lab, p, freq_hz: float, cycles: float = 40.0) -> float:
    """The delay the discrete partition itself adds to the measured forces at ``freq_hz``, s.

    The lab's ``substructure.integrator`` at the loop step, stepped as the
    loop steps it (predict, then commit the load of the step's end), driven
    by a harmonic force on the first DBF floor; the phase of the
    displacements it predicts against the continuous-time response
    ``(K − ω²M + jωC)⁻¹`` at that frequency, as a time: ``−arg(ratio)/ω``.
    The lag is the integrator's treatment of the load (RK4 and the exact
    integrator hold it over the step: Δt/2 at low frequency; a linear hold
    or central difference: ≈ 0), so it is measured on a stable structure,
    the whole one with the dampers removed (the analytical part alone need
    not be: the 9-storey's has a negative stiffness without the frame). It
    adds to the actuators' delay in the loop, so the actuators' critical
    delay is the loop's less this lag.

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    freq_hz : float
        Frequency, Hz (the crossing's).
    cycles : float
        Periods simulated (from the continuous steady state; the last half fitted).
    """
    from vlab.hybrid.integrators import make_integrator
    dt, _ = lab.loop_steps(p)
    whole = lab.whole(p)
    ma, ca, ka = whole.M, whole.C, whole.K
    name = p["substructure.integrator"]
    opts = {"hold": "linear"} if name == "exact-linear" else {}
    integ = make_integrator("exact" if name == "exact-linear" else name, ma, ca, ka, dt, **opts)
    w = 2 * np.pi * freq_hz
    e0 = np.zeros(ma.shape[0])
    e0[0] = 1.0e3
    h = np.linalg.solve(ka - w * w * ma + 1j * w * ca, e0)     # load 1e3·sin(ωt) on floor 1
    integ.reset(x0=h.imag, v0=w * h.real, load0=np.zeros_like(e0))
    n = int(round(cycles / (freq_hz * dt)))
    t = dt * np.arange(1, n + 1)
    x = np.zeros((n, e0.size))
    for k in range(n):
        x[k] = integ.predict()
        integ.commit(e0 * math.sin(w * t[k]))
    sel = slice(n // 2, n)
    A = np.column_stack([np.cos(w * t[sel]), np.sin(w * t[sel]), np.ones(n - n // 2), t[sel]])
    a, b = np.linalg.lstsq(A, x[sel], rcond=None)[0][:2]
    x_d = b + 1j * a                         # x = Im(X e^{jωt}) = Im(X) cos + Re(X) sin
    ratio = np.vdot(h, x_d) / np.vdot(h, h)  # x_d ≈ h e^{-jωδ} on every DOF
    return float(-np.angle(ratio) / w)


def damper_operating_point(lab, record, dt: float, skip_s: float = 0.0) -> list[dict]:
    """Each damper's stroke amplitude and coil currents in a test's record.

    Parameters
    ----------
    lab : LehighLab
    record : vlab.record.Record
        A rehearsal's record (``damper{j}.stroke``, ``damper{j}.current``).
    dt : float
        Loop step, s.
    skip_s : float
        Initial part left out, s.

    Returns
    -------
    list of dict
        Per damper: ``amplitude_m`` (√2 × the stroke's RMS about its mean),
        ``currents_a`` (the means of the four quartiles of |current|: the
        levels the linearisation is averaged over; one level for a held
        current) and ``stroke`` (the history about its mean, m, at ``dt``).
    """
    k0 = int(round(skip_s / dt))
    out = []
    for j in range(1, lab.n_dampers + 1):
        x = np.asarray(record[f"damper{j}.stroke"], float)[k0:]
        i = np.sort(np.abs(np.asarray(record[f"damper{j}.current"], float)[k0:]))
        levels = [float(np.mean(q)) for q in np.array_split(i, 4) if q.size]
        if max(levels) - min(levels) < 1e-3 * max(max(levels), 1e-3):
            levels = [float(np.mean(i))]
        out.append({"amplitude_m": float(math.sqrt(2.0) * np.std(x)), "currents_a": levels,
                    "stroke": x - np.mean(x), "dt": dt})
    return out


def damper_increment(lab, p, low_amplitude_m: float, low_freq_hz: float, freq_hz: float,
                     volts: float, delta_m: float = 1.0e-5, low_cycles: int = 3,
                     per_cycle: int = 128) -> tuple[float, float]:
    """Incremental stiffness and damping of one MR damper along a large, slow stroke.

    The damper model's own law (:func:`~vlab.devices.mr_damper.simulate_prescribed`,
    the command ``volts`` held) driven through the slow stroke
    ``X_L sin ω_L t`` alone and with a small ``δ sin ωt`` added; over the
    last ``low_cycles − 1`` slow periods, the first harmonic at ω of the
    force's difference per the small stroke: ``ΔF₁/δ = k + jω c`` — the
    damper's tangent behaviour averaged along the slow cycle (a dual-input
    describing function; it yields through part of the cycle and sticks
    through the rest). With ``X_L = 0`` it is :func:`damper_equivalent` at
    the amplitude δ.

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    low_amplitude_m, low_freq_hz : float
        The slow stroke, m and Hz.
    freq_hz : float
        The crossing's frequency, Hz.
    volts : float
        Command held on the current driver, V.
    delta_m : float
        The small stroke, m (the result barely depends on it below 0.1 mm).

    Returns
    -------
    (k, c) : tuple of float
        N/m, N·s/m.
    """
    from vlab.devices.mr_damper import simulate_prescribed
    f_low = max(float(low_freq_hz), 0.05)
    duration = low_cycles / f_low
    n = int(math.ceil(duration * freq_hz * per_cycle))
    t = np.linspace(0.0, duration, n + 1)
    wl, w = 2 * np.pi * f_low, 2 * np.pi * freq_hz
    xl, vl = low_amplitude_m * np.sin(wl * t), low_amplitude_m * wl * np.cos(wl * t)
    xs, vs = delta_m * np.sin(w * t), delta_m * w * np.cos(w * t)
    d = lab.damper(p)
    d.reset()
    f_both, _ = simulate_prescribed(d, t, xl + xs, vl + vs, volts, substeps=2)
    d.reset()
    f_slow, _ = simulate_prescribed(d, t, xl, vl, volts, substeps=2)
    sel = t >= duration / low_cycles
    e = np.exp(-1j * w * t[sel])
    h = np.sum((f_both - f_slow)[sel] * e) / np.sum(xs[sel] * e)
    return float(h.real), float(h.imag / w)


def _slow_stroke(op: dict, freq_hz: float) -> tuple[float, float]:
    """The stroke below half the crossing frequency: ``(amplitude √2·RMS, m; its peak, Hz)``."""
    from scipy import signal
    x, dt = op["stroke"], op["dt"]
    if x.size < 16:
        return 0.0, 1.0
    sos = signal.butter(4, 0.5 * freq_hz, btype="low", fs=1.0 / dt, output="sos")
    xl = signal.sosfiltfilt(sos, x)
    spec = np.abs(np.fft.rfft(xl))
    fr = np.fft.rfftfreq(xl.size, dt)
    return float(math.sqrt(2.0) * np.std(xl)), float(fr[1 + np.argmax(spec[1:])])


def linearised_dampers(lab, p, operating, freq_hz: float) -> list[dict]:
    """Each damper's linear stand-in at its operating point (:func:`damper_operating_point`).

    The incremental describing function (:func:`damper_increment`) along the
    stroke's slow part (below half ``freq_hz``: its amplitude and dominant
    frequency, :func:`_slow_stroke`) at ``freq_hz``, averaged over the
    current levels (each held; the command that gives it through the
    driver's gain).

    Returns
    -------
    list of dict
        ``k_eq_n_m``, ``c_eq_n_s_m``, ``amplitude_m``, ``slow_amplitude_m``,
        ``slow_frequency_hz``, ``currents_a``.
    """
    gain = lab.damper(p).driver.gain_a_per_v
    out = []
    for op in operating:
        x_l, f_l = _slow_stroke(op, freq_hz)
        kc = [damper_increment(lab, p, x_l, f_l, freq_hz, i / gain) for i in op["currents_a"]]
        out.append({"k_eq_n_m": float(np.mean([k for k, _ in kc])),
                    "c_eq_n_s_m": float(np.mean([c for _, c in kc])),
                    "amplitude_m": op["amplitude_m"], "slow_amplitude_m": x_l,
                    "slow_frequency_hz": f_l, "currents_a": op["currents_a"]})
    return out


def predicted_critical_delay(lab, p, operating=None, iterations: int = 3) -> dict:
    """The actuators' critical delay, with the dampers removed or linearised at ``operating``.

    Continuous time (:func:`critical_delay`); with ``operating``
    (:func:`damper_operating_point`) the dampers are linearised at the
    crossing frequency, which moves with them: ``iterations`` fixed-point
    steps (the crossing moves by < 0.01 Hz after the second). The loop's
    critical delay less the partition's own lag there (:func:`integrator_lag`).

    Returns
    -------
    dict
        ``critical_delay_s`` (the actuators'; ``inf`` if none), ``loop_critical_delay_s``,
        ``integrator_lag_s``, ``critical_frequency_hz``, ``dampers``
        (:func:`linearised_dampers`; None: removed).
    """
    tau, f = critical_delay(lab, p)
    lin = None
    if operating is not None:
        for _ in range(iterations):
            lin = linearised_dampers(lab, p, operating, f if math.isfinite(tau) else 5.0)
            tau, f = critical_delay(lab, p, [(d["k_eq_n_m"], d["c_eq_n_s_m"]) for d in lin])
    finite = math.isfinite(tau)
    lag = integrator_lag(lab, p, f) if finite else 0.0
    return {"critical_delay_s": tau - lag if finite else float("inf"),
            "loop_critical_delay_s": tau, "integrator_lag_s": lag,
            "critical_frequency_hz": f if finite else float("nan"),
            "dampers": lin}


def stability(lab, p, compensator=None, seed: Optional[int] = None, n_samples: int = 200,
              scheduler: Optional[str] = None) -> dict:
    """Delay stability of a Lehigh partition with three actuators (``vlab stability``).

    The critical delay — the same pure delay on the three actuators — of
    ``D_N(s) + Z(s) e^{−sτ}`` at the three DBF floors (``D_N`` the analytical
    floors, :func:`frame_impedance` the DBF): the generalised Nyquist
    criterion on the return difference ``I + Z H_I e^{−sτ}``, whose
    eigenvalues ``λ(jω)`` of ``Z H_I`` cross the unit circle
    (:func:`vlab.stability.critical_delay_interface`), less the lag the
    partition's integrator adds (:func:`integrator_lag`). The MR dampers are
    in ``Z`` linearised (:func:`linearised_dampers`: the incremental describing
    function of the damper's own model) at the test's operating point — each
    damper's slow stroke and coil currents in a short rehearsal of the test
    (``LOOP_S`` s of the default motion with the chosen compensation,
    :func:`damper_operating_point`); the critical delay with the dampers
    removed is given beside it. The same rehearsal gives the expected delay:
    each actuator's phase delay at the critical frequency, target → LVDT;
    the largest of the three.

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
    dt, _ = lab.loop_steps(p)
    r = rehearse(lab.case.id, duration=LOOP_S, seed=1 if seed is None else int(seed),
                 overrides=p.changed(), compensator=compensator)
    operating = damper_operating_point(lab, r.record, dt, LOOP_SKIP_S)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        removed = predicted_critical_delay(lab, p)
        held = pred = predicted_critical_delay(lab, p, operating)
        law = p["damper.control"]
        semi_active = law in ("clipped-optimal", "overdriven-clipped-optimal")
        if semi_active:
            from vlab.labs.lehigh.law_function import predicted_under_law
            pred = predicted_under_law(lab, p)
    note = "; ".join(sorted({str(w.message) for w in caught
                             if issubclass(w.category, RuntimeWarning)}))
    tau, f_cr = pred["critical_delay_s"], pred["critical_frequency_hz"]
    finite = math.isfinite(tau)
    f_read = f_cr if finite else 1.0
    per = {}
    for a in ACTUATORS:
        fig = loop_delay_figures(r.record[f"{a}.target"], r.record[f"{a}.measured"], dt, f_read,
                                 skip_s=LOOP_SKIP_S)
        per[a] = 1e3 * fig["phase_delay_at_critical_s"]
    expected = max(per.values()) * 1e-3
    name = r.report["compensator"]
    ms = (lambda x: 1e3 * x if math.isfinite(x) else float("inf"))
    dampers = [{"damper": f"damper{j + 1}", "floor": fl, "stroke_amplitude_mm": 1e3 * d["amplitude_m"],
                "slow_stroke_amplitude_mm": 1e3 * d["slow_amplitude_m"],
                "slow_stroke_frequency_hz": d["slow_frequency_hz"],
                "current_levels_a": d["currents_a"], "k_eq_kn_m": 1e-3 * d["k_eq_n_m"],
                "c_eq_kn_s_m": 1e-3 * d["c_eq_n_s_m"]}
               for j, (fl, d) in enumerate(zip(lab.case.damper_floors, held["dampers"]))]
    under_law = None
    if semi_active:
        under_law = [{"damper": f"damper{j + 1}", "floor": fl,
                      "stroke_amplitude_mm": 1e3 * d["stroke_amplitude_m"],
                      "on_fraction": d["on_fraction"], "switches_per_cycle": d["switches_per_cycle"],
                      "mean_current_a": d["mean_current_a"], "k_eq_kn_m": 1e-3 * d["k_eq_n_m"],
                      "c_eq_kn_s_m": 1e-3 * d["c_eq_n_s_m"]}
                     for j, (fl, d) in enumerate(zip(lab.case.damper_floors, pred["dampers"]))]
    return {
        "lab": lab.case.id,
        "analysis": "three actuators, the same pure delay: det(I + Z(s) H_I(s) e^{-s tau}) = 0, "
                    "H_I the analytical floors' receptance at the DBF floors, Z the DBF's "
                    "impedance with the MR dampers linearised; generalised Nyquist criterion "
                    "(eigenvalues of Z H_I crossing the unit circle, "
                    "vlab.stability.critical_delay_interface), less the partition integrator's "
                    "own lag",
        "assumptions": ("linearised DBF from the specimen file; the MR dampers linearised "
                        + ("under their law at the critical mode (law_function: the law's "
                           "describing function, see dampers_assumption); for the "
                           "currents-held figure, " if semi_active else "")
                        + "at the test's operating point (incremental describing function of the damper "
                        "model: the stiffness and viscous damping a small stroke at the crossing "
                        "frequency sees along each damper's slow stroke, its part below half "
                        "that frequency, sqrt(2) x RMS at its dominant frequency, averaged over "
                        "the quartiles of its coil current, both from a short rehearsal of the "
                        "default motion with the chosen compensation); analytical floors "
                        "linear; the same pure delay on every actuator; the partition's "
                        f"integrator ({p['substructure.integrator']}) adds its own lag; the "
                        "expected delay measured on the same rehearsal (the loops' phase delay "
                        "at the critical frequency, the largest of the three)"),
        "dampers_assumption": (
            (f"the {law} law's dampers described under the law at the critical mode "
             "(dampers_under_law): the critical mode alone drives the law (no ground motion, "
             "no other mode), the law's commands and the coils' currents computed from that "
             "harmonic motion, each damper in its bracing, its force's first harmonic per its "
             "stroke's, iterated with the crossing; strokes of 0.1 mm (pre-yield; the law and the damper barely depend on it there); the delay at "
             "which the mode, once it dominates the motion, grows (while the structure's slow "
             "modes dominate, they drive the law, and the test can stay stable longer: on 9 "
             "storeys to about 5 ms; see docs/LAB_GUIDE.md). With the currents held instead at "
             "the levels the short rehearsal shows (dampers_linearised): "
             "critical_delay_currents_held_ms")
            if semi_active else "linearised along the test's strokes (dampers_linearised)"),
        "damper_control": law,
        "dampers_linearised": dampers,
        **({"dampers_under_law": under_law, "under_law_converged": pred["converged"],
            "critical_delay_currents_held_ms": ms(held["critical_delay_s"]),
            "critical_frequency_currents_held_hz": held["critical_frequency_hz"]}
           if semi_active else {}),
        "critical_delay_dampers_removed_ms": ms(removed["critical_delay_s"]),
        "critical_frequency_dampers_removed_hz": removed["critical_frequency_hz"],
        "integrator_lag_ms": 1e3 * pred["integrator_lag_s"],
        "compensator": name,
        "critical_delay_ms": ms(tau),
        "critical_frequency_hz": f_cr,
        "stable_for_any_delay": bool(not finite and not note),
        "expected_delay_ms": 1e3 * expected,
        "expected_delay_per_actuator_ms": per,
        "expected_delay_definition": "largest phase delay of the three compensated actuator "
                                     "loops at the critical frequency, on a short rehearsal",
        "rehearsal_s": LOOP_S,
        "rehearsal_note": ("the rehearsal is the test itself, shortened: it gives the compensated "
                           "loops' delay and the dampers' operating point, neither of which a "
                           "linear model of the nonlinear, semi-actively controlled set-up gives"),
        "stable": bool(expected < tau) and not note,
        "margin_ms": 1e3 * (tau - expected) if finite else float("inf"),
        "delay_ratio": expected / tau if finite and tau > 0 else 0.0 if not finite else float("inf"),
        "monte_carlo": None,
        "monte_carlo_note": f"{lab.case.id} declares no parameter uncertainty",
        **({"note": note} if note else {}),
    }
