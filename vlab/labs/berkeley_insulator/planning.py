"""berkeley-insulator before lab time: the demands ``vlab plan`` predicts from the reference simulation."""

from __future__ import annotations

import math
import warnings
from typing import Optional

import numpy as np

from vlab.demand_plan import Demand, actuator_demands

__all__ = ["plan_demands", "identify", "identification_command", "rig_run",
           "insulator_impedance", "stability"]


def plan_demands(p, ground: np.ndarray, dt: float):
    """berkeley-insulator's demands for ``vlab plan`` (:meth:`vlab.labs.kind.LabKind.plan_demands`)."""
    from vlab.labs import berkeley_insulator as bi
    from vlab.loading.table import displacement_reference
    lin = bi.linear_reference(p, ground)
    u = lin["support.disp"]
    xg, vg, _ = displacement_reference(ground, dt, p["table.highpass_hz"])
    xt = xg + u                                   # the table's target: ground + support top
    vt = np.gradient(xt, dt)
    at = np.gradient(vt, dt)
    # platform inertia, roller damping, the insulator's base force on the table (+ Coulomb)
    f_lin = p["table.platform_mass"] * at + p["table.roller_damping"] * vt - lin["insulator.base_force"]
    strain = np.abs(lin["insulator.base_strain"])
    (spec,) = bi.actuator_specs(p)

    def demands(scale: float) -> list[Demand]:
        f = scale * f_lin + p["table.friction"] * np.sign(vt)
        return (actuator_demands("table", spec, scale * xt, scale * vt, f)
                + [Demand("insulator.base_strain", scale * strain,
                          p["insulator.failure_strain"], "-")])
    return demands, False


# ---------------------------------------------------------------------------------- identify
#: identification: length (s), Welch segment (s), the fit band (Hz: the support's
#: 1.9–10 Hz and the insulator's ≈ 5 Hz inside it, as the commissioning's fit)
IDENT_S = 262.144
IDENT_SEGMENT_S = 16.384
IDENT_BAND_HZ = (0.5, 20.0)
#: the band the lab uses, what the identification is checked over (tests): 0.5 Hz to 1.25 ×
#: the whole structure's second mode (table, support and insulator: 5.1 and 9.6 Hz), as the
#: shake-table kind's rule
CHECK_BAND_HZ = (0.5, 12.0)


def identification_command(p, n: int, seed: int) -> np.ndarray:
    """The commissioning's excitation: band-limited random motion, ≈ 0.15 g RMS, 0.3–40 Hz.

    Its drift-free displacement (:func:`vlab.loading.table.displacement_reference`), m.
    """
    from scipy import signal

    from vlab.labs import berkeley_insulator as bi
    from vlab.loading.table import displacement_reference
    dt, _ = bi.loop_steps(p)
    b, a = signal.butter(4, [0.3, min(40.0, 0.4 / dt)], btype="band", fs=1 / dt)
    acc = signal.lfilter(b, a, np.random.default_rng(seed).standard_normal(n))
    acc *= 1.5 / np.std(acc)
    cmd, _, _ = displacement_reference(acc, dt, 0.3)
    return cmd


def rig_run(p, command: np.ndarray, seed: int, compensator=None) -> tuple[np.ndarray, np.ndarray]:
    """The table with the insulator on, driven by ``command`` (m); LVDT (m) and accelerometer (m/s²).

    With a ``compensator`` (reset already), ``command`` is its target, as in the test.
    """
    from vlab.labs import berkeley_insulator as bi
    n = len(command)
    dt, _ = bi.loop_steps(p)
    rig = bi.TableRig(p, n, np.random.default_rng(seed), specimen=True)
    x, a = np.empty(n), np.empty(n)
    for k in range(n):
        c = command[k]
        if compensator is not None:
            c = compensator.step((k + 1) * dt, c, rig.x_meas)
        rig.drive(c)
        rig.specimen.advance()
        rig.measure(k + 1)
        x[k], a[k] = rig.x_meas, rig.a_meas
    return x, a


def identify(p, seed: Optional[int] = None) -> dict:
    """Identify berkeley-insulator's table with the insulator on (``vlab identify``).

    The commissioning's excitation (:func:`identification_command`) on the
    table command, the table under its controller (``table.control``) with
    the insulator mounted (:class:`.loading.TableRig`), sensors with noise;
    H1 of command → LVDT and command → table accelerometer (262 s, 16 s segments:
    the insulator's resonance near 5 Hz is sharp, 4 s segments bias it by ≈ 7 %, 5°;
    and below 1 Hz, where the command's displacement spectrum falls steeply, 8 s
    segments' leakage biases the accelerometer's response low, by 9 % at 0.85 Hz;
    the friction's distortion needs the averages), the displacement loop fitted by a
    rational model over 0.5–20 Hz. Checked (tests) against the table's own
    linearisation (:mod:`.table_model`) over :data:`CHECK_BAND_HZ`.

    Parameters
    ----------
    p : ParamSet
    seed : int, optional
        Seed of the excitation (sensor noise ``seed + 1``); 7 by default, the commissioning's.

    Returns
    -------
    dict
        As :meth:`vlab.labs.kind.LabKind.identify`, with ``pairs``.
    """
    from vlab import identification as ident
    from vlab.labs import berkeley_insulator as bi
    dt, _ = bi.loop_steps(p)
    s = 7 if seed is None else int(seed)
    n = int(round(IDENT_S / dt))
    cmd = identification_command(p, n, s)
    x, a = rig_run(p, cmd, s + 1)
    nper = int(round(IDENT_SEGMENT_S / dt))
    skip = int(round(1.0 / dt))
    fmax = min(50.0, 0.45 / dt)
    disp = ident.h1_frf(cmd[skip:], x[skip:], dt, nperseg=nper, fmax=fmax)
    acc = ident.h1_frf(cmd[skip:], a[skip:], dt, nperseg=nper, fmax=fmax)
    lo, hi = IDENT_BAND_HZ[0], min(IDENT_BAND_HZ[1], 0.4 / dt)
    tf, err = ident.best_fit(disp, ((2, 4), (2, 3), (1, 2), (0, 2)), lo, hi, 3.0)
    delay = ident.coherence_weighted_delay(disp)
    return {"frf": disp, "model": tf, "delay_s": delay,
            "equivalent_delay_s": ident.equivalent_delay(disp, 0.5, 10.0),
            "fit_error_pct": err, "fit_band_hz": [lo, hi], "channel": "table",
            "input": "table displacement command, m",
            "output": "table LVDT, m, and table accelerometer, m/s²",
            "pairs": {"table.command->table.disp": disp, "table.command->table.acc": acc},
            "plant": {"control": p["table.control"]},
            "excitation": {"kind": "band-limited random motion (the commissioning's)",
                           "band_hz": [0.3, min(40.0, 0.4 / dt)], "acc_rms_m_s2": 1.5,
                           "duration_s": IDENT_S, "seed": s},
            "assumptions": ("the insulator mounted on the table (the specimen on), the table "
                            f"under its {p['table.control']} controller with friction; H1 of "
                            f"command -> LVDT and accelerometer; fit band {lo:g}-{hi:g} Hz")}


# --------------------------------------------------------------------------------- stability
STABILITY_ASSUMPTIONS = ("displacement partition: the support computed (linear SDOF), the "
                         "insulator physical, linearised from its MuJoCo model at rest (the "
                         "conventional test's linearisation less the support); a pure delay on "
                         "the table's displacement; friction and the valve law left out")
#: the table target of the delay measurement: band-limited random motion, as the identification
LOOP_S = 16.384


def insulator_impedance(p):
    """``z(s)``: the insulator's base force per unit support-top displacement, N/m.

    The Schur complement of the linearised conventional test (support +
    insulator, :func:`.reference.linearised_conventional`) onto the support's
    DOF, less the support's own ``m s² + c s + k``: what the load cell feeds
    back to the computed support.
    """
    from vlab.labs import berkeley_insulator as bi
    lin = bi.linearised_conventional(p).structure
    sup = bi.support_structure(p)
    M, C, K = lin.M, lin.C, lin.K
    m0, c0, k0 = float(sup.M[0, 0]), float(sup.C[0, 0]), float(sup.K[0, 0])

    def z(s):
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        D = (M[None] * s[:, None, None] + C[None]) * s[:, None, None] + K[None]
        x = np.linalg.solve(D[:, 1:, 1:], D[:, 1:, :1])[..., 0]
        return D[:, 0, 0] - np.einsum("fi,fi->f", D[:, 0, 1:], x) - (m0 * s * s + c0 * s + k0)

    return z


def stability(p, compensator=None, seed: Optional[int] = None, n_samples: int = 200,
              scheduler: Optional[str] = None) -> dict:
    """Delay stability of berkeley-insulator's partition (``vlab stability``).

    The critical pure delay of ``D_s(s) + z(s) e^{−sτ} = 0`` (the computed
    support ``D_s``, the insulator's impedance :func:`insulator_impedance`;
    :func:`vlab.stability.critical_delay_interface`): ``inf`` when the loop
    gain ``|z/D_s|`` stays below one, as it does for the shipped insulator on
    its support — no delay destabilises the partition. The expected delay:
    the compensated table's phase delay (target → LVDT, insulator on,
    :func:`rig_run`) at the crossing frequency, or at the whole structure's
    first mode when there is none.

    Parameters
    ----------
    p : ParamSet
    compensator : str or None
        The table's compensator (default: the preset's, ``feedforward-error``).
    seed : int, optional
        Seed of the delay measurement's excitation.
    n_samples, scheduler
        Unused: the preset declares no parameter uncertainty.
    """
    from vlab.labs import berkeley_insulator as bi
    from vlab.labs import get_preset
    from vlab.controllers.base import Compensator
    from vlab.controllers.feedforward_error import FeedforwardError
    from vlab.planning import compensator_factory, loop_delay_figures
    from vlab.stability import critical_delay_interface
    comp = compensator_factory(get_preset("berkeley-insulator"), compensator)()
    name = getattr(comp, "name", type(comp).__name__)
    sup = bi.support_structure(p)
    z = insulator_impedance(p)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tau, f_cr = critical_delay_interface(sup.M, sup.C, sup.K, 0, z)
    note = "; ".join(str(w.message) for w in caught if issubclass(w.category, RuntimeWarning))
    w = 2 * np.pi * np.geomspace(0.05, 200.0, 4000)
    m0, c0, k0 = float(sup.M[0, 0]), float(sup.C[0, 0]), float(sup.K[0, 0])
    gain = np.abs(z(1j * w) / (m0 * (1j * w) ** 2 + c0 * 1j * w + k0))
    finite = math.isfinite(tau)
    f_read = f_cr if finite else float(bi.coupled_frequencies(p)[0][0])
    needs_model = not isinstance(comp, FeedforwardError) and type(comp) is not Compensator
    comp.reset(bi.table_plant_model(p, with_model=needs_model))
    dt, _ = bi.loop_steps(p)
    s = 21 if seed is None else int(seed)
    target = identification_command(p, int(round(LOOP_S / dt)), s)
    x, _ = rig_run(p, target, s + 1, None if name == "none" else comp)
    fig = loop_delay_figures(target, x, dt, f_read, skip_s=2.0)
    expected = fig["phase_delay_at_critical_s"]
    out = {
        "lab": "berkeley-insulator",
        "analysis": "displacement partition: D_s(s) + z(s) e^{-s tau} = 0, D_s the computed "
                    "support, z the insulator's base force per support-top displacement "
                    "(vlab.stability.critical_delay_interface, callable impedance)",
        "assumptions": STABILITY_ASSUMPTIONS,
        "compensator": name,
        "critical_delay_ms": 1e3 * tau if finite else float("inf"),
        "critical_frequency_hz": f_cr if finite else float("nan"),
        "stable_for_any_delay": bool(not finite and not note),
        "peak_loop_gain": float(np.max(gain)),
        "expected_delay_ms": 1e3 * expected,
        "expected_delay_definition": ("phase delay of the compensated table (insulator on) at "
                                      + ("the critical frequency" if finite else
                                         f"the whole structure's first mode, {f_read:.3g} Hz")
                                      + ", measured on the virtual set-up"),
        "expected_delay_xcorr_ms": 1e3 * fig["xcorr_delay_s"],
        "stable": bool(expected < tau) and not note,
        "margin_ms": 1e3 * (tau - expected) if finite else float("inf"),
        "delay_ratio": expected / tau if finite and tau > 0 else 0.0 if not finite else float("inf"),
        "monte_carlo": None,
        "monte_carlo_note": "berkeley-insulator declares no parameter uncertainty",
    }
    if note:
        out["note"] = note
    if not finite and not note:
        out["critical_delay_note"] = (f"no delay destabilises the partition: the loop gain "
                                      f"|z/D_s| peaks at {out['peak_loop_gain']:.3g} < 1")
    return out
