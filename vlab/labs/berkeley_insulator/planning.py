"""berkeley-insulator before lab time: the demands ``vlab plan`` predicts from the reference simulation."""

from __future__ import annotations

import warnings
from typing import Optional

import numpy as np

from vlab.demand_plan import Demand, actuator_demands

__all__ = ["plan_demands", "identify", "identification_command", "rig_run"]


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
#: identification: length (s), Welch segment (s), the band the lab uses (Hz: the support's
#: 1.9–10 Hz and the insulator's ≈ 5 Hz inside it, as the commissioning's fit)
IDENT_S = 65.536
IDENT_SEGMENT_S = 8.192
IDENT_BAND_HZ = (0.5, 20.0)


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


def rig_run(p, command: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The table with the insulator on, driven by ``command`` (m); LVDT (m) and accelerometer (m/s²)."""
    from vlab.labs import berkeley_insulator as bi
    n = len(command)
    rig = bi.TableRig(p, n, np.random.default_rng(seed), specimen=True)
    x, a = np.empty(n), np.empty(n)
    for k in range(n):
        rig.drive(command[k])
        rig.specimen.advance()
        rig.measure(k + 1)
        x[k], a[k] = rig.x_meas, rig.a_meas
    return x, a


def identify(p, seed: Optional[int] = None) -> dict:
    """Identify berkeley-insulator's table with the insulator on (``vlab identify``).

    The commissioning's excitation (:func:`identification_command`) on the
    table command, the table under its controller (``table.control``) with
    the insulator mounted (:class:`.loading.TableRig`), sensors with noise;
    H1 of command → LVDT and command → table accelerometer (8 s segments: the
    insulator's resonance near 5 Hz is sharp; 4 s segments bias it by ≈ 7 %, 5°),
    the displacement loop fitted by a rational model over 0.5–20 Hz.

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
    best = None
    for nn, nd in ((2, 4), (2, 3), (1, 2), (0, 2)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            tf = ident.fit_transfer_function(disp, nn, nd, fmin=lo, fmax=hi)
        err = ident.fit_error_pct(disp, tf, lo, hi)
        if best is None or (err < best[1] and not caught):
            best = (tf, err)
        if err < 3.0 and not caught:
            break
    tf, err = best
    band = disp.band(0.5, 5.0)
    delay = float(np.average([ident.phase_delay(disp, q) for q in band.freq_hz],
                             weights=band.coherence))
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
