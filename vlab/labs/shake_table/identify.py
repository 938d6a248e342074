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

__all__ = ["rig_run", "identify", "rig_frf", "table_loop_frf", "IDENT_BAND_HZ", "FIT_BAND_HZ"]

#: excitation: length (s), Welch segment (s), white noise band (Hz), RMS of the table's
#: displacement command (m) and of the force command (fraction of the force capacity)
IDENT_S = 262.144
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


def rig_frf(lab, p: ParamSet, freq_hz: np.ndarray) -> np.ndarray:
    """The loading system's own linearisation, specimen on: every command → reading pair.

    Inputs: the table's displacement command (and the force channel's
    command); outputs: the table's LVDT, its accelerometer (and the force
    channel's load cell) — :func:`rig_run`'s, in its alignment (the reading
    at the end of the step the command is given in). Module docstring; with a
    force channel also its oil column on its transmission, its valve and the
    force loop (:class:`~vlab.controllers.effective_force.EffectiveForceControl`:
    P + I on the load cell, the measured piston velocity and ``τ_v`` × the top
    floor's acceleration fed forward).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    freq_hz : ndarray
        Frequencies, Hz (> 0).

    Returns
    -------
    ndarray, shape (nf, 2 or 3, 1 or 2), complex
        ``H[:, output, input]``: m/m, (m/s²)/m, N/m; m/N, (m/s²)/N, N/N.
    """
    from vlab.controllers.linear import PID
    from vlab.errors import InputError
    from vlab.linearisation import actuator_moments, hydraulic_rig_matrix, linearise

    from .loading import force_loop, table_servo_settings
    if p["table.control"] != "pid":
        raise InputError(f"table.control={p['table.control']}: the rig's linearisation models "
                         f"the PID table servo only (allowed: pid); three-variable control's "
                         f"is not built")
    from .specimen import actuator_specs, build_physical
    cfg = lab.cfg
    dt, _ = lab.loop_steps(p)
    model = build_physical(cfg, p).compile()
    joints = [cfg.table["joint"], *cfg.joints]
    M, C, K = linearise(model, joints)
    dof = [int(model.jnt_dofadr[model.joint(j).id]) for j in joints]
    L = actuator_moments(model)[:, dof]
    force = lab.force_channel is not None
    acts = ["table"] + ([lab.force_channel] if force else [])
    L = L[[model.actuator(a).id for a in acts]]
    specs = actuator_specs(cfg, p)
    kh = np.array([float(model.actuator_gainprm[model.actuator(a).id, 0]) for a in acts])
    umax0 = specs[0].voltage_limit_v
    st = table_servo_settings(p)
    pid = PID(st.kp, st.ki, st.kd, dt, limit=umax0)
    wd = -math.log(pid._a) / dt
    k_vf = st.velocity_feedforward / specs[0].velocity_capacity_m_s * umax0
    if force:
        fl = force_loop(lab, p)
    nv, nu = M.shape[0], len(acts)
    iq, iF, iu = 0, nv, nv + 3 * nu
    freq = np.asarray(freq_hz, float)
    out = np.empty((freq.size, 3 if force else 2, nu), complex)
    for k, f in enumerate(freq):
        sk = 2j * np.pi * f
        z = np.exp(sk * dt)
        A = hydraulic_rig_matrix(sk, (1.0 - 1.0 / z) / (sk * dt), M, C, K, L, kh, specs)
        B = np.zeros((A.shape[0], nu), complex)
        # table: u = PID (r − x) + k_vf (backward-difference velocity of r) − k_dp HP(F)
        c_pid = st.kp + st.ki / sk + st.kd * sk * wd / (sk + wd)
        A[iu, iu] = 1.0
        A[iu, iq] = c_pid
        A[iu, iF] = st.dp_gain * sk / (sk + 2 * np.pi * st.dp_highpass_hz)
        B[iu, 0] = c_pid + k_vf * (1.0 - 1.0 / z) / dt
        if force:                            # u = K_p (1 + ω_l/s)(f_c − F) + K_v (v_p + τ a_top)
            pi = fl.kp * (1.0 + fl.omega_leak / sk)
            A[iu + 1, iu + 1] = 1.0
            A[iu + 1, iF + 1] = pi
            A[iu + 1, iq:iq + nv] = -fl.kv * (sk * L[1] + fl.tau_v * sk * sk * np.ones(nv))
            B[iu + 1, 1] = pi
        w = np.linalg.solve(A, B)
        out[k, 0] = z * w[iq]
        out[k, 1] = z * sk * sk * w[iq]
        if force:
            out[k, 2] = z * w[iF + 1]
    return out


def table_loop_frf(lab, p: ParamSet, freq_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The table loop's own linearisation: command → LVDT and → accelerometer (:func:`rig_frf`).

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
    h = rig_frf(lab, p, freq_hz)
    return h[:, 0, 0], h[:, 1, 0]


def identify(lab, p: ParamSet, seed: Optional[int] = None) -> dict:
    """Identify the table (and force actuator) with the specimen on (``vlab identify``).

    Independent band-limited white noises (0–30 Hz; the table's displacement
    command 0.5 mm RMS, the force command 1 % of its capacity RMS; 262 s, :data:`IDENT_S`) on
    every channel at once, the realistic loading system with the specimen on
    (:func:`rig_run`); the matrix H1 (16 s segments, :data:`IDENT_SEGMENT_S`; the first second left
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
