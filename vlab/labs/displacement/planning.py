"""A displacement lab before lab time: plan, serve, identify and stability.

* :func:`plan_demands` — per channel, the stroke, velocity, force and oil-flow
  demands of the reference simulation: the interface coordinates' motion and
  the force the specimen's linear model takes along it,
  ``M_s ẍ + C_s ẋ + K_s x`` (relative accelerations: the specimen is on a
  fixed reaction).
* :func:`site_interface` — the channels' DOFs as ``vlab serve`` exposes them:
  the numerical ``M, C, K`` and the specimen linearised from its MJCF.
* :func:`identify` — the closed servo loops with the specimen on, excited on
  every channel's command at once by independent band-limited noises; the
  matrix frequency response (:func:`vlab.identification.mimo_frf`), the
  first channel's diagonal fitted, every channel's delay and the largest
  coupling reported.
* :func:`stability` — the critical delay of the partition
  (:func:`vlab.stability.critical_delay_interface`: the numerical part
  against the specimen's ``M_s s² + C_s s + K_s`` at the interface DOFs, the
  same delay on every channel) against the delay the loop is expected to
  have with the chosen compensator, measured on the virtual set-up.
"""

from __future__ import annotations

import math
import warnings
from typing import Optional

import numpy as np

from vlab.demand_plan import Demand, actuator_demands
from vlab.serve.interface import SiteInterface

from .devices import devices_note

__all__ = ["plan_demands", "site_interface", "identify", "stability", "servo_run", "servo_loop_frf",
           "IDENTIFY_ASSUMPTIONS", "STABILITY_ASSUMPTIONS", "PLAN_ASSUMPTIONS"]

IDENTIFY_ASSUMPTIONS = ("the specimen on, the realistic loading system of the lab file (P "
                        "servo-controllers, servo-valves, the file's oil columns, sensor noise), "
                        "no compensator; every channel excited at once by independent noise, H1 "
                        "of every command -> LVDT pair")
STABILITY_ASSUMPTIONS = ("linearised specimen (its MJCF's joint-space mass, springs and dampers "
                         "at rest, at the channels' coordinates), the nominal lab-file "
                         "parameters, one pure delay on every channel alike; the expected delay "
                         "measured on the realistic loading system with the chosen compensator "
                         "(specimen on)")
PLAN_ASSUMPTIONS = ("the reference simulation (the numerical part and the specimen linearised "
                    "from its MJCF) with ideal actuators along it: each channel's force is the "
                    "specimen's M_s x'' + C_s x' + K_s x at its coordinate; nominal parameters")

#: identification: band of the command noise (Hz), its RMS (m), length (s), fit band (Hz)
IDENT_BAND_HZ = (0.0, 50.0)
IDENT_RMS_M = 1.0e-3
IDENT_DURATION_S = 40.0
IDENT_FIT_HZ = (0.5, 40.0)
#: stability: the target of the delay measurement (band Hz, RMS m, length s, adaptation skipped s)
LOOP_BAND_HZ = (0.3, 12.0)
LOOP_RMS_M = 1.0e-3
LOOP_DURATION_S = 16.0
LOOP_SKIP_S = 4.0


def plan_demands(lab, p, ground: np.ndarray, dt: float):
    """The displacement lab ``lab``'s demands for ``vlab plan`` (linear: one simulation).

    Parameters
    ----------
    lab : DisplacementLab
    p : ParamSet
    ground : ndarray
        Applied ground acceleration at the loop rate, m/s².
    dt : float
        Control step, s.
    """
    from vlab.hybrid.reference import simulate_linear
    whole = lab.whole_structure(p)
    x, v, a_abs = simulate_linear(whole, ground, dt)
    d = lab.dofs
    xi, vi = x[:, d], v[:, d]
    ai = a_abs[:, d] - np.outer(ground, np.asarray(whole.iota, float)[d])
    sm = lab.interface_model(p)
    f = ai @ sm.M.T + vi @ sm.C.T + xi @ sm.K.T
    specs = lab.actuator_specs(p)

    def demands(scale: float) -> list[Demand]:
        out = []
        for i, (ch, spec) in enumerate(zip(lab.ACTUATORS, specs)):
            out += actuator_demands(ch, spec, scale * xi[:, i], scale * vi[:, i], scale * f[:, i])
        return out
    return demands, False


def site_interface(lab, p) -> SiteInterface:
    """The displacement lab ``lab``'s interface for ``vlab serve``: one node per channel.

    Parameters
    ----------
    lab : DisplacementLab
    p : ParamSet
    """
    s = lab.numerical_structure(p)
    sm = lab.interface_model(p)
    names = tuple(s.dof_names)
    n = lab.n_channels
    return SiteInterface(
        dofs=tuple(names[i] for i in lab.dofs), substructure_dofs=names,
        interface_index=tuple(lab.dofs), M=np.array(s.M, float), C=np.array(s.C, float),
        K=np.array(s.K, float), iota=np.array(s.iota, float), specimen_mass=np.array(sm.M),
        specimen_damping=np.array(sm.C), specimen_stiffness=np.array(sm.K),
        ideal_inertia=np.zeros((n, n)),
        stiffness_source="the specimen file linearised at the channels' coordinates (nominal)",
        notes=(f"channels {', '.join(lab.ACTUATORS)} drive the interface DOFs in this order",)
        + _serve_device_notes(lab))


def _serve_device_notes(lab) -> tuple:
    """What a client must know of the specimen's devices under ``vlab serve``."""
    from .devices import REGULATED_LAWS
    devices = getattr(lab, "devices", ())
    if not devices:
        return ()
    out = (f"the specimen carries MR dampers ({', '.join(d.name for d in devices)}): the "
           f"measured forces include theirs; the stiffness above leaves them out",)
    if any(d.law in REGULATED_LAWS for d in devices):
        out += (f"the dampers' {devices[0].law} law sees no computed floor accelerations here "
                f"(the client's structure): its regulator's input is zero",)
    return out


def servo_run(lab, p, commands: np.ndarray, compensator=None, seed: int = 1) -> np.ndarray:
    """Drive the realistic loading system alone (no partition) and return the LVDT readings.

    Parameters
    ----------
    lab : DisplacementLab
    p : ParamSet
    commands : ndarray, shape (n, n_channels)
        Per loop step, the channels' targets, m.
    compensator : object, optional
        What ``assemble`` accepts (None: no compensation, the commands go to
        the servo-controllers as they are).
    seed : int
        Seed of the sensor noise.

    Returns
    -------
    ndarray, shape (n, n_channels)
        Measured displacements at the end of every step, m.
    """
    from .loading import ServoLoading, controller_set
    dt, dtp = lab.loop_steps(p)
    n = len(commands)
    loading = ServoLoading(lab.servo_rig(p), n, controller_set(lab, p, compensator),
                           np.random.default_rng(seed))
    out = np.empty_like(commands)
    sp = loading.specimen
    for k in range(n):
        loading.drive(k, (k + 1) * dt, commands[k])
        sp.advance()
        loading.measure(k)
        out[k] = loading.x_meas
    return out


def servo_loop_frf(lab, p, freq_hz: np.ndarray, excitation=None,
                   operating_point: Optional[dict] = None) -> np.ndarray:
    """The servo loops' own linearisation with the specimen on: command → LVDT, every pair.

    The specimen linearised at the channels' coordinates (``G = (M s² + C s +
    K)⁻¹``), each channel's oil column ``F = k_h (s_p − x)`` with the piston
    rate ``s_p s = (k_q Q_r x_v − (C_l + K_c) F/A)/A``, the spool lag ``τ_v``,
    the P servo-controller ``k_p (r − x)``, a zero-order hold on the valve
    command, and the reading at the end of the step (the alignment of
    :func:`servo_run`): ``H = z (I + T B)⁻¹ T B`` with ``T`` the spool →
    displacement matrix and ``B`` the diagonal controller, valve and hold.

    The valves' orifices (``Q = Q_r x_v sqrt(1 − sgn(x_v) P_L/P_s)``) are
    linearised at rest by default (``k_q = 1``, ``K_c = 0``); with
    ``excitation`` about the spool and load statistics that excitation gives
    (:func:`vlab.linearisation.valve_operating_point`: the spools' and load
    pressures' variances and covariances integrated over the excitation's band,
    iterated to a fixed point — statistical linearisation).

    Parameters
    ----------
    lab : DisplacementLab
    p : ParamSet
    freq_hz : ndarray
        Frequencies, Hz (> 0).
    excitation : tuple (rms, f_lo, f_hi), optional
        Independent flat-spectrum noises on every channel's command: RMS (m) and band (Hz),
        as :func:`identify` drives them (``(IDENT_RMS_M, *IDENT_BAND_HZ)`` clipped).
    operating_point : dict, optional
        Filled with ``valve_gains``, ``spool_rms``, ``load_pressure_rms_pa`` when
        ``excitation`` is given.

    Returns
    -------
    ndarray, shape (nf, n, n), complex
        ``H[:, out, in]``, m/m.
    """
    from vlab.linearisation import valve_operating_point

    from .schema import channel_value
    dt, _ = lab.loop_steps(p)
    sm = lab.interface_model(p)
    specs = lab.actuator_specs(p)
    n = lab.n_channels
    kh = np.array([sp.oil_stiffness_n_m for sp in specs])
    area = np.array([sp.piston_area_m2 for sp in specs])
    kp = np.array([channel_value(p, ch, "kp") for ch in lab.channels])
    tau_v = np.array([sp.valve_time_constant_s for sp in specs])
    umax = np.array([sp.voltage_limit_v for sp in specs])
    eye = np.eye(n)[None]

    def loops(freq, kq, kc):
        """``z``, ``T B``, ``B (I + T B)⁻¹`` (command → spool), ``W P`` (spool → oil)."""
        s = 2j * np.pi * np.asarray(freq, float)
        z = np.exp(s * dt)
        D = (sm.M[None] * s[:, None, None] + sm.C[None]) * s[:, None, None] + sm.K[None]
        G = np.linalg.inv(D)
        c_l = (np.array([sp.leakage_m3_s_pa for sp in specs]) + kc) / area ** 2
        qa = kq * np.array([sp.rated_flow_m3_s for sp in specs]) / area
        W = np.linalg.solve(eye + kh[None, :, None] * G, np.broadcast_to(np.diag(kh), D.shape))
        P = np.linalg.solve(s[:, None, None] * eye + c_l[None, :, None] * W,
                            np.broadcast_to(np.diag(qa), D.shape))
        T = G @ W @ P                                     # spool → displacement
        hold = (1.0 - 1.0 / z) / (s * dt)
        b = kp[None] * hold[:, None] / ((tau_v[None] * s[:, None] + 1.0) * umax[None])
        TB = T * b[:, None, :]
        spool = b[:, :, None] * np.linalg.solve(eye + TB, np.broadcast_to(np.eye(n), D.shape))
        return z, TB, spool, W @ P

    kq, kc = np.ones(n), np.zeros(n)
    if excitation is not None:
        rms, f_lo, f_hi = excitation

        def unknowns(freq, gains):
            """Oil forces, (pistons: unused), spools per command, as valve_operating_point reads."""
            _, _, hx, wp = loops(freq, *gains)
            return np.concatenate([wp @ hx, np.zeros_like(hx), hx], axis=1)
        op = valve_operating_point(unknowns, specs, np.full(n, rms), (f_lo, f_hi), 0)
        kq, kc = op["valve_gains"]
        if operating_point is not None:
            operating_point.update(op)
    z, TB, _, _ = loops(freq_hz, kq, kc)
    return z[:, None, None] * np.linalg.solve(eye + TB, TB)


def _noise(n: int, dt: float, m: int, f_hi: float, rms: float, f_lo: float, seed: int) -> np.ndarray:
    from vlab.identification import band_limited_noise
    return np.column_stack([band_limited_noise(n, dt, f_hi, rms=rms, f_lo=f_lo, seed=seed + 97 * i)
                            for i in range(m)])


def identify(lab, p, seed: Optional[int] = None) -> dict:
    """Identify the closed servo loops (command → LVDT) with the specimen on.

    Independent band-limited white noises (0–50 Hz, 1 mm RMS, 40 s) on every
    channel's command at once; the matrix frequency response
    ``H = S_ry S_ru⁻¹`` (:func:`vlab.identification.mimo_frf`, 2 s segments,
    the first second left out); each diagonal channel's mean phase delay
    (0.5–5 Hz) and equivalent delay (0.5–10 Hz); the first channel's
    diagonal fitted by a rational model (0/2, else 1/3, 0.5–40 Hz) — the
    ``frf`` and ``model`` ``vlab identify`` writes. The per-channel figures
    and the largest off-diagonal gain (the coupling through the specimen)
    are under ``plant``.

    Parameters
    ----------
    lab : DisplacementLab
    p : ParamSet
    seed : int, optional
        Seed of the excitation (sensor noise ``seed + 1``); 4096 by default.

    Returns
    -------
    dict
        As :meth:`vlab.labs.kind.LabKind.identify`.
    """
    from vlab import identification as ident
    dt, _ = lab.loop_steps(p)
    s = 4096 if seed is None else int(seed)
    n = int(round(IDENT_DURATION_S / dt))
    m = lab.n_channels
    f_hi = min(IDENT_BAND_HZ[1], 0.45 / dt)
    r = _noise(n, dt, m, f_hi, IDENT_RMS_M, IDENT_BAND_HZ[0], s)
    y = servo_run(lab, p, r, None, s + 1)
    skip = int(round(1.0 / dt))
    nper = 1 << int(round(math.log2(2.0 / dt)))
    f, h, coh = ident.mimo_frf(r[skip:], r[skip:], y[skip:], dt, nperseg=nper)
    keep = (f > 0) & (f <= min(100.0, 0.45 / dt))
    f, h, coh = f[keep], h[keep], coh[keep]
    lo, hi = IDENT_FIT_HZ[0], min(IDENT_FIT_HZ[1], 0.9 * f_hi)
    channels = {}
    frfs = []
    for i, ch in enumerate(lab.ACTUATORS):
        frf = ident.FrequencyResponse(f, h[:, i, i], coh[:, i])
        frfs.append(frf)
        band = frf.band(0.5, 5.0)
        channels[ch] = {
            "mean_phase_delay_ms": 1e3 * float(np.average([ident.phase_delay(frf, q) for q in band.freq_hz],
                                                          weights=band.coherence)),
            "equivalent_delay_ms": 1e3 * ident.equivalent_delay(frf, 0.5, 10.0),
            "gain_at_1hz": float(np.interp(1.0, f, np.abs(h[:, i, i]))),
            "bandwidth_model_hz": lab.channel_bandwidth(p, lab.channels[i]) / (2 * math.pi)}
    band = (f >= lo) & (f <= hi)
    coupling = 0.0
    if m > 1:
        off = np.abs(h[band]) * (1 - np.eye(m))[None]
        coupling = float(np.max(off))
    frf = frfs[0]
    pairs = {f"{a}.command->{b}.lvdt": (frfs[i] if i == j else
                                       ident.FrequencyResponse(f, h[:, j, i], coh[:, j]))
             for i, a in enumerate(lab.ACTUATORS) for j, b in enumerate(lab.ACTUATORS)}
    tf, err = ident.best_fit(frf, ((0, 2), (1, 3), (0, 1)), lo, hi, 5.0, skip_failures=True)
    first = channels[lab.ACTUATORS[0]]
    return {"frf": frf, "model": tf, "delay_s": 1e-3 * first["mean_phase_delay_ms"],
            "equivalent_delay_s": 1e-3 * first["equivalent_delay_ms"], "fit_error_pct": err,
            "fit_band_hz": [lo, hi], "channel": lab.ACTUATORS[0],
            "input": "command displacement x_c, m (every channel excited at once)",
            "output": "LVDT displacement x_m, m",
            "plant": {"channels": channels, "max_coupling_gain": coupling,
                      "coupling_band_hz": [lo, hi]},
            "pairs": pairs,
            "assumptions": IDENTIFY_ASSUMPTIONS + f"; fit band {lo:g}-{hi:g} Hz"
                           + devices_note(getattr(lab, "devices", ()), on=True),
            "excitation": {"kind": "band-limited white noise, independent per channel",
                           "band_hz": [IDENT_BAND_HZ[0], f_hi], "rms_m": IDENT_RMS_M,
                           "duration_s": IDENT_DURATION_S, "seed": s}}


def stability(lab, p, compensator=None, seed: Optional[int] = None, n_samples: int = 200,
              scheduler: Optional[str] = None) -> dict:
    """Delay stability of the displacement partition with its loading system.

    The critical delay: the numerical part ``M_N s² + C_N s + K_N`` coupled at
    the interface DOFs to the specimen's ``Z(s) = M_s s² + C_s s + K_s``
    (linearised from its MJCF; coupled, all channels delayed alike)
    through a pure delay (:func:`vlab.stability.critical_delay_interface`).
    The expected delay: the compensated loops driven by independent smooth
    band-limited targets (0.3–12 Hz, 1 mm RMS, 16 s) on every channel at
    once; per channel the phase delay of target → LVDT at the critical
    frequency (after the first 4 s, for adaptive compensators); the largest
    is the loop's. With no compensator the margin is also checked with the
    channels' first-order models ``ω_i/(s + ω_i)`` in the loop
    (``delay_margin_with_plant_ms``).

    Parameters
    ----------
    lab : DisplacementLab
    p : ParamSet
    compensator : str, object or None
        As ``--compensator`` (default: the lab's).
    seed : int, optional
        Seed of the measurement's targets (sensor noise ``seed + 1``).
    n_samples, scheduler
        Unused: a lab file declares no parameter uncertainty (``monte_carlo`` is None).

    Returns
    -------
    dict
        See :func:`vlab.planning.stability_lab`.
    """
    from vlab.planning import compensator_factory, delay_verdict, loop_delay_figures
    from vlab.stability import critical_delay_interface
    preset = lab.preset
    comp = compensator_factory(preset, compensator)()
    name = getattr(comp, "name", type(comp).__name__)
    num, sm = lab.numerical_structure(p), lab.interface_model(p)
    d = lab.dofs
    Ms, Cs, Ks = sm.M, sm.C, sm.K

    def z(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))[:, None, None]
        return (Ms[None] * s + Cs[None]) * s + Ks[None]

    zz = (lambda s: z(s)[:, 0, 0]) if len(d) == 1 else z
    tau, f_cr = critical_delay_interface(num.M, num.C, num.K, d[0] if len(d) == 1 else d, zz)
    dt, _ = lab.loop_steps(p)
    s = 21 if seed is None else int(seed)
    n = int(round(LOOP_DURATION_S / dt))
    target = _noise(n, dt, lab.n_channels, LOOP_BAND_HZ[1], LOOP_RMS_M, LOOP_BAND_HZ[0], s)
    measured = servo_run(lab, p, target, comp, s + 1)
    f_eval = f_cr if np.isfinite(f_cr) else 1.0
    figs = {ch: loop_delay_figures(target[:, i], measured[:, i], dt, f_eval, skip_s=LOOP_SKIP_S)
            for i, ch in enumerate(lab.ACTUATORS)}
    worst = max(figs, key=lambda ch: figs[ch]["phase_delay_at_critical_s"])
    out = {
        "lab": preset.id,
        "analysis": "displacement partition at the DOFs " + ", ".join(str(i + 1) for i in d)
                    + ": critical pure delay (the same on every channel) of M_N s² + C_N s + K_N "
                      "coupled to the specimen's M_s s² + C_s s + K_s linearised from its MJCF "
                      "(vlab.stability.critical_delay_interface)",
        "assumptions": STABILITY_ASSUMPTIONS.replace("chosen compensator",
                                                     f"compensator '{name}'")
                       + devices_note(getattr(lab, "devices", ()), on=False),
        "compensator": name,
        **delay_verdict(tau, f_cr, figs[worst], "servo loop"),
        "governing_channel": worst,
        "channels": {ch: {"expected_delay_ms": 1e3 * fg["phase_delay_at_critical_s"],
                          "expected_delay_xcorr_ms": 1e3 * fg["xcorr_delay_s"],
                          "loop_gain_at_critical": fg["gain_at_critical"]}
                     for ch, fg in figs.items()},
        "monte_carlo": None,
        "monte_carlo_note": "a displacement lab file declares no parameter uncertainty",
    }
    if name == "none":
        w = np.array([lab.channel_bandwidth(p, ch) for ch in lab.channels])

        def zg(sv):
            sv = np.atleast_1d(np.asarray(sv, dtype=complex))
            g = w[None, :] / (sv[:, None] + w[None, :])
            return g[:, :, None] * z(sv)     # the specimen force follows the loops' outputs

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            extra, _ = critical_delay_interface(num.M, num.C, num.K, d[0] if len(d) == 1 else d,
                                                (lambda sv: zg(sv)[:, 0, 0]) if len(d) == 1 else zg)
        unstable0 = any("unstable root" in str(wn.message) for wn in caught)
        out["delay_margin_with_plant_ms"] = 0.0 if unstable0 else 1e3 * extra
        out["stable_with_plant_model"] = not unstable0
        out["plant_model"] = "each channel's first-order servo loop w/(s + w), w = kp Q_max/(A u_max)"
    return out
