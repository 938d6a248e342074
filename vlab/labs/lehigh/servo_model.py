"""The Lehigh rig's three servo loops linearised with the specimen on (``vlab identify``'s check).

:func:`servo_matrix_frf` builds the loops from the specimen file itself, as
the shake-table kind's ``rig_frf`` does: the DBF linearised over all its
joints (:func:`vlab.linearisation.linearise`: floors and bracing, the frame's
and the bracings' tendons), the three oil columns on their transmissions
(:func:`vlab.linearisation.actuator_moments`, the file's ``k_h``), the
pistons driven by the valves' flow with the orifices linearised about the
operating point the identification's noise gives them
(:func:`vlab.linearisation.valve_operating_gains`), the spool lags, each inner
servo-loop (P on its LVDT, the high-passed load cell fed back:
:class:`~vlab.loading.servo.TableServo`), a zero-order hold on the valve
commands and the readings at the end of the step. The MR dampers, held at
the identification's command, enter as their describing functions ``k_eq +
jω c_eq`` on their strokes (the bracing DOF minus the floor below).
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from vlab.params import ParamSet

__all__ = ["servo_matrix_frf", "damper_impedance", "identification_excitation"]


def identification_excitation(lab, p: ParamSet) -> tuple[float, float, float]:
    """``(rms_m, f_lo, f_hi)``: each command's noise in :func:`.commissioning.servo_identification_run`.

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    """
    dt, _ = lab.loop_steps(p)
    return float(p["identification.rms_m"]), 0.1, min(50.0, 0.4 / dt)


class _Loops:
    """The rig's linear equations (:func:`~vlab.linearisation.hydraulic_rig_matrix`, the servos)."""

    def __init__(self, lab, p: ParamSet):
        from vlab.linearisation import actuator_moments, linearise
        from vlab.labs.lehigh.parameters import ACTUATORS
        self.dt, _ = lab.loop_steps(p)
        model = lab.build_physical(p).compile()
        joints = [model.joint(j).name for j in range(model.njnt)]
        M, C, K = linearise(model, joints)
        dof = [int(model.jnt_dofadr[model.joint(j).id]) for j in joints]
        #: each damper's stroke as a row over the joints (the bracing DOF minus the floor below)
        self.strokes = np.zeros((len(lab.case.damper_floors), len(joints)))
        for j, fl in enumerate(lab.case.damper_floors):
            self.strokes[j, joints.index(f"brace{fl}")] = 1.0
            if fl > 1:
                self.strokes[j, joints.index(f"floor{fl - 1}")] = -1.0
        #: ``f(freq_hz) -> (n_dampers,)`` complex: each damper's force per stroke (None: removed)
        self.damper = None
        self.M, self.C, self.K = M, C, K
        ids = [model.actuator(a).id for a in ACTUATORS]
        self.L = actuator_moments(model)[ids][:, dof]
        self.kh = np.array([float(model.actuator_gainprm[a, 0]) for a in ids])
        self.specs = lab.actuator_specs(p)
        # each LVDT: the joint its jointpos sensor reads
        self.lvdt = [joints.index(model.joint(int(model.sensor(f"floor{i}_lvdt").objid[0])).name)
                     for i in range(1, 4)]
        self.kp, self.k_dp = p["servo.kp"], p["servo.dp_gain"]
        self.w_hp = 2 * np.pi * p["servo.dp_highpass_hz"]
        self.nv, self.nu = M.shape[0], 3

    def solve(self, freq_hz, valve_gains=None) -> np.ndarray:
        """Every unknown per command, (nf, nv + 12, 3)."""
        from vlab.linearisation import hydraulic_rig_matrix
        nv, nu, dt = self.nv, self.nu, self.dt
        iF, iu = nv, nv + 3 * nu
        freq = np.asarray(freq_hz, float)
        out = np.empty((freq.size, nv + 4 * nu, nu), complex)
        for k, f in enumerate(freq):
            sk = 2j * np.pi * f
            z = np.exp(sk * dt)
            A = hydraulic_rig_matrix(sk, (1.0 - 1.0 / z) / (sk * dt), self.M, self.C, self.K,
                                     self.L, self.kh, self.specs, valve_gains)
            if self.damper is not None:
                e = self.strokes
                A[:nv, :nv] += e.T @ (self.damper(f)[:, None] * e)
            B = np.zeros((A.shape[0], nu), complex)
            for a in range(nu):                      # u = k_p (r − x_lvdt) − k_dp HP(F)
                A[iu + a, iu + a] = 1.0
                A[iu + a, self.lvdt[a]] += self.kp
                A[iu + a, iF + a] = self.k_dp * sk / (sk + self.w_hp)
                B[iu + a, a] = self.kp
            out[k] = np.linalg.solve(A, B)
        return out


def damper_impedance(lab, p: ParamSet, freq_hz, amplitude_m: float, volts: float) -> np.ndarray:
    """Each MR damper's force per stroke at a harmonic stroke, N/m, shape ``(nf, n_dampers)``.

    The damper model's own describing function
    (:func:`vlab.labs.lehigh.planning.damper_equivalent`: its law driven through
    ``X sin ωt`` with ``volts`` held), ``k_eq + jω c_eq``, at each frequency; the
    dampers are identical.

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    freq_hz : array_like
        Frequencies, Hz (> 0).
    amplitude_m : float
        Stroke amplitude, m.
    volts : float
        Command held on the dampers' current drivers, V.
    """
    from vlab.labs.lehigh.planning import damper_equivalent
    out = []
    for f in np.atleast_1d(np.asarray(freq_hz, float)):
        k_eq, c_eq = damper_equivalent(lab, p, amplitude_m, float(f), volts)
        out.append(k_eq + 2j * np.pi * f * c_eq)
    return np.repeat(np.array(out)[:, None], lab.n_dampers, axis=1)


def _interpolated(grid, values):
    """``f -> values`` interpolated in log frequency (real and imaginary parts), per damper."""
    lg = np.log(grid)

    def at(f):
        x = np.log(f)
        return np.array([np.interp(x, lg, v.real) + 1j * np.interp(x, lg, v.imag)
                         for v in values.T])
    return at


def servo_matrix_frf(lab, p: ParamSet, freq_hz: np.ndarray, dampers: bool = True,
                     excitation=None, operating_point: Optional[dict] = None) -> np.ndarray:
    """The three servo loops with the specimen on: command j → LVDT i (module docstring).

    The MR dampers (``dampers``) at the identification's command
    (:func:`.commissioning.identification_damper_command`) as their own describing functions
    (:func:`damper_impedance`) at the stroke amplitude the excitation gives them (√2 × the
    stroke's RMS in the linear model, one refinement from 0.1 mm; at rest 0.1 mm) — below a
    fraction of a millimetre the damper is in its pre-yield range, where the describing
    function hardly depends on the amplitude (a linear viscoelastic element).

    Parameters
    ----------
    lab : LehighLab
    p : ParamSet
    freq_hz : ndarray
        Frequencies, Hz (> 0).
    dampers : bool
        With the MR dampers (else removed).
    excitation : tuple (rms_m, f_lo, f_hi), optional
        Independent flat-spectrum noises on the three commands
        (:func:`identification_excitation`): the valves' orifices are linearised about the
        spool and load statistics they give (default: at rest), and the dampers at the stroke
        they give.
    operating_point : dict, optional
        Filled with ``valve_gains``, ``spool_rms``, ``load_pressure_rms_pa`` and
        ``damper_amplitude_m`` when ``excitation`` is given.

    Returns
    -------
    ndarray, shape (nf, 3, 3), complex
        ``H[:, lvdt, command]``, m/m, in the run's alignment (the reading at the end of the
        step the command is given in).
    """
    from vlab.labs.lehigh.commissioning import identification_damper_command
    from vlab.linearisation import valve_operating_point
    loops = _Loops(lab, p)
    freq = np.asarray(freq_hz, float)
    volts = identification_damper_command(p)
    amplitude = 1.0e-4
    gains = None
    if excitation is not None:
        rms, f_lo, f_hi = excitation
        grid = np.geomspace(min(f_lo, freq.min()), max(f_hi, freq.max()), 30)
        if dampers:
            loops.damper = _interpolated(grid, damper_impedance(lab, p, grid, amplitude, volts))
        op = valve_operating_point(loops.solve, loops.specs, np.full(3, rms), (f_lo, f_hi),
                                   loops.nv)
        gains = op["valve_gains"]
        if dampers:
            band = f_lo + (np.arange(1000) + 0.5) * (f_hi - f_lo) / 1000
            stroke = np.einsum("dq,fqi->fdi", loops.strokes, loops.solve(band, gains)[:, :loops.nv])
            var = np.sum(np.abs(stroke) ** 2, axis=(0, 2)) * rms ** 2 / 1000
            amplitude = float(np.sqrt(2.0 * np.max(var)))
            op["damper_amplitude_m"] = amplitude
        if operating_point is not None:
            operating_point.update(op)
    if dampers:
        table = damper_impedance(lab, p, freq, amplitude, volts)
        loops.damper = lambda f: table[int(np.argmin(np.abs(freq - f)))]
    w = loops.solve(freq, gains)
    z = np.exp(2j * np.pi * freq * loops.dt)[:, None, None]
    return z * w[:, loops.lvdt, :]
