"""A shake-table lab's ``vlab identify``: the table (and force actuator) with the specimen on.

:func:`rig_run` drives the realistic loading system of the lab file
(:class:`.loading.TableLoading`: the table's servo-controller, valve and oil
column, the force loop, sensors with noise) on given commands, no partition
and no compensator — the loops a compensator sees. :func:`identify` excites
them with band-limited white noise — the table's displacement command and,
with a force channel, the force command at once, independent — and
estimates the matrix frequency response (:func:`vlab.identification.mimo_frf`)
from the commands to the table's LVDT and accelerometer (and the force
actuator's load cell).

:func:`table_loop_frf` is the table loop's own linearisation, what the
identification is checked against: the specimen file linearised with the
table's joint free (:func:`vlab.linearisation.linearise` over the table and
storey joints: platform, rollers, storeys), the oil column ``k_h (s_p − x)``
with the piston ``s_p`` driven by the valve's flow (rated flow × spool,
leakage ``C_l``; the flow's pressure drop linearised at zero load), the spool
lag ``τ_v``, the servo-controller (PID with its derivative filter, velocity
feed-forward of the backward-difference command velocity, the high-passed
oil-column force fed back) and the loop's sample-and-hold (a zero-order hold
on the valve command; the sampled measurement at the end of the step).
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from vlab.params import ParamSet

__all__ = ["rig_run", "identify", "table_loop_frf", "IDENT_BAND_HZ", "FIT_BAND_HZ"]

#: excitation: length (s), Welch segment (s), white noise band (Hz), RMS of the table's
#: displacement command (m) and of the force command (fraction of the force capacity)
IDENT_S = 131.072
IDENT_SEGMENT_S = 16.384
IDENT_BAND_HZ = (0.0, 30.0)
IDENT_TABLE_RMS_M = 0.5e-3
IDENT_FORCE_RMS = 0.01
#: the band the lab uses: from 0.5 Hz to above the whole structure's highest mode (at least
#: 10 Hz, at most 40 Hz), for the fit and the checks
FIT_BAND_HZ = (0.5, 40.0)


class _Targets:
    """What :class:`.loading.TableLoading` reads of a table partition: the target's velocity."""

    target_vel = 0.0
    target_acc = 0.0


def rig_run(lab, p: ParamSet, table_cmd: np.ndarray, force_cmd: Optional[np.ndarray] = None,
            seed: int = 1, table_compensator=None, force_compensator=None) -> np.ndarray:
    """The realistic loading system driven by commands, the specimen on; the readings.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    table_cmd : ndarray, shape (n,)
        The table's displacement command per loop step, m (its velocity
        reference: the backward difference).
    force_cmd : ndarray, shape (n,), optional
        The force channel's command, N (zero when omitted).
    seed : int
        Seed of the sensor noise.
    table_compensator, force_compensator : Compensator, optional
        On the channels' command paths (reset already; then the commands are their targets).

    Returns
    -------
    ndarray, shape (n, 2 or 3)
        Per step (at its end): the table's LVDT (m) and accelerometer (m/s²),
        and the force channel's load cell (N).
    """
    from .loading import TableLoading
    dt, _ = lab.loop_steps(p)
    table_cmd = np.asarray(table_cmd, float)
    n = len(table_cmd)
    vel = np.diff(np.concatenate([[0.0], table_cmd])) / dt
    part = _Targets()
    loading = TableLoading(lab, p, part, np.zeros(n + 1), table_compensator, force_compensator,
                           n, np.random.default_rng(seed))
    force = lab.force_channel is not None
    if force:
        # the force partition's table follows its ground reference: the command instead
        loading.disp_ref = np.concatenate([[0.0], table_cmd])
        loading.vel_ref = np.concatenate([[0.0], vel])
        loading.acc_ref = np.concatenate([[0.0], np.diff(np.concatenate([[0.0], vel])) / dt])
        f_cmd = np.zeros(n) if force_cmd is None else np.asarray(force_cmd, float)
    out = np.empty((n, 3 if force else 2))
    targets = np.zeros(2 if force else 1)
    sp, sig = loading.specimen, loading.sig
    for k in range(n):
        if force:
            targets[1] = f_cmd[k]
        else:
            targets[0] = table_cmd[k]
            part.target_vel = vel[k]
        loading.drive(k, (k + 1) * dt, targets)
        sp.advance()
        loading.measure(k)
        out[k, 0], out[k, 1] = sig[0], sig[2]
        if force:
            out[k, 2] = sig[3]
    return out


def _band(lab, p: ParamSet) -> tuple[float, float]:
    dt, _ = lab.loop_steps(p)
    hi = min(max(10.0, 1.25 * float(lab.modes_hz(p)[-1])), FIT_BAND_HZ[1], 0.4 / dt,
             0.9 * IDENT_BAND_HZ[1])
    return FIT_BAND_HZ[0], hi


def table_loop_frf(lab, p: ParamSet, freq_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The table loop's own linearisation: command → LVDT and → accelerometer (module docstring).

    In the alignment of :func:`rig_run` (the reading at the end of the step
    the command is given in). The force actuator (a force channel) is left
    out: under force control at a zero command it carries next to no force.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    freq_hz : ndarray
        Frequencies, Hz (> 0).

    Returns
    -------
    H_disp, H_acc : ndarray (complex)
        m/m and (m/s²)/m.
    """
    from vlab.controllers.linear import PID
    from vlab.linearisation import linearise

    from .loading import table_servo_settings
    from .specimen import actuator_specs, build_physical
    cfg = lab.cfg
    dt, _ = lab.loop_steps(p)
    model = build_physical(cfg, p).compile()
    M, C, K = linearise(model, [cfg.table["joint"], *cfg.joints])
    spec = actuator_specs(cfg, p)[0]
    st = table_servo_settings(p)
    s = 2j * np.pi * np.asarray(freq_hz, float)
    z = np.exp(s * dt)
    D = (M[None] * s[:, None, None] + C[None]) * s[:, None, None] + K[None]
    e0 = np.zeros(len(M))
    e0[0] = 1.0
    g = np.linalg.solve(D, np.broadcast_to(e0, (s.size, len(M)))[..., None])[:, 0, 0]  # x/F
    area, k_h = spec.piston_area_m2, spec.oil_stiffness_n_m
    c_l = spec.leakage_m3_s_pa / area ** 2
    # piston rate s·s_p = (Q_r x_v − C_l F/A)/A, F = k_h (s_p − x), x = g F
    s_p = (spec.rated_flow_m3_s / area) / (s + c_l * k_h / (1.0 + k_h * g))   # per unit spool
    f_oil = k_h * s_p / (1.0 + k_h * g)
    x_t = g * f_oil
    umax = spec.voltage_limit_v
    valve = 1.0 / (spec.valve_time_constant_s * s + 1.0) / umax
    hold = (1.0 - 1.0 / z) / (s * dt)
    pid = PID(st.kp, st.ki, st.kd, dt, limit=umax)
    wd = -math.log(pid._a) / dt
    c_pid = st.kp + st.ki / s + st.kd * s * wd / (s + wd)
    w_hp = 2 * math.pi * st.dp_highpass_hz
    hp = s / (s + w_hp)
    k_vf = st.velocity_feedforward / spec.velocity_capacity_m_s * umax
    dv = (1.0 - 1.0 / z) / dt
    loop = valve * hold
    x_v = loop * (c_pid + k_vf * dv) / (1.0 + loop * (c_pid * x_t + st.dp_gain * hp * f_oil))
    h_disp = x_t * x_v * z                  # read at the end of the step: one step later
    return h_disp, s * s * h_disp


def identify(lab, p: ParamSet, seed: Optional[int] = None) -> dict:
    """Identify the table (and force actuator) with the specimen on (``vlab identify``).

    Independent band-limited white noises (0–30 Hz; the table's displacement
    command 0.5 mm RMS, the force command 1 % of its capacity RMS; 41 s) on
    every channel at once, the realistic loading system with the specimen on
    (:func:`rig_run`); the matrix H1 (4 s segments, the first second left
    out) of command → table LVDT and accelerometer (and → the force load
    cell); the table's displacement loop fitted by a rational model over the
    band the lab uses (0.5 Hz to 1.25 × the whole structure's highest mode,
    at least 10 Hz).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    seed : int, optional
        Seed of the excitation (sensor noise ``seed + 1``); 11 by default.

    Returns
    -------
    dict
        As :meth:`vlab.labs.kind.LabKind.identify`, with ``pairs``.
    """
    from vlab import identification as ident

    from .specimen import actuator_specs
    dt, _ = lab.loop_steps(p)
    s = 11 if seed is None else int(seed)
    n = int(round(IDENT_S / dt))
    f_hi = min(IDENT_BAND_HZ[1], 0.45 / dt)
    force = lab.force_channel is not None
    u = [ident.band_limited_noise(n, dt, f_hi, rms=IDENT_TABLE_RMS_M, seed=s)]
    if force:
        cap = actuator_specs(lab.cfg, p)[1].force_capacity_n
        u.append(ident.band_limited_noise(n, dt, f_hi, rms=IDENT_FORCE_RMS * cap, seed=s + 97))
    u = np.column_stack(u)
    y = rig_run(lab, p, u[:, 0], u[:, 1] if force else None, s + 1)
    skip = int(round(1.0 / dt))
    nper = 1 << int(round(math.log2(IDENT_SEGMENT_S / dt)))
    f, h, coh = ident.mimo_frf(u[skip:], u[skip:], y[skip:], dt, nperseg=nper)
    keep = (f > 0) & (f <= min(100.0, 0.45 / dt))
    f, h, coh = f[keep], h[keep], coh[keep]
    inputs = ["table.command"] + ([f"{lab.force_channel}.command"] if force else [])
    outputs = ["table.disp", "table.acc"] + ([f"{lab.force_channel}.force"] if force else [])
    pairs = {f"{a}->{b}": ident.FrequencyResponse(f, h[:, j, i], coh[:, j])
             for i, a in enumerate(inputs) for j, b in enumerate(outputs)}
    disp = pairs["table.command->table.disp"]
    lo, hi = _band(lab, p)
    tf, err = ident.best_fit(disp, ((2, 4), (2, 3), (1, 3), (1, 2), (0, 2)), lo, hi, 3.0,
                             skip_failures=True)
    out = {"frf": disp, "model": tf, "delay_s": ident.coherence_weighted_delay(disp),
           "equivalent_delay_s": ident.equivalent_delay(disp, 0.5, 10.0),
           "fit_error_pct": err, "fit_band_hz": [lo, hi], "channel": "table",
           "input": "table displacement command, m" + (f"; {lab.force_channel} force command, N"
                                                        if force else ""),
           "output": "table LVDT, m; table accelerometer, m/s²" + (
               f"; {lab.force_channel} load cell, N" if force else ""),
           "pairs": pairs,
           "excitation": {"kind": "band-limited white noise, independent per channel",
                          "band_hz": [IDENT_BAND_HZ[0], f_hi], "table_rms_m": IDENT_TABLE_RMS_M,
                          "duration_s": IDENT_S, "seed": s,
                          **({"force_rms_n": IDENT_FORCE_RMS * cap} if force else {})},
           "assumptions": ("the specimen on the table, the realistic loading system of the lab "
                           "file (servo-controller, valve, oil column" + (
                               ", the force loop" if force else "") + ", sensor noise), no "
                           "compensator; H1 of every command -> reading with all channels "
                           f"excited at once; fit band {lo:g}-{hi:.3g} Hz")}
    if force:
        from .loading import force_loop
        fp = pairs[f"{lab.force_channel}.command->{lab.force_channel}.force"]
        out["plant"] = {"force_channel": lab.force_channel,
                        "force_equivalent_delay_ms": 1e3 * ident.equivalent_delay(fp, 0.5, 10.0),
                        "force_loop_model_delay_ms": 1e3 / force_loop(lab, p).omega}
    return out
