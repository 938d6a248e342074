"""Offline drive iteration of a shake table (``vlab iterate``), as labs do it before the test.

1. **Play the motion** as the lab would: the table follows the displacement
   reference of the motion (iteration 0).
2. **Identify** the table with the specimen on (and the hybrid loop running
   where the specimen's response couples back: the force-partition labs):
   band-limited white noise as the drive's acceleration, from the motion
   band's bottom to twice its top (:mod:`vlab.table_fidelity`), RMS that of
   the target, scaled down so that its displacement stays within half the
   motion's; the FRF ``H`` from the drive's acceleration (its second
   derivative, so ``H ≈ 1`` where the table tracks) to the table
   accelerometer by H1 (4 s segments, :func:`vlab.identification.h1_frf`).
3. **Correct** the drive in the frequency domain: with ``E`` the spectrum of
   the acceleration error (target − accelerometer),
   ``ΔA = β · H*/(|H|² + ε·max|H|²) · E`` over the correction band (the
   motion band's bottom to twice its top, where the identification's
   coherence is at least 0.5; zero elsewhere), ``β`` = :data:`RELAXATION`,
   ``ε`` = :data:`REGULARISATION`; the drive gains ``ΔA`` integrated twice
   (:func:`vlab.loading.table.displacement_reference` with its high-pass at
   half the band's bottom: drift-free, at rest at t = 0).
4. **Plan** the corrected drive before playing it (:func:`plan_drive`): the
   table's stroke and velocity from the drive, its force from the last play's
   plus the moving mass (fitted on the identification run) times the
   correction's acceleration, the oil flow from both
   (:func:`vlab.demand_plan.actuator_demands`). A drive that would exceed a
   capacity is not played: the iteration stops, naming the limit
   (:class:`DriveLimitExceeded`), and keeps the last drive within limits.
5. **Play** it; repeat until the band-limited RMS error improves by less than
   :data:`MIN_IMPROVEMENT` of itself, or ``N`` corrections. The best drive is
   written.

Every play draws a new seed (sensor noise is not repeatable in a lab: a
drive iterated on one noise realisation would correct that realisation);
the iterations use seeds ``seed + 1 …``, so ``vlab rehearse --drive`` with the
default seed plays the drive on a realisation it was not iterated on.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, Mapping, Optional

import numpy as np

from vlab import strict_json
from vlab import drive as drives
from vlab import identification as ident
from vlab.demand_plan import actuator_demands, worst
from vlab.errors import InputError
from vlab.loading.table import displacement_reference
from vlab.table_fidelity import band_tracking, motion_band, spectrum_ratio

__all__ = ["iterate", "plan_drive", "DriveLimitExceeded", "ITERATIONS", "RELAXATION",
           "REGULARISATION"]

#: corrections by default
ITERATIONS = 5
#: relaxation factor β on each correction
RELAXATION = 0.8
#: regularisation ε of the inverse, relative to max|H|² over the band
REGULARISATION = 0.01
#: the correction (and the identification) reach up to this multiple of the band's top
CORRECTION_SPAN = 2.0
#: identification frequencies with a lower coherence are not corrected
MIN_COHERENCE = 0.5
#: an iteration that improves the error by less than this fraction of it ends the iteration
MIN_IMPROVEMENT = 0.01
#: H1 segment length, s
SEGMENT_S = 4.0


class DriveLimitExceeded(Exception):
    """A drive the table cannot play: ``limit`` names the capacity, ``message`` says it all."""

    def __init__(self, message: str, limit: str):
        super().__init__(message)
        self.limit = limit


def plan_drive(spec, drive: np.ndarray, force: np.ndarray, dt: float, what: str) -> dict:
    """Stroke, velocity, force and oil-flow ratios of a drive; raise when one exceeds 1.

    Parameters
    ----------
    spec : HydraulicActuatorSpec
        The table actuator's capacities.
    drive : ndarray
        Table displacement drive, m.
    force : ndarray
        Predicted table actuator force, N (same samples).
    dt : float
    what : str
        Which drive (for the message): ``"iteration 2's drive"``.

    Returns
    -------
    dict
        ``{limit: ratio}`` (peak demand over capacity).
    """
    v = np.gradient(drive, dt)
    demands = actuator_demands("table", spec, drive, v, force)
    w = worst(demands)
    if w.ratio > 1.0:
        raise DriveLimitExceeded(
            f"vlab iterate: {what} needs {w.peak:.4g} {w.unit} of {w.name} (capacity "
            f"{w.capacity:.4g} {w.unit}): stopped before playing it", w.name)
    return {d.name: round(d.ratio, 4) for d in demands}


def _padded(x: np.ndarray) -> np.ndarray:
    return np.r_[0.0, np.asarray(x, float)]


def iterate(lab: str = "jhu-4story", motion: Any = None, pga_g: Optional[float] = None,
            iterations: int = ITERATIONS, overrides: Optional[Mapping[str, Any]] = None,
            compensator: Any = None, seed: Optional[int] = None, out=None,
            log: Optional[Callable[[str], None]] = None) -> dict:
    """Iterate a shake table's drive offline (module docstring); write drive.csv, iterate.json/png.

    Parameters
    ----------
    lab : str
        A lab with a table that reproduces a motion (jhu-4story, a shake-table lab file).
    motion, pga_g, overrides, compensator, seed
        As :func:`vlab.rehearsal.rehearse`.
    iterations : int
        Most corrections (1 … 20).
    out : str or Path, optional
        Folder for ``drive.csv``, ``iterate.json`` and ``iterate.png``.
    log : callable, optional
        Called with one line per play.

    Returns
    -------
    dict
        What ``iterate.json`` holds; ``"drive"`` (ndarray) is added, not written.
    """
    from vlab.rehearsal import DEFAULT_SEED, rehearse
    if not (isinstance(iterations, int) and 1 <= iterations <= 20):
        raise InputError(f"--iterations {iterations!r}: expected a whole number 1..20")
    seed = DEFAULT_SEED if seed is None else int(seed)
    say = log or (lambda s: None)
    t0 = time.perf_counter()
    applied = _plan_reference(lab, motion, pga_g, overrides, seed)
    # every play gets this motion as drawn with ``seed`` (a synthetic motion without a seed of
    # its own would be drawn again with each play's seed), and the first play is `vlab rehearse`'s
    first = rehearse(lab, seed=seed, motion=motion, pga_g=pga_g, overrides=overrides,
                     compensator=compensator)
    kw = dict(motion=applied, overrides=overrides, compensator=compensator)
    if first.status != "completed":
        raise InputError(f"vlab iterate: {lab} does not complete the motion with its own "
                         f"reference ({first.abort_reason}); lower --pga first")
    p, preset, rec = first.params, first.preset, first.record
    if "table" not in preset.actuators or "table.highpass_hz" not in p.values:
        raise InputError(f"vlab iterate: {lab} has no shake table (its channels: "
                         f"{', '.join(preset.actuators)})")
    dt = first.report["timing"]["dt_control_s"]
    motion_acc = np.asarray(applied.acc, float)
    if len(motion_acc) != len(rec["ground_acc"]) + 1 or not np.allclose(
            motion_acc[1:], rec["ground_acc"], rtol=1e-9, atol=1e-12):
        raise InputError(f"vlab iterate: {lab} applies factors of its own to the motion (its "
                         f"first play's is not the motion given): iterate a lab whose table "
                         f"reproduces the motion as given (jhu-4story, a shake-table lab file)")
    hp = float(p["table.highpass_hz"])
    d0, _, target = displacement_reference(motion_acc, dt, hp)
    n = len(target)
    band = motion_band(target, dt)
    spec = preset.kind.actuator_specs(p)[list(preset.actuators).index("table")]

    def figures(result, drive) -> dict:
        r = result.record
        m = _padded(r["table.measured"])
        row = {"band_tracking": band_tracking(m, target, dt, band[1]),
               "spectrum_ratio": spectrum_ratio(m, motion_acc, dt, band),
               "status": result.status,
               "drive_peak_m": round(float(np.max(np.abs(drive))), 6),
               "accuracy": result.report.get("accuracy", {}),
               "accuracy_vs_target_motion": result.report.get("accuracy_vs_target_motion", {}),
               "tracking_table": result.report["tracking"].get("table", {})}
        return row, m, _padded(r["table.force"])

    # the first play: the motion's own displacement reference
    rows = []
    row, meas, force = figures(first, d0)
    row.update(iteration=0, wall_s=round(time.perf_counter() - t0, 3),
               plan=plan_drive(spec, d0, force, dt, "the motion's reference"))
    rows.append(row)
    say(_line(row))
    # identification with band-limited noise
    t1 = time.perf_counter()
    f_top = min(CORRECTION_SPAN * band[1], 0.45 / dt)
    a_noise = ident.band_limited_noise(n, dt, f_top, rms=float(np.std(target)), f_lo=band[0],
                                       seed=seed + 1000)
    d_noise, _, a_noise = displacement_reference(a_noise, dt, 0.5 * band[0])
    scale = min(1.0, 0.5 * float(np.max(np.abs(d0))) / float(np.max(np.abs(d_noise))))
    d_noise, a_noise = scale * d_noise, scale * a_noise
    plan_drive(spec, d_noise, _moving_force_guess(force, meas, a_noise), dt,
               "the identification drive")
    try:
        ident_run = rehearse(lab, seed=seed + 1, drive=d_noise, **kw)
    except InputError as exc:
        if str(exc).startswith("--drive:"):
            raise InputError(f"vlab iterate: {lab}'s table does not reproduce a motion of its own "
                             f"(it follows a computed support): there is no drive to iterate") from None
        raise
    if ident_run.status != "completed":
        raise InputError(f"vlab iterate: the identification run stopped "
                         f"({ident_run.abort_reason})")
    a_meas = _padded(ident_run.record["table.measured"])
    nper = int(2 ** round(np.log2(SEGMENT_S / dt)))
    frf = ident.h1_frf(a_noise, a_meas, dt, nperseg=min(nper, n // 4))
    f_force = _padded(ident_run.record["table.force"])
    a_true = _padded(ident_run.record["table.acc_true"])
    mass = float(np.dot(f_force - f_force.mean(), a_true - a_true.mean())
                 / max(np.dot(a_true - a_true.mean(), a_true - a_true.mean()), 1e-30))
    ident_entry = {"excitation": "band-limited white noise (drive acceleration)",
                   "band_hz": [round(band[0], 4), round(f_top, 3)],
                   "rms_m_s2": round(float(np.std(a_noise)), 5),
                   "moving_mass_kg": round(mass, 3), "wall_s": round(time.perf_counter() - t1, 3),
                   "segment_s": round(min(nper, n // 4) * dt, 3)}
    say(f"  identified the table with the specimen on: {frf.freq_hz.size} frequencies to "
        f"{f_top:.3g} Hz, moving mass {mass:.4g} kg")
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    fk = np.fft.rfftfreq(nfft, dt)
    H = np.interp(fk, frf.freq_hz, frf.H.real) + 1j * np.interp(fk, frf.freq_hz, frf.H.imag)
    coh = np.interp(fk, frf.freq_hz, frf.coherence)
    sel = (fk >= band[0]) & (fk <= f_top) & (coh >= MIN_COHERENCE)
    hmax2 = float(np.max(np.abs(H[sel]) ** 2)) if np.any(sel) else 1.0
    h_inv = np.where(sel, np.conj(H) / (np.abs(H) ** 2 + REGULARISATION * hmax2), 0.0)
    # iterate
    drive, best = d0, (rows[0]["band_tracking"]["rms_error_pct"], d0, 0)
    stopped = None
    for k in range(1, iterations + 1):
        tk = time.perf_counter()
        da = RELAXATION * np.fft.irfft(h_inv * np.fft.rfft(target - meas, nfft), nfft)[:n]
        dd = displacement_reference(da, dt, 0.5 * band[0])[0]
        nxt = drive + dd
        try:
            plan = plan_drive(spec, nxt, force + mass * np.gradient(np.gradient(dd, dt), dt), dt,
                              f"iteration {k}'s drive")
        except DriveLimitExceeded as exc:
            stopped = {"iteration": k, "limit": exc.limit, "message": str(exc)}
            break
        res = rehearse(lab, seed=seed + 1 + k, drive=nxt, **kw)
        row, m2, f2 = figures(res, nxt)
        row.update(iteration=k, plan=plan, wall_s=round(time.perf_counter() - tk, 3))
        rows.append(row)
        say(_line(row))
        if res.status != "completed":
            stopped = {"iteration": k, "limit": res.abort_reason, "message":
                       f"vlab iterate: iteration {k}'s play stopped: {res.abort_reason}"}
            break
        drive, meas, force = nxt, m2, f2
        err = row["band_tracking"]["rms_error_pct"]
        improved = err < best[0] * (1.0 - MIN_IMPROVEMENT)
        if err < best[0]:
            best = (err, nxt, k)
        if not improved:
            break
    result = {"lab": preset.id, "motion": first.report["motion"], "seed": seed,
              "dt_s": dt, "band_hz": [round(band[0], 4), round(band[1], 3)],
              "target": f"the table's displacement reference's acceleration (the motion "
                        f"high-passed at {hp:g} Hz)",
              "method": {"relaxation": RELAXATION, "regularisation": REGULARISATION,
                         "correction_band_hz": [round(band[0], 4), round(f_top, 3)],
                         "min_coherence": MIN_COHERENCE, "min_improvement": MIN_IMPROVEMENT},
              "identification": ident_entry, "iterations": rows,
              "best_iteration": best[2], "stopped": stopped,
              "wall_s": round(time.perf_counter() - t0, 3)}
    result["drive"] = best[1]
    if out is not None:
        write_outputs(result, out)
    return result


def _plan_reference(lab, motion, pga_g, overrides, seed):
    """Before the first play: the motion's own reference within stroke, velocity and flow (no load).

    Returns the applied motion at the loop step (what every play is given).
    """
    from vlab.labs import get_preset
    from vlab.params import ParamSet
    from vlab.rehearsal import loop_motion, make_compensators, neutral_lab_factors
    preset = get_preset(lab)
    p = ParamSet(preset.params, neutral_lab_factors(preset, overrides))
    if "table" not in preset.actuators or "table.highpass_hz" not in p.values:
        raise InputError(f"vlab iterate: {lab} has no shake table that reproduces a motion (its "
                         f"channels: {', '.join(preset.actuators)})")
    dt = preset.kind.loop_steps(p)[0]
    on_loop = loop_motion(preset, motion, pga_g, None, None, seed, dt, overrides)[1]
    comps = make_compensators(preset, None)
    comp = comps[preset.primary_channel] if set(comps) == {preset.primary_channel} else comps
    partition, loading, _ = preset.kind.assemble(p, np.asarray(on_loop.acc, float), comp, False,
                                                 np.random.default_rng(seed))
    if drives.reference_arrays(partition, loading) is None:
        raise InputError(f"vlab iterate: {lab}'s table does not reproduce a motion of its own "
                         f"(it follows a computed support): there is no drive to iterate")
    d0 = displacement_reference(np.asarray(on_loop.acc, float), dt,
                                float(p["table.highpass_hz"]))[0]
    spec = preset.kind.actuator_specs(p)[list(preset.actuators).index("table")]
    plan_drive(spec, d0, np.zeros_like(d0), dt, "the motion's displacement reference")
    return on_loop


def _moving_force_guess(force: np.ndarray, meas: np.ndarray, a_new: np.ndarray) -> np.ndarray:
    """The table force of a drive of acceleration ``a_new``: the first play's, scaled by accelerations."""
    a_rms, n_rms = float(np.std(meas)), float(np.std(a_new))
    return force * (n_rms / a_rms if a_rms > 0 else 1.0)


def _line(row: dict) -> str:
    b, s = row["band_tracking"], row["spectrum_ratio"]
    return (f"  iteration {row['iteration']}: table acceleration RMS error {b['rms_error_pct']:.2f} %"
            f" (peak {b['peak_error_pct']:+.2f} %, delay {b['delay_ms']:.2f} ms) over "
            f"{s['band_hz'][0]:g}-{s['band_hz'][1]:g} Hz; spectrum ratio {s['min']:.3f}-"
            f"{s['max']:.3f}; {row['wall_s']:.1f} s")


def write_outputs(result: dict, out) -> list[Path]:
    """``drive.csv``, ``iterate.json`` and ``iterate.png`` in ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [drives.write_drive(out / "drive.csv", result["drive"], result["dt_s"])]
    body = {k: v for k, v in result.items() if k != "drive"}
    (out / "iterate.json").write_text(strict_json.dumps(body, indent=2))
    paths.append(out / "iterate.json")
    paths.append(_plot(body, out / "iterate.png"))
    return paths


def _plot(body: dict, path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    rows = body["iterations"]
    it = [r["iteration"] for r in rows]
    fig = Figure(figsize=(9, 3.6))
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(it, [r["band_tracking"]["rms_error_pct"] for r in rows], "o-", label="RMS error")
    ax1.plot(it, [abs(r["band_tracking"]["peak_error_pct"]) for r in rows], "s--",
             label="|peak error|")
    ax1.set_xlabel("iteration")
    ax1.set_ylabel("table acceleration error, %")
    ax1.set_title(f"{body['lab']}: {body['band_hz'][0]:g}-{body['band_hz'][1]:g} Hz")
    ax1.legend()
    ax1.grid(alpha=0.3)
    ax2.plot(it, [r["spectrum_ratio"]["min"] for r in rows], "v-", label="min")
    ax2.plot(it, [r["spectrum_ratio"]["max"] for r in rows], "^-", label="max")
    ax2.axhline(1.0, color="k", lw=0.8)
    ax2.set_xlabel("iteration")
    ax2.set_ylabel("5 %-damped spectrum ratio")
    ax2.legend()
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    FigureCanvasAgg(fig).print_png(str(path))
    return path
