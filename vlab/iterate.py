"""Offline drive iteration of a shake table (``vlab iterate``), as labs do it before the test.

How the table is played depends on what it follows (:data:`MODES`):

* ``reference`` (jhu-4story, the shake-table kind without a substructure):
  the table follows the displacement reference of the motion; every play is
  the lab's own rehearsal, the hybrid loop running where the specimen's
  response couples back; the target is the reference's acceleration.
* ``table-alone`` (berkeley-insulator: a table under a computed support,
  :class:`~vlab.hybrid.displacement_partition.DisplacementPartition`): the
  IEEE 693 practice — the table with the specimen bolted on reproduces the
  motion, the computed support is not run (a conventional shake-table test
  on the lab's own table, controller and compensator). The drive is then
  played in the hybrid test as the ground part of the table's command
  (``vlab rehearse LAB --drive``, :mod:`vlab.drive`), the support's computed
  displacement added online. With an ``synthetic:ieee693`` motion each play
  also states the table's test response spectrum over the RRS
  (:func:`ieee693_envelope`) and the correction reaches 33 Hz.
* ``online`` (ub-3story: the unified partition computes the table's
  reference during the test): the hybrid loop runs in every play; the drive
  is the ground part of the table's command (``x_ref = w·drive +`` the
  computed state, ``w`` = :func:`vlab.drive.ground_weight`) and the error is
  the table accelerometer against the reference it was asked to follow in
  that play (``table.target``, computed online). The identification plays
  the motion plus the noise (the loop cannot run without the motion): the
  FRF is the one from the noise's acceleration to the change of the error
  from the first play (the measured change less the online target's), so the
  loop's reaction to the table's motion is part of it.

Each iteration:

1. **Play the motion** as the lab would: the table follows the displacement
   reference of the motion (iteration 0).
2. **Identify** the table with the specimen on (and the hybrid loop running
   in ``reference`` and ``online`` modes):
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
   ``ε`` = :data:`REGULARISATION`; the table's command gains ``ΔA``
   integrated twice (:func:`vlab.loading.table.displacement_reference` with
   its high-pass at half the band's bottom: drift-free, at rest at t = 0),
   the drive that over ``w``.
4. **Plan** the corrected drive before playing it (:func:`plan_drive`): the
   table's stroke and velocity from the last play's table command plus the
   correction (the drive itself where the table follows it), its force from
   the last play's plus the moving mass (fitted on the identification run)
   times the correction's acceleration, the oil flow from both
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
from vlab.motion.spectrum import response_spectrum
from vlab.table_fidelity import band_tracking, motion_band, spectrum_ratio

__all__ = ["iterate", "plan_drive", "reference_drive", "ieee693_envelope", "DriveLimitExceeded", "ITERATIONS", "RELAXATION",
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


#: how a lab's table is iterated (:class:`_Bench`)
MODES = {
    "reference": "the table reproduces the motion's displacement reference; each play with the "
                 "hybrid loop running (the lab's own rehearsal)",
    "table-alone": "the table with the specimen alone reproduces the motion (a conventional "
                   "shake-table test: the computed support is not run); the drive is the ground "
                   "part of the hybrid test's table command",
    "online": "the hybrid loop runs; the drive is the ground part of the table's command and is "
              "corrected by the table's acceleration error against the reference it was asked "
              "to follow during the play (computed online)",
}


class _Play:
    """One play's histories at the loop samples (t = 0 first): what the iteration reads."""

    def __init__(self, status, abort_reason, measured, target, force, acc_true, table_disp,
                 ground, report=None):
        self.status, self.abort_reason, self.ground = status, abort_reason, ground
        self.measured, self.target, self.force = measured, target, force
        self.acc_true, self.table_disp, self.report = acc_true, table_disp, report or {}


class _Bench:
    """What every play of one iteration shares: the lab, its parameters, the motion, the mode."""

    def __init__(self, lab, motion, pga_g, overrides, compensator, seed, duration=None):
        from vlab.labs import get_preset
        from vlab.params import ParamSet
        from vlab.rehearsal import loop_motion, make_compensators, neutral_lab_factors
        self.lab, self.motion, self.pga_g, self.duration = lab, motion, pga_g, duration
        self.overrides, self.compensator = overrides, compensator
        preset = self.preset = get_preset(lab)
        p = self.p = ParamSet(preset.params, neutral_lab_factors(preset, overrides))
        if "table" not in preset.actuators or "table.highpass_hz" not in p.values:
            raise InputError(f"vlab iterate: {lab} has no shake table that reproduces a motion (its "
                             f"channels: {', '.join(preset.actuators)})")
        if p.values.get("table.model") == "pure-delay":
            raise InputError("vlab iterate: table.model = pure-delay is an ideal table a delay "
                             "late, with no servo to iterate: iterate the servo-hydraulic "
                             "table (its default)")
        self.dt = dt = preset.kind.loop_steps(p)[0]
        self.applied = loop_motion(preset, motion, pga_g, None, duration, seed, dt, overrides)[1]
        self.motion_acc = np.asarray(self.applied.acc, float)
        comps = make_compensators(preset, compensator)
        comp = comps[preset.primary_channel] if set(comps) == {preset.primary_channel} else comps
        partition, loading, _ = preset.kind.assemble(p, self.motion_acc, comp, False,
                                                     np.random.default_rng(seed))
        if drives.reference_arrays(partition, loading) is None:
            raise InputError(f"vlab iterate: {lab}'s table has no displacement reference to "
                             f"replace: there is no drive to iterate")
        from vlab.hybrid.displacement_partition import DisplacementPartition
        if isinstance(partition, DisplacementPartition):
            self.mode = "table-alone"
        elif drives.follows_computed_support(partition):
            self.mode = "online"
        else:
            self.mode = "reference"
        self.weight = drives.ground_weight(partition)
        if self.weight == 0.0:
            raise InputError(f"vlab iterate: {lab}'s table command has no ground part with these "
                             f"parameters (alpha_l = alpha_p = 0): there is no drive to iterate")
        self.hp = float(p["table.highpass_hz"])
        # the ground part of the table's command as the lab builds it: the partition's own array
        self.d0 = np.array(drives.reference_arrays(partition, loading)[0], float)
        self.target = displacement_reference(self.motion_acc, dt, self.hp)[2]
        self.spec = preset.kind.actuator_specs(p)[list(preset.actuators).index("table")]
        plan_drive(self.spec, self.weight * self.d0, np.zeros_like(self.d0), dt,
                   "the motion's displacement reference")

    def ieee693(self):
        """``(level, damping, factor)`` of an IEEE 693 motion (``synthetic:ieee693?…``), or None.

        ``factor`` scales the level's RRS to the applied intensity (``--pga``
        over the level's ZPA; 1 at the level itself).
        """
        from urllib.parse import parse_qs, urlsplit
        from vlab.motion.spectrum import ieee693_rrs
        spec = self.motion if isinstance(self.motion, str) else self.applied.name
        if not str(spec).startswith("synthetic:ieee693"):
            return None
        q = {k: v[-1] for k, v in parse_qs(urlsplit(str(spec)).query).items()}
        level, damping = q.get("level", "high"), float(q.get("damping", 0.02))
        zpa = float(ieee693_rrs([100.0], level, damping)[0])
        pga = self.pga_g if self.pga_g is not None else getattr(self.preset, "default_pga_g", None)
        return level, damping, (float(pga) / zpa if pga else 1.0)

    def play(self, drive: np.ndarray, seed: int, first: bool = False) -> _Play:
        """Play ``drive`` (the ground part of the table's command, m) with sensor noise ``seed``."""
        if self.mode == "table-alone":
            return self._play_alone(drive, seed)
        from vlab.rehearsal import rehearse
        kw = (dict(motion=self.motion, pga_g=self.pga_g, duration=self.duration) if first
              else dict(motion=self.applied))
        res = rehearse(self.lab, seed=seed, overrides=self.overrides,
                       compensator=self.compensator, drive=None if first else drive, **kw)
        r = res.record
        if self.mode == "online":
            target, disp = _padded(r["table.target"]), _padded(r["table.command"])
        else:
            target, disp = self.target[: r.n + 1], drive
        return _Play(res.status, res.abort_reason, _padded(r["table.measured"]), target,
                     _padded(r["table.force"]), _padded(r["table.acc_true"]), disp,
                     _padded(r["ground_acc"]), res.report)

    def hybrid_test(self, drive: np.ndarray, seed: int, say) -> dict:
        """The hybrid test without and with ``drive`` (its ground part): what the drive buys it.

        Both on the seed ``vlab rehearse`` uses by default (its sensor noise is
        not one the iteration played).
        """
        from vlab.rehearsal import rehearse
        out = {}
        for key, d in (("without_drive", None), ("with_drive", drive)):
            r = rehearse(self.lab, seed=seed, motion=self.motion, pga_g=self.pga_g,
                         duration=self.duration, overrides=self.overrides,
                         compensator=self.compensator, drive=d).report
            out[key] = {"status": r["status"], "accuracy": r.get("accuracy", {}),
                        "accuracy_vs_target_motion": r.get("accuracy_vs_target_motion", {}),
                        "tracking_table": r["tracking"].get("table", {})}
        a0, a1 = out["without_drive"]["accuracy"], out["with_drive"]["accuracy"]
        say("  the hybrid test with the drive as the ground part of its table command: "
            + ", ".join(f"{k} {a0[k]['rms_error_pct']:.1f} -> {a1[k]['rms_error_pct']:.1f} %"
                        for k in a0 if k in a1) + " RMS against the reference")
        return out

    def _play_alone(self, drive: np.ndarray, seed: int) -> _Play:
        """The table with the specimen, no computed support: the conventional shake-table test.

        The lab's own loading system (table, controller, compensator, the
        specimen on the table) under a partition that asks the table for the
        drive and feeds nothing back
        (:class:`vlab.labs.shake_table.partitions.ConventionalTablePartition`).
        """
        from vlab import guards
        from vlab.hybrid.loop import HybridTest
        from vlab.labs.shake_table.partitions import ConventionalTablePartition
        from vlab.record import Record
        from vlab.rehearsal import make_compensators
        preset, p, dt, acc = self.preset, self.p, self.dt, self.motion_acc
        comps = make_compensators(preset, self.compensator)
        comp = comps[preset.primary_channel] if set(comps) == {preset.primary_channel} else comps
        _, loading, _ = preset.kind.assemble(p, acc, comp, False, np.random.default_rng(seed))
        part = ConventionalTablePartition(acc, dt, self.hp)
        part.ground_disp[:] = drive
        part.ground_vel[:] = np.gradient(drive, dt)
        if hasattr(loading, "partition"):
            loading.partition = part
        n = len(acc) - 1
        rec = Record(part.columns() + loading.columns(), n)
        part.bind(rec)
        loading.bind(rec)
        _, watch = guards.arm(preset, loading, p, dt, [], False)
        out = HybridTest(part, loading, dt, n, rec, watchdogs=watch).run()
        k = out.steps
        meas = "table.acc_measured" if "table.acc_measured" in rec.columns else "table.measured"
        return _Play(out.status, out.abort_reason, _padded(rec[meas]), self.target[: k + 1],
                     _padded(rec["table.force"]), _padded(rec["table.acc_true"]), drive[: k + 1],
                     acc[: k + 1])


def reference_drive(lab: str, motion: Any = None, pga_g: Optional[float] = None,
                    overrides: Optional[Mapping[str, Any]] = None, seed: Optional[int] = None,
                    duration: Optional[float] = None) -> tuple[np.ndarray, float]:
    """``(drive, dt)``: what the lab's table plays without a drive (its own reference), m, s.

    The ground part of the table's command as the lab builds it; ``vlab
    rehearse LAB --drive`` of it is ``vlab rehearse LAB`` (the same
    ``motion``, ``pga_g``, ``overrides``, ``seed`` and ``duration``).
    """
    from vlab.rehearsal import DEFAULT_SEED
    bench = _Bench(lab, motion, pga_g, overrides, None, DEFAULT_SEED if seed is None else seed,
                   duration)
    return bench.d0, bench.dt


def iterate(lab: str = "jhu-4story", motion: Any = None, pga_g: Optional[float] = None,
            iterations: int = ITERATIONS, overrides: Optional[Mapping[str, Any]] = None,
            compensator: Any = None, seed: Optional[int] = None, out=None,
            log: Optional[Callable[[str], None]] = None,
            duration: Optional[float] = None) -> dict:
    """Iterate a shake table's drive offline (module docstring); write drive.csv, iterate.json/png.

    Parameters
    ----------
    lab : str
        A lab with a shake table (jhu-4story, berkeley-insulator, ub-3story, a shake-table lab file).
    motion, pga_g, overrides, compensator, seed, duration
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
    from vlab.rehearsal import DEFAULT_SEED
    if not (isinstance(iterations, int) and 1 <= iterations <= 20):
        raise InputError(f"--iterations {iterations!r}: expected a whole number 1..20")
    seed = DEFAULT_SEED if seed is None else int(seed)
    say = log or (lambda s: None)
    t0 = time.perf_counter()
    if duration is not None and duration > 0:
        from vlab import bounds
        bounds.check_duration(duration, "--duration")
    bench = _Bench(lab, motion, pga_g, overrides, compensator, seed, duration)
    dt, w, online = bench.dt, bench.weight, bench.mode == "online"
    # every play gets this motion as drawn with ``seed`` (a synthetic motion without a seed of
    # its own would be drawn again with each play's seed); the first play is `vlab rehearse`'s
    first = bench.play(bench.d0, seed, first=True)
    if first.status != "completed":
        raise InputError(f"vlab iterate: {lab} does not complete the motion with its own "
                         f"reference ({first.abort_reason}); lower --pga first")
    n = len(first.measured)
    if bench.mode == "reference" and (len(bench.motion_acc) != n or not np.allclose(
            bench.motion_acc[1:], first.ground[1:], rtol=1e-9, atol=1e-12)):
        raise InputError(f"vlab iterate: {lab} applies factors of its own to the motion (its "
                         f"first play's is not the motion given): iterate a lab whose table "
                         f"reproduces the motion as given (jhu-4story, a shake-table lab file)")
    band = motion_band(bench.target, dt)
    rrs = bench.ieee693()

    def figures(play: _Play, drive) -> dict:
        extra = {} if rrs is None else {"ieee693": ieee693_envelope(play.measured, dt, band[0],
                                                                      *rrs)}
        bt = band_tracking(play.measured, play.target, dt, band[1])
        return {**extra, "table_rms_error_pct": bt["rms_error_pct"],
                "table_peak_error_pct": bt["peak_error_pct"], "delay_ms": bt["delay_ms"],
                "band_tracking": bt,
                "spectrum_ratio": spectrum_ratio(play.measured, play.target if online
                                                 else bench.motion_acc[: len(play.measured)], dt,
                                                 band),
                "status": play.status,
                "drive_peak_m": round(float(np.max(np.abs(drive))), 6),
                "accuracy": play.report.get("accuracy", {}),
                "accuracy_vs_target_motion": play.report.get("accuracy_vs_target_motion", {}),
                "tracking_table": play.report.get("tracking", {}).get("table", {})}

    rows = []
    row = figures(first, bench.d0)
    row.update(iteration=0, wall_s=round(time.perf_counter() - t0, 3),
               plan=plan_drive(bench.spec, first.table_disp, first.force, dt,
                               "the motion's reference"))
    rows.append(row)
    say(_line(row))
    # identification with band-limited noise (added to the motion's play where the loop runs)
    t1 = time.perf_counter()
    # an IEEE 693 test is judged on its spectrum up to 33 Hz (the ZPA): corrected up to there
    f_top = min(max(CORRECTION_SPAN * band[1], IEEE693_TOP_HZ if rrs else 0.0), 0.45 / dt)
    a_noise = ident.band_limited_noise(n, dt, f_top, rms=float(np.std(first.target)),
                                       f_lo=band[0], seed=seed + 1000)
    d_noise, _, a_noise = displacement_reference(a_noise, dt, 0.5 * band[0])
    scale = min(1.0, 0.5 * float(np.max(np.abs(first.table_disp)))
                / float(np.max(np.abs(d_noise))))
    d_noise, a_noise = scale * d_noise, scale * a_noise
    if online:
        # the identification plays the motion too (the hybrid loop cannot run without it): the
        # noise's part is the difference from the first play, the FRF the error's (measured −
        # online target) to the drive's acceleration, the loop's reaction included
        planned = first.table_disp + d_noise
        ident_force = first.force + _moving_force_guess(first.force, first.measured, a_noise)
        ident_drive = bench.d0 + d_noise / w
    else:
        planned, ident_drive = d_noise, d_noise
        ident_force = _moving_force_guess(first.force, first.measured, a_noise)
    plan_drive(bench.spec, planned, ident_force, dt, "the identification drive")
    ident_run = bench.play(ident_drive, seed + 1)
    if ident_run.status != "completed":
        raise InputError(f"vlab iterate: the identification run stopped "
                         f"({ident_run.abort_reason})")
    response = ident_run.measured
    if online:
        response = (ident_run.measured - first.measured) - (ident_run.target - first.target)
    nper = int(2 ** round(np.log2(SEGMENT_S / dt)))
    frf = ident.h1_frf(a_noise, response, dt, nperseg=min(nper, n // 4))
    f_force, a_true = ident_run.force, ident_run.acc_true
    if online:
        f_force, a_true = f_force - first.force, a_true - first.acc_true
    mass = float(np.dot(f_force - f_force.mean(), a_true - a_true.mean())
                 / max(np.dot(a_true - a_true.mean(), a_true - a_true.mean()), 1e-30))
    ident_entry = {"excitation": "band-limited white noise (drive acceleration)"
                                 + (", added to the motion's" if online else ""),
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
    drive, last, best = bench.d0, first, (rows[0]["band_tracking"]["rms_error_pct"], bench.d0, 0)
    stopped = None
    for k in range(1, iterations + 1):
        tk = time.perf_counter()
        err = last.target - last.measured
        da = RELAXATION * np.fft.irfft(h_inv * np.fft.rfft(err, nfft), nfft)[:n]
        dd = displacement_reference(da, dt, 0.5 * band[0])[0]         # of the table, m
        nxt = drive + dd / w
        try:
            plan = plan_drive(bench.spec, last.table_disp + dd,
                              last.force + mass * np.gradient(np.gradient(dd, dt), dt), dt,
                              f"iteration {k}'s drive")
        except DriveLimitExceeded as exc:
            stopped = {"iteration": k, "limit": exc.limit, "message": str(exc)}
            break
        res = bench.play(nxt, seed + 1 + k)
        row = figures(res, nxt)
        row.update(iteration=k, plan=plan, wall_s=round(time.perf_counter() - tk, 3))
        rows.append(row)
        say(_line(row))
        if res.status != "completed":
            stopped = {"iteration": k, "limit": res.abort_reason, "message":
                       f"vlab iterate: iteration {k}'s play stopped: {res.abort_reason}"}
            break
        drive, last = nxt, res
        e = row["band_tracking"]["rms_error_pct"]
        improved = e < best[0] * (1.0 - MIN_IMPROVEMENT)
        if e < best[0]:
            best = (e, nxt, k)
        if not improved:
            break
    target_text = ("the reference the table was asked to follow during each play "
                   "(table.target, computed online)" if online else
                   f"the table's displacement reference's acceleration (the motion high-passed "
                   f"at {bench.hp:g} Hz)")
    result = {"lab": bench.preset.id, "motion": bench.applied.name, "seed": seed,
              "mode": bench.mode, "mode_meaning": MODES[bench.mode], "drive_weight": w,
              "dt_s": dt, "band_hz": [round(band[0], 4), round(band[1], 3)],
              "target": target_text,
              "method": {"relaxation": RELAXATION, "regularisation": REGULARISATION,
                         "correction_band_hz": [round(band[0], 4), round(f_top, 3)],
                         "min_coherence": MIN_COHERENCE, "min_improvement": MIN_IMPROVEMENT},
              "identification": ident_entry, "iterations": rows,
              "best_iteration": best[2], "stopped": stopped,
              "wall_s": round(time.perf_counter() - t0, 3)}
    if first.report.get("motion") is not None:
        result["motion"] = first.report["motion"]
    if bench.mode == "table-alone":
        result["hybrid_test"] = bench.hybrid_test(best[1], seed, say)
    result["drive"] = best[1]
    if out is not None:
        write_outputs(result, out)
    return result


#: top of the IEEE 693 check: the RRS reaches the ZPA at 33 Hz
IEEE693_TOP_HZ = 33.0


def ieee693_envelope(measured: np.ndarray, dt: float, f_lo: float, level: str, damping: float,
                     factor: float = 1.0) -> dict:
    """The table's test response spectrum (TRS) over the IEEE 693 RRS, ``f_lo`` … 33 Hz.

    The TRS at the RRS's own damping (2 % for the standard's usual one), 40
    log-spaced frequencies; IEEE 693-2005 asks the TRS to envelop the RRS
    (``min ≥ 1``).
    """
    from vlab.motion.record import G
    from vlab.motion.spectrum import ieee693_rrs
    f = np.geomspace(f_lo, min(IEEE693_TOP_HZ, 0.45 / dt), 40)
    trs = response_spectrum(np.asarray(measured, float), dt, f, damping)
    r = trs / (factor * ieee693_rrs(f, level, damping) * G)
    return {"trs_over_rrs_min": round(float(np.min(r)), 4),
            "trs_over_rrs_max": round(float(np.max(r)), 4),
            "f_at_min_hz": round(float(f[int(np.argmin(r))]), 3),
            "band_hz": [round(float(f[0]), 4), round(float(f[-1]), 3)], "damping": damping,
            "level": level, "rrs_factor": round(factor, 4)}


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
    ieee = all("ieee693" in r for r in rows)
    fig = Figure(figsize=(13.5 if ieee else 9, 3.6))
    axes = fig.subplots(1, 3 if ieee else 2)
    ax1, ax2 = axes[0], axes[1]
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
    if ieee:
        e = rows[0]["ieee693"]
        ax3 = axes[2]
        ax3.plot(it, [r["ieee693"]["trs_over_rrs_min"] for r in rows], "v-", label="min")
        ax3.plot(it, [r["ieee693"]["trs_over_rrs_max"] for r in rows], "^-", label="max")
        ax3.axhline(1.0, color="k", lw=0.8)
        ax3.set_xlabel("iteration")
        ax3.set_ylabel(f"TRS / RRS ({100 * e['damping']:g} %, {e['band_hz'][0]:g}-"
                       f"{e['band_hz'][1]:g} Hz)")
        ax3.set_title(f"IEEE 693 {e['level']}")
        ax3.legend()
        ax3.grid(alpha=0.3)
    fig.tight_layout()
    FigureCanvasAgg(fig).print_png(str(path))
    return path
