"""berkeley-insulator's table loop, linearised: what ``vlab identify`` is checked against.

The rig of :class:`.loading.TableRig` (PID table servo) as linear equations at
each frequency (:func:`vlab.linearisation.hydraulic_rig_matrix`):

* the table platform and the insulator from the specimen file, linearised on
  the table's slide joint and the insulator's hinges
  (:func:`vlab.linearisation.linearise`: the platform's mass, the rollers'
  viscous damping, the porcelain chain's springs and dampers);
* the rollers' Coulomb friction ``F_c`` (the table joint's ``frictionloss``) as
  its statistical (random-input) describing function: for a zero-mean
  Gaussian velocity of RMS ``σ_v`` the least-squares linear model of
  ``F_c sgn(v)`` is the viscous ``c_eq = F_c sqrt(2/π)/σ_v`` (Booton; Stein's
  lemma);
* the oil column ``k_h (s_p − x)``, the piston driven by the valve's flow, the
  valve's orifice linearised about its operating point
  (:func:`vlab.linearisation.valve_operating_gains`), the spool lag;
* the servo: the discrete PID (:func:`vlab.controllers.linear.pid_step`: the
  integral's forward sum, the filtered backward-difference derivative), the
  velocity feed-forward of the reference generator's second-order backward
  difference, the differential-pressure force fed back through its Tustin
  high-pass; a zero-order hold on the valve command, the readings sampled at
  the end of the step (the controller uses the previous step's).

The operating point — ``σ_v`` and the valve's spool and load statistics — is
the identification's own: the one-sided spectrum of the identification's
command (:func:`.planning.identification_command`, Welch) through the linear
model, iterated with ``c_eq`` and ``(k_q, K_c)`` to a fixed point
(statistical linearisation, as :func:`vlab.linearisation.valve_operating_point`
iterates for flat noises).
"""

from __future__ import annotations

import math

import numpy as np

from vlab.params import ParamSet

__all__ = ["TableLoopModel", "table_frf", "identification_spectrum"]


class TableLoopModel:
    """The linear equations of berkeley-insulator's table with the insulator on (PID servo).

    Parameters
    ----------
    p : ParamSet

    Raises
    ------
    InputError
        Under ``table.control = tvc`` (the model is of the PID servo).
    """

    def __init__(self, p: ParamSet):
        from vlab.errors import InputError
        from vlab.linearisation import actuator_moments, linearise

        from .loading import table_servo_settings
        from .parameters import actuator_specs, loop_steps
        from .specimen import build_physical
        if p["table.control"] != "pid":
            raise InputError(f"table.control={p['table.control']}: the table's linearisation "
                             f"models the PID servo only (allowed: pid)")
        self.dt, _ = loop_steps(p)
        model = build_physical(p).compile()
        joints = [model.joint(j).name for j in range(model.njnt)]
        if joints[0] != "table":
            raise InputError("the specimen file's first joint must be the table's slide joint")
        self.M, self.C, self.K = linearise(model, joints)
        self.L = actuator_moments(model)[[model.actuator("table").id]]
        self.specs = actuator_specs(p)
        self.kh = np.array([float(model.actuator_gainprm[model.actuator("table").id, 0])])
        self.friction_n = float(model.dof_frictionloss[model.jnt_dofadr[model.joint("table").id]])
        self.st = table_servo_settings(p)
        spec = self.specs[0]
        self.k_vf = self.st.velocity_feedforward / spec.velocity_capacity_m_s * spec.voltage_limit_v
        from vlab.controllers.linear import PID
        self.pid_a = PID(self.st.kp, self.st.ki, self.st.kd, self.dt,
                         limit=spec.voltage_limit_v)._a
        self.nv = self.M.shape[0]

    def solve(self, freq_hz: np.ndarray, c_eq: float = 0.0, valve_gains=None) -> np.ndarray:
        """Every unknown of the rig's system per unit command, ``(nf, nv + 4)``.

        Unknowns as :func:`~vlab.linearisation.hydraulic_rig_matrix`'s (joints, oil
        force, piston, spool, valve command), at the step's start (the readings are ``z``
        × these).

        Parameters
        ----------
        freq_hz : ndarray
            Frequencies, Hz (> 0).
        c_eq : float
            The Coulomb friction's equivalent viscous damping on the table joint, N·s/m.
        valve_gains : tuple, optional
            ``(k_q, K_c)`` of the valve (:func:`~vlab.linearisation.valve_operating_gains`).
        """
        from vlab.linearisation import hydraulic_rig_matrix
        st, dt, nv = self.st, self.dt, self.nv
        C = self.C.copy()
        C[0, 0] += c_eq
        iF, iu = nv, nv + 3
        freq = np.asarray(freq_hz, float)
        out = np.empty((freq.size, nv + 4), complex)
        w_hp = 2 * math.pi * st.dp_highpass_hz
        a = self.pid_a
        for k, f in enumerate(freq):
            sk = 2j * np.pi * f
            zi = np.exp(-sk * dt)                                 # z⁻¹
            A = hydraulic_rig_matrix(sk, (1.0 - zi) / (sk * dt), self.M, C, self.K, self.L,
                                     self.kh, self.specs, valve_gains)
            b = np.zeros(A.shape[0], complex)
            # u = PID(r − x) + k_vf v_ref(r) − k_dp HP(F), the discrete forms of the kernels
            c_pid = (st.kp + st.ki * dt / (1.0 - zi)
                     + st.kd * (1.0 - a) * (1.0 - zi) / dt / (1.0 - a * zi))
            sw = 2.0 / dt * (1.0 - zi) / (1.0 + zi)               # Tustin's s
            A[iu, iu] = 1.0
            A[iu, 0] = c_pid
            A[iu, iF] = st.dp_gain * sw / (sw + w_hp)
            b[iu] = c_pid + self.k_vf * (3.0 - 4.0 * zi + zi * zi) / (2.0 * dt)
            out[k] = np.linalg.solve(A, b)
        return out

    def operating_point(self, cmd_freq_hz: np.ndarray, cmd_psd: np.ndarray,
                        iterations: int = 60) -> dict:
        """``c_eq`` and the valve's ``(k_q, K_c)`` at the statistics the command gives them.

        Parameters
        ----------
        cmd_freq_hz, cmd_psd : ndarray
            The command's one-sided spectral density, m²/Hz, on an even grid (> 0 Hz).
        iterations : int
            At most.

        Returns
        -------
        dict
            ``c_eq_n_s_m``, ``velocity_rms_m_s``, ``valve_gains``, ``spool_rms``,
            ``load_pressure_rms_pa``, ``iterations``, ``converged``.
        """
        from vlab.linearisation import valve_operating_gains
        f = np.asarray(cmd_freq_hz, float)
        dens = np.asarray(cmd_psd, float) * (f[1] - f[0])
        nv, area = self.nv, self.specs[0].piston_area_m2
        c_eq, gains = 0.0, (np.ones(1), np.zeros(1))
        sv = math.inf
        converged = False
        for it in range(1, iterations + 1):
            w = self.solve(f, c_eq, gains)
            hv = 2j * np.pi * f * w[:, 0]
            hx, hp = w[:, nv + 2], w[:, nv] / area
            sv = float(np.sqrt(np.sum(np.abs(hv) ** 2 * dens)))
            sx = np.sqrt(np.sum(np.abs(hx) ** 2 * dens))
            sp = np.sqrt(np.sum(np.abs(hp) ** 2 * dens))
            cov = np.sum(np.real(hx * np.conj(hp)) * dens)
            new_c = self.friction_n * math.sqrt(2.0 / math.pi) / sv
            new_g = valve_operating_gains(self.specs, [sx], [sp], [cov])
            done = (abs(new_c - c_eq) <= 1e-5 * new_c
                    and np.allclose(new_g[1], gains[1], rtol=1e-4, atol=0))
            c_eq, gains = new_c, new_g
            if done:
                converged = True
                break
        return {"c_eq_n_s_m": c_eq, "velocity_rms_m_s": sv, "valve_gains": gains,
                "spool_rms": float(sx[0] if np.ndim(sx) else sx),
                "load_pressure_rms_pa": float(sp), "iterations": it, "converged": converged}


def identification_spectrum(p: ParamSet, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """The one-sided spectral density of :func:`.planning.identify`'s command, m²/Hz (Welch).

    The command itself (the same seed and length), 16 s segments; the grid from its
    first line above 0 Hz.

    Parameters
    ----------
    p : ParamSet
    seed : int
        The identification's seed.

    Returns
    -------
    freq_hz, psd : ndarray
        Hz and m²/Hz.
    """
    from scipy import signal

    from . import planning
    from .parameters import loop_steps
    dt, _ = loop_steps(p)
    cmd = planning.identification_command(p, int(round(planning.IDENT_S / dt)), seed)
    f, psd = signal.welch(cmd, fs=1.0 / dt, nperseg=int(round(16.384 / dt)))
    return f[1:], psd[1:]


def table_frf(p: ParamSet, freq_hz: np.ndarray, operating_point=None,
              seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """Command → LVDT and → accelerometer of the linearised table at the identification's point.

    Parameters
    ----------
    p : ParamSet
    freq_hz : ndarray
        Frequencies, Hz (> 0).
    operating_point : dict, optional
        Filled with :meth:`TableLoopModel.operating_point`'s figures.
    seed : int
        The identification's seed (its command's spectrum).

    Returns
    -------
    H_disp, H_acc : ndarray (complex)
        m/m and (m/s²)/m, in :func:`.planning.rig_run`'s alignment (the reading at the
        end of the step the command is given in).
    """
    m = TableLoopModel(p)
    op = m.operating_point(*identification_spectrum(p, seed))
    if operating_point is not None:
        operating_point.update(op)
    freq = np.asarray(freq_hz, float)
    w = m.solve(freq, op["c_eq_n_s_m"], op["valve_gains"])
    z = np.exp(2j * np.pi * freq * m.dt)
    s2 = (2j * np.pi * freq) ** 2
    return z * w[:, 0], z * s2 * w[:, 0]
