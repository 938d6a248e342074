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
leakage ``C_l``; the orifice's pressure drop linearised at rest, or — what the
identification is checked against — about the spool and load statistics the
identification's own excitation gives, :func:`rig_frf`), the spool
lag ``τ_v``, the servo-controller (PID with its derivative filter, velocity
feed-forward of the backward-difference command velocity, the high-passed
oil-column force fed back) and the loop's sample-and-hold (a zero-order hold
on the valve command; the sampled measurement at the end of the step; a
velocity transducer reads the last physics step's mean velocity, as MuJoCo's
Euler and implicitfast integrators give it).
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from vlab.params import ParamSet

__all__ = ["rig_run", "identify", "rig_frf", "table_loop_frf", "identification_excitation",
           "IDENT_BAND_HZ", "FIT_BAND_HZ"]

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


def identification_excitation(lab, p: ParamSet) -> tuple[np.ndarray, float]:
    """What :func:`identify` drives each input with: RMS per input and the noise's upper edge.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet

    Returns
    -------
    rms : ndarray (1 or 2)
        The table's displacement command (m) and the force command (N), RMS.
    f_hi : float
        The flat band's upper edge, Hz (from 0).
    """
    from .specimen import actuator_specs
    dt, _ = lab.loop_steps(p)
    rms = [IDENT_TABLE_RMS_M]
    if lab.force_channel is not None:
        rms.append(IDENT_FORCE_RMS * actuator_specs(lab.cfg, p)[1].force_capacity_n)
    return np.array(rms), min(IDENT_BAND_HZ[1], 0.45 / dt)


class _Rig:
    """The rig's linear equations (:func:`rig_frf`): solved per frequency for every input."""

    def __init__(self, lab, p: ParamSet):
        from vlab.controllers.linear import PID
        from vlab.errors import InputError
        from vlab.linearisation import actuator_moments, linearise

        from .loading import force_loop, table_servo_settings
        if p["table.control"] != "pid":
            raise InputError(f"table.control={p['table.control']}: the rig's linearisation models "
                             f"the PID table servo only (allowed: pid); three-variable control's "
                             f"is not built")
        from .specimen import actuator_specs, build_physical, integrator_name
        cfg = lab.cfg
        self.dt, self.dtp = lab.loop_steps(p)
        spec = build_physical(cfg, p)
        #: MuJoCo's Euler and implicitfast update the position with the new velocity,
        #: x_{n+1} = x_n + h v_{n+1}: the velocity a sensor reads is the last physics step's
        #: mean, (1 − e^{−sh})/(sh) × the true one (half a step late); RK4's is the state's
        self.mean_velocity = integrator_name(cfg, spec) != "rk4"
        model = spec.compile()
        joints = [cfg.table["joint"], *cfg.joints]
        self.M, self.C, self.K = linearise(model, joints)
        dof = [int(model.jnt_dofadr[model.joint(j).id]) for j in joints]
        L = actuator_moments(model)[:, dof]
        self.force = lab.force_channel is not None
        acts = ["table"] + ([lab.force_channel] if self.force else [])
        self.L = L[[model.actuator(a).id for a in acts]]
        self.specs = actuator_specs(cfg, p)[:len(acts)]
        self.kh = np.array([float(model.actuator_gainprm[model.actuator(a).id, 0]) for a in acts])
        umax0 = self.specs[0].voltage_limit_v
        self.st = st = table_servo_settings(p)
        self.wd = -math.log(PID(st.kp, st.ki, st.kd, self.dt, limit=umax0)._a) / self.dt
        self.k_vf = st.velocity_feedforward / self.specs[0].velocity_capacity_m_s * umax0
        self.fl = force_loop(lab, p) if self.force else None
        self.nv, self.nu = self.M.shape[0], len(acts)

    def solve(self, freq_hz: np.ndarray, valve_gains=None) -> np.ndarray:
        """Every unknown of :func:`~vlab.linearisation.hydraulic_rig_matrix` per input, (nf, n, nu)."""
        from vlab.linearisation import hydraulic_rig_matrix
        st, dt, nv, nu, L = self.st, self.dt, self.nv, self.nu, self.L
        iq, iF, iu = 0, nv, nv + 3 * nu
        freq = np.asarray(freq_hz, float)
        out = np.empty((freq.size, nv + 4 * nu, nu), complex)
        for k, f in enumerate(freq):
            sk = 2j * np.pi * f
            z = np.exp(sk * dt)
            A = hydraulic_rig_matrix(sk, (1.0 - 1.0 / z) / (sk * dt), self.M, self.C, self.K, L,
                                     self.kh, self.specs, valve_gains)
            B = np.zeros((A.shape[0], nu), complex)
            # table: u = PID (r − x) + k_vf (backward-difference velocity of r) − k_dp HP(F)
            c_pid = st.kp + st.ki / sk + st.kd * sk * self.wd / (sk + self.wd)
            A[iu, iu] = 1.0
            A[iu, iq] = c_pid
            A[iu, iF] = st.dp_gain * sk / (sk + 2 * np.pi * st.dp_highpass_hz)
            B[iu, 0] = c_pid + self.k_vf * (1.0 - 1.0 / z) / dt
            if self.force:           # u = K_p (1 + ω_l/s)(f_c − F) + K_v (v_p + τ a_top)
                fl = self.fl
                pi = fl.kp * (1.0 + fl.omega_leak / sk)
                v_read = sk * ((1.0 - np.exp(-sk * self.dtp)) / (sk * self.dtp)
                               if self.mean_velocity else 1.0)
                A[iu + 1, iu + 1] = 1.0
                A[iu + 1, iF + 1] = pi
                A[iu + 1, iq:iq + nv] = -fl.kv * (v_read * L[1] + fl.tau_v * sk * sk * np.ones(nv))
                B[iu + 1, 1] = pi
            out[k] = np.linalg.solve(A, B)
        return out

    def operating_point(self, rms: np.ndarray, f_hi: float) -> dict:
        """The valves' ``(k_q, K_c)`` at the statistics the excitation itself gives them.

        Independent flat-spectrum noises (0 … ``f_hi``) on the inputs
        (:func:`vlab.linearisation.valve_operating_point`: the spools' and load pressures'
        variances and covariances integrated over the band, iterated to a fixed point).
        """
        from vlab.linearisation import valve_operating_point
        return valve_operating_point(self.solve, self.specs, rms, (0.0, f_hi), self.nv)


def rig_frf(lab, p: ParamSet, freq_hz: np.ndarray, excitation=None,
            operating_point: Optional[dict] = None) -> np.ndarray:
    """The loading system's own linearisation, specimen on: every command → reading pair.

    Inputs: the table's displacement command (and the force channel's
    command); outputs: the table's LVDT, its accelerometer (and the force
    channel's load cell) — :func:`rig_run`'s, in its alignment (the reading
    at the end of the step the command is given in). Module docstring; with a
    force channel also its oil column on its transmission, its valve and the
    force loop (:class:`~vlab.controllers.effective_force.EffectiveForceControl`:
    P + I on the load cell, the measured piston velocity and ``τ_v`` × the top
    floor's acceleration fed forward).

    The valves' orifices are linearised about an operating point: at rest (a
    closed spool, no load: no pressure–flow term) by default; with
    ``excitation`` about the spool and load statistics that excitation gives
    (:meth:`_Rig.operating_point`) — a spool that moves sees the load's
    pressure drop, ``K_c = Q_max E|x_v|/(2P_s)``, an extra leakage the force
    loop's integral does not cancel.

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    freq_hz : ndarray
        Frequencies, Hz (> 0).
    excitation : tuple (rms, f_hi), optional
        Independent flat-spectrum noises on the inputs (:func:`identification_excitation`).
    operating_point : dict, optional
        Filled with the operating point (``valve_gains``, ``spool_rms``,
        ``load_pressure_rms_pa``) when ``excitation`` is given.

    Returns
    -------
    ndarray, shape (nf, 2 or 3, 1 or 2), complex
        ``H[:, output, input]``: m/m, (m/s²)/m, N/m; m/N, (m/s²)/N, N/N.
    """
    rig = _Rig(lab, p)
    gains = None
    if excitation is not None:
        op = rig.operating_point(*excitation)
        gains = op["valve_gains"]
        if operating_point is not None:
            operating_point.update(op)
    freq = np.asarray(freq_hz, float)
    w = rig.solve(freq, gains)
    z = np.exp(2j * np.pi * freq * rig.dt)[:, None]
    s2 = (2j * np.pi * freq[:, None]) ** 2
    nv = rig.nv
    out = np.empty((freq.size, 3 if rig.force else 2, rig.nu), complex)
    out[:, 0] = z * w[:, 0]
    out[:, 1] = z * s2 * w[:, 0]
    if rig.force:
        out[:, 2] = z * w[:, nv + 1]
    return out


def table_loop_frf(lab, p: ParamSet, freq_hz: np.ndarray,
                   excitation=None) -> tuple[np.ndarray, np.ndarray]:
    """The table loop's own linearisation: command → LVDT and → accelerometer (:func:`rig_frf`).

    Parameters
    ----------
    lab : ShakeTableLab
    p : ParamSet
    freq_hz : ndarray
        Frequencies, Hz (> 0).
    excitation : tuple (rms, f_hi), optional
        As :func:`rig_frf`'s: the operating point of the valves' orifices.

    Returns
    -------
    H_disp, H_acc : ndarray (complex)
        m/m and (m/s²)/m.
    """
    h = rig_frf(lab, p, freq_hz, excitation)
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

    dt, _ = lab.loop_steps(p)
    s = 11 if seed is None else int(seed)
    n = int(round(IDENT_S / dt))
    rms, f_hi = identification_excitation(lab, p)
    force = lab.force_channel is not None
    u = np.column_stack([ident.band_limited_noise(n, dt, f_hi, rms=r, seed=s + 97 * i)
                         for i, r in enumerate(rms)])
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
                          **({"force_rms_n": float(rms[1])} if force else {})},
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
