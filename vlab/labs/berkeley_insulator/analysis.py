"""The lab's report entries (identified frequency and damping, table spectra, hold-down
forces) and the PGA sweep.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from vlab.params import ParamSet
from vlab.specimen import Specimen

from .parameters import G, HOLDDOWN_ARM, loop_steps
from .specimen import build_physical
from .insulator import insulator_design
from .reference import rk4_physics_step


def identify_sdof(base: np.ndarray, top: np.ndarray, dt: float, lowpass_hz: float = 15.0,
                  decimate: int = 10) -> tuple[float, float]:
    """Frequency and damping of the insulator from its base and top accelerations.

    A second-order ARX model ``y_k + a1 y_{k−1} + a2 y_{k−2} = b0 x_k + b1 x_{k−1}
    + b2 x_{k−2}`` (x base, y top acceleration) fitted by least squares after
    a zero-phase low-pass (4th-order Butterworth) and decimation, which keep
    the first mode and drop the higher ones; the frequency and damping are
    those of its pole pair. Unlike the peak of an H1 transfer-function
    estimate it does not need the base to be excited at the insulator's
    frequency (on a support the insulator acts as a tuned mass and notches
    its own base motion there).

    Parameters
    ----------
    base, top : ndarray
        Base (input) and top (output) absolute accelerations, equal length, m/s².
    dt : float
        Sample interval, s.
    lowpass_hz : float, optional
        Low-pass corner, Hz.
    decimate : int, optional
        Keep every ``decimate``-th sample after the low-pass.

    Returns
    -------
    (f_hz, zeta) : tuple of float
        NaN when the records are too short (< 1 s).
    """
    from scipy import signal
    x, y = np.asarray(base, float), np.asarray(top, float)
    if len(x) * dt < 1.0 or not np.any(x):
        return float("nan"), float("nan")
    bb, aa = signal.butter(4, lowpass_hz, fs=1 / dt)
    xf = signal.filtfilt(bb, aa, x)[::decimate]
    yf = signal.filtfilt(bb, aa, y)[::decimate]
    n = len(xf)
    A = np.column_stack([-yf[1:n - 1], -yf[:n - 2], xf[2:], xf[1:n - 1], xf[:n - 2]])
    th, *_ = np.linalg.lstsq(A, yf[2:], rcond=None)
    poles = np.roots([1.0, th[0], th[1]]).astype(complex)
    s = np.log(poles) / (dt * decimate)
    s = s[np.imag(s) > 0]
    if s.size == 0:
        return float("nan"), float("nan")
    wn = float(np.abs(s[0]))
    return wn / (2 * math.pi), float(-np.real(s[0]) / wn)


def free_vibration(p: ParamSet, duration_s: float = 6.0, pulse_s: float = 0.01,
                   pulse_acc: float = 2.0) -> tuple[float, float, np.ndarray]:
    """Identify the insulator's frequency and damping from a free-vibration run in MuJoCo.

    The fixed-base insulator model is kicked by a half-sine base-acceleration
    pulse, then rings freely; the frequency is the number of cycles over the
    time between the first and last upward zero crossing of the top's
    displacement relative to the base (after 0.5 s, higher modes gone), the
    damping the logarithmic decrement of its positive peaks.

    Parameters
    ----------
    p : ParamSet
    duration_s : float, optional
        Length of the run, s.
    pulse_s : float, optional
        Duration of the half-sine pulse, s.
    pulse_acc : float, optional
        Its peak acceleration, m/s².

    Returns
    -------
    (f_hz, zeta, top_disp) : tuple
        Frequency (Hz), damping ratio, and the top displacement history (m).
    """
    dt, _ = loop_steps(p)
    sp = Specimen(build_physical(p, ideal=True), dt, rk4_physics_step(p), integrator="rk4")
    site = mujoco.mj_name2id(sp.model, mujoco.mjtObj.mjOBJ_SITE, "insulator_top")
    n = int(round(duration_s / dt))
    x = np.zeros(n)
    g = sp.model.opt.gravity
    for k in range(n):
        t = (k + 0.5) * dt
        g[0] = -pulse_acc * math.sin(math.pi * t / pulse_s) if t < pulse_s else 0.0
        sp.advance()
        x[k] = sp.data.site_xpos[site][0]
    t = dt * np.arange(1, n + 1)
    keep = t > 0.5
    tt, xx = t[keep], x[keep]
    up = np.flatnonzero((xx[:-1] < 0) & (xx[1:] >= 0))
    tz = tt[up] - xx[up] * (tt[up + 1] - tt[up]) / (xx[up + 1] - xx[up])
    f = (len(tz) - 1) / (tz[-1] - tz[0])
    peaks = np.array([np.max(xx[up[i]:up[i + 1]]) for i in range(len(up) - 1)])
    zeta = float(np.log(peaks[0] / peaks[-1]) / (2 * math.pi * (len(peaks) - 1)))
    return float(f), zeta, x


def table_spectra(record, dt: float, periods_s=None, damping: float = 0.05,
                  target: str = "table.target") -> dict:
    """Spectral acceleration of the achieved table motion against its target.

    The target acceleration is the second difference of the table's
    displacement target (what the table was asked to do); the achieved one is
    the platform's true acceleration.

    Parameters
    ----------
    record : Record
    dt : float
        Loop step, s.
    periods_s : array_like, optional
        Periods, s (default: 0.02–1 s, 40 values).
    damping : float, optional
        Oscillator damping ratio.
    target : str, optional
        The record's column of the table's displacement target, m.

    Returns
    -------
    dict
        ``periods_s``, ``sa_target_g``, ``sa_achieved_g``, ``ratio``, and
        ``short_period_error_pct``: the mean ``|ratio − 1|`` over periods
        0.03–0.1 s (10–33 Hz), %.
    """
    from vlab.motion import response_spectrum
    per = np.geomspace(0.02, 1.0, 40) if periods_s is None else np.asarray(periods_s, float)
    x = np.concatenate([[0.0], record[target]])
    a_t = np.zeros_like(x)
    a_t[1:-1] = (x[2:] - 2 * x[1:-1] + x[:-2]) / dt ** 2
    a_m = np.concatenate([[0.0], record["table.acc_true"]])
    sa_t = response_spectrum(a_t, dt, 1 / per, damping) / G
    sa_m = response_spectrum(a_m, dt, 1 / per, damping) / G
    ratio = sa_m / np.maximum(sa_t, 1e-12)
    short = (per >= 0.03) & (per <= 0.1)
    return {"periods_s": per, "sa_target_g": sa_t, "sa_achieved_g": sa_m, "ratio": ratio,
            "short_period_error_pct": float(100 * np.mean(np.abs(ratio[short] - 1)))}


def extra_report(p: ParamSet, record, ideal: bool, table_acc: str = "table.acc_measured",
                 table_target: str = "table.target") -> dict:
    """Insulator frequency (RTHS and CST), peak base strain, table spectra, hold-down.

    The insulator's frequency and damping are identified from each test's
    records (:func:`identify_sdof`: table or support-top acceleration in,
    insulator-top acceleration out), as the seed compared 5.13 Hz (RTHS) with
    4.87 Hz (CST).

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.
    record : Record
        The run's histories, with the outputs.
    ideal : bool
        The run had the ideal loading system.
    table_acc, table_target : str, optional
        The record's columns of the table accelerometer and displacement target.

    Returns
    -------
    dict
    """
    dt, _ = loop_steps(p)
    d = insulator_design(p)
    f_rths, z_rths = identify_sdof(record[table_acc],
                                   record["hybrid.insulator.top_abs_acc"], dt)
    f_cst, z_cst = identify_sdof(record["reference.support.abs_acc"],
                                 record["reference.insulator.top_abs_acc"], dt)
    eps_h = float(np.max(np.abs(record["hybrid.insulator.base_strain"])))
    eps_r = float(np.max(np.abs(record["reference.insulator.base_strain"])))
    fail = p["insulator.failure_strain"]
    out = {"insulator_frequency_hz": {"design": round(d.frequency_hz, 4),
                                      "rths": round(f_rths, 4), "cst": round(f_cst, 4),
                                      "difference_pct": round(100 * (f_rths - f_cst) / f_cst, 3),
                                      "damping_pct_rths": round(100 * z_rths, 3),
                                      "damping_pct_cst": round(100 * z_cst, 3)},
           "base_strain": {"peak_rths": eps_h, "peak_cst": eps_r,
                           "difference_pct": round(100 * (eps_h - eps_r) / eps_r, 3) if eps_r else 0.0,
                           "failure_strain": fail, "peak_ratio_rths": round(eps_h / fail, 4),
                           "peak_ratio_cst": round(eps_r / fail, 4)}}
    if not ideal and "table.holddown_moment" in record:      # (not the pure-delay table)
        sp = table_spectra(record, dt, target=table_target)
        out["table_spectrum"] = {"periods_s": [round(float(x), 4) for x in sp["periods_s"]],
                                 "ratio_achieved_to_target": [round(float(x), 4) for x in sp["ratio"]],
                                 "short_period_error_pct": round(sp["short_period_error_pct"], 3)}
        mom = float(np.max(np.abs(record["table.holddown_moment"])))
        out["holddown"] = {"peak_overturning_moment_Nm": round(mom, 1),
                           "peak_beam_force_N": round(mom / HOLDDOWN_ARM, 1)}
        out["stroke_demand_m"] = round(float(np.max(np.abs(record["table.stroke"]))), 5)
    return out


def sweep_metrics(p: ParamSet, result,
                  strains: tuple = ("insulator.strain_a", "insulator.strain_b")) -> dict:
    """Lab metrics of one case of a parametric study.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.
    result : vlab.rehearsal.Result
        The case's rehearsal.

    Returns
    -------
    dict
        ``f_ss_hz``, ``f_ins_hz``, ``f_ss_over_f_ins``, ``peak_base_strain``
        (largest of the two gauges, RTHS), ``peak_base_strain_ratio`` (over
        the failure strain), the same for the conventional test
        (``cst_peak_base_strain``, ``cst_peak_base_strain_ratio``), peak
        absolute accelerations of the support top and the insulator top (g),
        and the table's stroke demand (m).
    """
    rec = result.record
    d = insulator_design(p)
    fail = p["insulator.failure_strain"]
    n = rec.n
    out = {"f_ss_hz": p["support.frequency_hz"], "f_ins_hz": round(d.frequency_hz, 4),
           "f_ss_over_f_ins": round(p["support.frequency_hz"] / d.frequency_hz, 4)}
    if n == 0:
        return out
    eps = max(float(np.max(np.abs(rec[strains[0]]))), float(np.max(np.abs(rec[strains[1]]))))
    eps_c = float(np.max(np.abs(rec["reference.insulator.base_strain"])))
    out.update({"peak_base_strain": eps, "peak_base_strain_ratio": eps / fail,
                "cst_peak_base_strain": eps_c, "cst_peak_base_strain_ratio": eps_c / fail,
                "peak_support_abs_acc_g": float(np.max(np.abs(rec["hybrid.support.abs_acc"]))) / G,
                "peak_top_abs_acc_g": float(np.max(np.abs(rec["hybrid.insulator.top_abs_acc"]))) / G})
    if "table.stroke" in rec:
        out["stroke_demand_m"] = float(np.max(np.abs(rec["table.stroke"])))
    return out


def sweep_plot(rows: list, path) -> None:
    """Peak base strain against f_ss/f_ins, one line per support damping ratio (seed 003, Fig. 7).

    Solid: RTHS; dashed: the virtual conventional test; right axis: the
    strain over the failure strain; top axis: the support frequency.

    Parameters
    ----------
    rows : list of dict
        ``results.csv`` rows (:func:`vlab.sweep.run_sweep`).
    path : str or Path
        PNG file to write.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ok = [r for r in rows if r.get("peak_base_strain") not in (None, "")]
    fig, ax = plt.subplots(figsize=(7.5, 4.8), dpi=120)
    zkey = "support.damping_ratio"
    zetas = sorted({float(r.get(zkey, 0.01)) for r in ok})
    for i, z in enumerate(zetas):
        sel = sorted((r for r in ok if float(r.get(zkey, 0.01)) == z),
                     key=lambda r: float(r["f_ss_over_f_ins"]))
        x = [float(r["f_ss_over_f_ins"]) for r in sel]
        color = f"C{i}"
        ax.plot(x, [1e6 * float(r["peak_base_strain"]) for r in sel], "o-", color=color,
                label=f"RTHS ζ = {100 * z:g} %")
        if all(r.get("cst_peak_base_strain") not in (None, "") for r in sel):
            ax.plot(x, [1e6 * float(r["cst_peak_base_strain"]) for r in sel], "--", color=color,
                    alpha=0.7, label=f"conventional test ζ = {100 * z:g} %")
    ax.set_xlabel("f_ss / f_ins")
    ax.set_ylabel("peak base strain (µε)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    if ok:
        f_ins = float(ok[0]["f_ins_hz"])
        fail = float(ok[0]["peak_base_strain"]) / float(ok[0]["peak_base_strain_ratio"])
        top = ax.secondary_xaxis("top", functions=(lambda r: r * f_ins, lambda f: f / f_ins))
        top.set_xlabel("support frequency f_ss (Hz)")
        right = ax.secondary_yaxis("right", functions=(lambda e: e * 1e-6 / fail,
                                                        lambda q: q * fail * 1e6))
        right.set_ylabel("peak strain / failure strain")
    fig.suptitle("Peak insulator base strain against the support frequency (seed 003, Fig. 7)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


#: columns ``vlab sweep`` prints
SWEEP_SUMMARY = ("f_ss_over_f_ins", "peak_base_strain", "peak_base_strain_ratio",
                 "cst_peak_base_strain", "stroke_demand_m")

#: PGA of a parametric study on the default motion: the High level (0.5 g) on flexible
#: supports (f_ss ≈ 2 Hz, ζ = 1 %) asks the table for ≈ 1.8 m/s, twice its 0.889 m/s.
SWEEP_PGA_G = 0.2


def sweep_defaults(p: ParamSet) -> dict:
    """Defaults of a parametric study: the default motion scaled to 0.2 g.

    At 0.2 g the most flexible support of the seed's study (1.9 Hz, 1 %)
    needs ≈ 0.07 m of stroke and ≈ 0.72 m/s of the table, within its ±127 mm
    and 889 mm/s; strains scale linearly with the level.

    Parameters
    ----------
    p : ParamSet
        The preset's parameter values.

    Returns
    -------
    dict
    """
    return {"pga_g": SWEEP_PGA_G}
