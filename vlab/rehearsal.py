"""One rehearsal: build a preset's test, run it, simulate the reference, report.

This is what ``vlab rehearse`` and :func:`vlab.rehearse` do.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Optional

import numpy as np

from vlab import metrics
from vlab.controllers.base import Compensator
from vlab.errors import InputError
from vlab.hybrid.loop import HybridTest
from vlab.labs import Preset, get_preset
from vlab.motion import Motion, load_motion
from vlab.params import ParamSet
from vlab.record import Record
from vlab.specimen import substeps_per_control_step

G = 9.80665


@dataclass
class Tracking:
    """How well one loading channel followed its target.

    Attributes
    ----------
    delay_ms : float
        Lag of measured behind target maximising their cross-correlation, ms.
    rms_error_pct, peak_error_pct : float
        Normalised errors (PRODUCT.md), %.
    """

    delay_ms: float
    rms_error_pct: float
    peak_error_pct: float


@dataclass
class Result:
    """The outcome of a rehearsal.

    Attributes
    ----------
    report : dict
        Everything written to ``report.json``.
    record : Record
        All histories (one row per loop step).
    status : str
        ``"completed"`` or ``"aborted"``.
    abort_reason : str or None
    tracking : dict[str, Tracking]
    preset : Preset
        The preset that was run.
    params : ParamSet
        Its parameter values.
    model : mujoco.MjModel
        The compiled physical half.
    qpos : ndarray, shape (steps, nq)
        Joint positions of the physical half after every step (for 3D replay).
    """

    report: dict
    record: Record
    status: str = ""
    abort_reason: Optional[str] = None
    tracking: dict = field(default_factory=dict)
    preset: Optional[Preset] = None
    params: Optional[ParamSet] = None
    model: Any = None
    qpos: Any = None

    @property
    def histories(self) -> dict[str, np.ndarray]:
        """The histories.csv columns as named arrays (SI units)."""
        return {c: self.record[c] for c in history_columns(self.record)}

    @property
    def accuracy(self) -> dict:
        """``report['accuracy']``: ``{output: {"rms_error_pct", "peak_error_pct"}}``."""
        return self.report["accuracy"]

    def __getattr__(self, key: str):
        # the other report.json entries as attributes: timing, peaks, limits, motion, …
        report = self.__dict__.get("report") or {}
        if key in report:
            return report[key]
        raise AttributeError(f"Result has no attribute {key!r}; report keys: {', '.join(report)}")

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second of the hybrid loop."""
        return self.report["timing"]["real_time_factor"]


def history_columns(record: Record) -> list[str]:
    """The columns of histories.csv, in PRODUCT.md's order, then the extras."""
    cols = [c for c in record.columns]
    head = ["time", "ground_acc"]
    floors = sorted({int(c.split(".")[1][5:]) for c in cols if c.startswith("hybrid.floor")})
    for i in floors:
        head += [f"hybrid.floor{i}.disp", f"hybrid.floor{i}.abs_acc",
                 f"reference.floor{i}.disp", f"reference.floor{i}.abs_acc"]
    chans = [c[: -len(".target")] for c in cols if c.endswith(".target")]
    for ch in chans:
        head += [f"{ch}.target", f"{ch}.command", f"{ch}.measured"]
    return head + [c for c in cols if c not in head]


def make_compensators(preset: Preset, spec: Any) -> dict[str, Compensator]:
    """``{channel: compensator}`` from ``--compensator``/``compensator=``.

    ``spec`` is None (the preset's default on its primary channel), a name, a
    user controller or python-control model (primary channel), or a dict
    ``{channel: any of those}``.
    """
    from vlab.controllers.user import as_compensator
    allowed = preset.compensated_channels or preset.actuators[-1:]
    if spec is None:
        spec = preset.default_compensator
    items = spec.items() if isinstance(spec, dict) else [(preset.primary_channel, spec)]
    out = {}
    for channel, obj in items:
        if channel not in allowed:
            raise InputError(f"channel {channel!r} of {preset.id} takes no compensator; "
                             f"channels that do: {', '.join(allowed)}")
        out[channel] = as_compensator(obj, channel, preset.compensators, preset.mimo_channels)
    return out


#: lab parameters that scale the lab's own default motion (lehigh: intensity 15 %/50 %, time √0.6)
LAB_MOTION_FACTORS = ("motion.intensity", "motion.time_scale")


def lab_motion_factors(preset: Preset, motion: Any, pga_g: Optional[float],
                       time_scale: Optional[float],
                       overrides: Optional[Mapping[str, Any]] = None) -> tuple[float, float]:
    """The lab's own default intensity and time factors that apply to this test's motion.

    A lab's ``motion.intensity`` and ``motion.time_scale`` defaults belong to its
    default motion: they apply when no motion is given, and not to a motion the
    user gives, nor once ``--pga`` / ``--time-scale`` say what the test applies.
    A factor set explicitly (``overrides``) is not one of these: the lab
    applies it, on top of any motion.

    Parameters
    ----------
    preset : Preset
    motion : str, Motion or None
        The motion asked for (None: the preset's default).
    pga_g, time_scale : float or None
        ``--pga`` (g) and ``--time-scale`` as given.
    overrides : mapping, optional
        ``--set`` values.

    Returns
    -------
    (intensity, time_scale) : tuple of float
        Factors on the acceleration and on the time axis (1 when they do not apply).
    """
    declared = {q.key: q.default for q in preset.params}
    given = overrides or {}
    default = motion is None and pga_g is None and "motion.intensity" not in given
    intensity = declared.get("motion.intensity", 1.0) if default else 1.0
    default_t = motion is None and time_scale is None and "motion.time_scale" not in given
    scale = declared.get("motion.time_scale", 1.0) if default_t else 1.0
    return float(intensity), float(scale)


def neutral_lab_factors(preset: Preset, overrides: Optional[Mapping[str, Any]]) -> dict:
    """``overrides`` with the lab's motion factors set to 1 unless given explicitly.

    The factors of the default motion are folded into the motion itself
    (:func:`prepare_motion`), so the lab must not apply them again; a factor
    set with ``--set`` stays and the lab applies it on top.

    Parameters
    ----------
    preset : Preset
    overrides : mapping or None
        ``{dotted key: value}`` as ``--set``.
    """
    out = dict(overrides or {})
    declared = {q.key for q in preset.params}
    for key in LAB_MOTION_FACTORS:
        if key in declared and key not in out:
            out[key] = 1.0
    return out


def prepare_motion(preset: Preset, motion: Any, pga_g: Optional[float], time_scale: Optional[float],
                   duration: Optional[float], seed: Optional[int],
                   overrides: Optional[Mapping[str, Any]] = None) -> Motion:
    """Load, scale and cut the ground motion of a rehearsal (before resampling).

    The result is the motion the test applies: ``--pga`` and ``--time-scale``
    as given, or, for the preset's default motion, its default PGA and the
    lab's own intensity and time factors (:func:`lab_motion_factors`).
    """
    intensity, lab_time_scale = lab_motion_factors(preset, motion, pga_g, time_scale, overrides)
    if motion is None:
        mot = load_motion(preset.default_motion, seed)
        if pga_g is None:
            pga_g = preset.default_pga_g * intensity
    elif isinstance(motion, Motion):
        mot = motion
    else:
        mot = load_motion(str(motion), seed)
    if time_scale is None and lab_time_scale != 1.0:
        time_scale = lab_time_scale
    if time_scale is not None:
        if not time_scale > 0:
            raise InputError(f"--time-scale {time_scale!r}: expected a positive factor")
        mot = mot.time_scaled(time_scale)
    if pga_g is not None:
        if not pga_g > 0:
            raise InputError(f"--pga {pga_g!r} g: expected a positive acceleration in g")
        mot = mot.scaled_to_pga(pga_g)
    if duration is not None:
        if not duration > 0:
            raise InputError(f"--duration {duration!r} s: expected a positive number of seconds")
        mot = mot.truncated(duration)
    return mot


def loop_motion(preset: Preset, motion: Any, pga_g: Optional[float], time_scale: Optional[float],
                duration: Optional[float], seed: Optional[int], dt: float,
                overrides: Optional[Mapping[str, Any]] = None) -> tuple[Motion, Motion]:
    """The applied motion and the same motion at the loop step, peak as asked.

    With ``--pga``, the whole record is scaled, resampled to the loop step,
    scaled again on the loop grid (resampling moves the peak by up to a per
    cent), then cut: the loop sees the PGA that is asked for. Without it, the
    record is cut, then resampled.

    Parameters
    ----------
    preset : Preset
    motion : str, Motion or None
    pga_g, time_scale, duration : float or None
        As ``--pga`` (g), ``--time-scale``, ``--duration`` (s).
    seed : int or None
    dt : float
        Loop step, s.
    overrides : mapping, optional
        ``--set`` values (an explicit lab motion factor is the lab's to apply).

    Returns
    -------
    (motion, on_loop) : tuple of Motion
        The applied record at its own step, and at the loop step.
    """
    from vlab import guards
    if pga_g is None:
        mot = prepare_motion(preset, motion, pga_g, time_scale, duration, seed, overrides)
        guards.check_size(preset, mot.duration, dt)        # before resampling: bounded memory
        return mot, mot.resampled(dt)
    mot = prepare_motion(preset, motion, pga_g, time_scale, None, seed, overrides)
    guards.check_size(preset, mot.duration, dt)
    on_loop = mot.resampled(dt)
    if on_loop.pga > 0:
        on_loop = on_loop.scaled_to_pga(mot.pga_g)
    if duration is not None:
        if not duration > 0:
            raise InputError(f"--duration {duration!r} s: expected a positive number of seconds")
        mot, on_loop = mot.truncated(duration), on_loop.truncated(duration)
    return mot, on_loop


def _applied_motion(preset, p, motion, pga_g, time_scale, overrides, mot: Motion,
                    on_loop: Motion) -> dict:
    intensity, lab_ts = lab_motion_factors(preset, motion, pga_g, time_scale, overrides)
    extra_i, extra_ts = (float(p[k]) if k in p.declared else 1.0 for k in LAB_MOTION_FACTORS)
    return {"name": mot.name, "pga_g": float(on_loop.pga_g) * extra_i, "dt_s": float(mot.dt),
            "duration_s": float(mot.duration), "intensity": intensity * extra_i,
            "time_scale": (time_scale if time_scale is not None else lab_ts) * extra_ts}


def _track(target: np.ndarray, measured: np.ndarray, dt: float) -> Tracking:
    return Tracking(delay_ms=1e3 * metrics.delay_by_xcorr(target, measured, dt),
                    rms_error_pct=metrics.rms_error_pct(measured, target),
                    peak_error_pct=metrics.peak_error_pct(measured, target))


def _accuracy(record: Record, prefix: str, outputs) -> dict:
    out = {}
    for name in outputs:
        h, r = record[f"hybrid.{name}"], record[f"{prefix}.{name}"]
        out[name] = {"rms_error_pct": round(metrics.rms_error_pct(h, r), 3),
                     "peak_error_pct": round(metrics.peak_error_pct(h, r), 3)}
    return out


def _table_fidelity(table_acc, ground, dt) -> Optional[dict]:
    """A shake table's tracking and spectrum ratio (:mod:`vlab.table_fidelity`), as the lab states them."""
    if table_acc is None:
        return None
    from vlab.table_fidelity import table_fidelity
    measured, target, follows_motion = table_acc
    return table_fidelity(measured, target, ground if follows_motion else None, dt)


def _play_drive(drive, preset, partition, loading, ground, dt, ideal) -> Optional[dict]:
    """Put a drive (``--drive``) in place of the table's reference; its report entry."""
    if drive is None:
        return None
    from vlab import drive as drives
    if ideal:
        raise InputError("--drive with --ideal: the ideal table imposes the motion exactly; a "
                         "drive is played by the realistic table")
    path = None
    if isinstance(drive, np.ndarray):
        d = np.asarray(drive, float)
    else:
        path = drive
        d = drives.read_drive(path, len(ground), dt)
    drives.apply_drive(partition, loading, d, dt, preset.id)
    return drives.drive_info(path, d)


#: the seed of a rehearsal given none (sensor noise, synthetic motions): reports are reproducible
DEFAULT_SEED = 0
#: a lab's plant-uncertainty switch: its ``auto`` draws an uncertain plant only when the user gives
#: a seed (the default seed keeps the nominal plant)
UNCERTAINTY_MODE = "uncertainty.mode"


def rehearse(lab: str = "jhu-4story", motion: Any = None, pga_g: Optional[float] = None,
             time_scale: Optional[float] = None, duration: Optional[float] = None,
             overrides: Optional[Mapping[str, Any]] = None, compensator: Any = None,
             ideal: bool = False, seed: Optional[int] = None,
             progress: Optional[Callable[[float], None]] = None,
             record: Optional[str] = None, live: Any = None, faults: Any = None,
             drive: Any = None) -> Result:
    """Run one virtual RTHS of a preset and the reference simulation of the whole structure.

    Parameters
    ----------
    lab : str
        Preset id (``vlab labs``).
    motion : str or Motion, optional
        Motion spec (``--motion``) or a Motion; default: the preset's.
    pga_g : float, optional
        Scale the record to this PGA, g.
    time_scale : float, optional
        Similitude time scaling (time multiplied by this factor).
    duration : float, optional
        Simulate only the first ``duration`` seconds.
    overrides : mapping, optional
        ``{dotted key: value}`` as ``--set``.
    compensator : str or Compensator, optional
        Compensation of the preset's primary channel (a name from ``vlab describe``,
        a user controller with ``step(t, target, measured)``, or a python-control
        model), or ``{channel: …}`` for several channels; default: the preset's.
    ideal : bool
        Ideal loading system and exact sensors.
    seed : int, optional
        Seed of every random element; None: :data:`DEFAULT_SEED` (the same
        command gives the same report).
    progress : callable, optional
        Called with the completed fraction during the run.
    record : str or Path, optional
        Write a rerun recording of both halves to this ``.rrd`` file.
    live : {"native", "web"} or vlab.live.LiveStream, optional
        Stream the run to a rerun viewer while it runs (the same content lands
        in ``record``); see :mod:`vlab.live`.
    faults : str or sequence of str, optional
        Lab faults ``KIND[:CHANNEL]@T`` to inject (``--fault``, :mod:`vlab.faults`).
    drive : str, Path or ndarray, optional
        The table's displacement drive (``--drive``: a ``time,drive`` CSV, or
        the array, m, one sample per loop sample of the motion) played in place
        of the motion's displacement reference (:mod:`vlab.drive`).

    Returns
    -------
    Result
    """
    from vlab import bounds, guards
    preset = get_preset(lab)
    seed_given = seed is not None
    seed = bounds.check_seed(DEFAULT_SEED if seed is None else seed)
    fault_list = guards.parse_faults(faults, ideal)
    if duration is not None and duration > 0:
        bounds.check_duration(duration, "--duration")
    lab_values = neutral_lab_factors(preset, overrides)
    if not seed_given and UNCERTAINTY_MODE in {q.key for q in preset.params} \
            and lab_values.get(UNCERTAINTY_MODE, "auto") == "auto":
        lab_values[UNCERTAINTY_MODE] = "nominal"     # "auto": drawn only from a seed one gives
    p = ParamSet(preset.params, lab_values)
    explicit = ParamSet(preset.params, overrides).changed()
    kind = preset.kind
    dt, dt_phys = kind.loop_steps(p)
    substeps_per_control_step(dt, dt_phys)
    mot, on_loop = loop_motion(preset, motion, pga_g, time_scale, duration, seed, dt, overrides)
    ground = np.asarray(on_loop.acc, float)  # ground[n] at t = n·dt
    comps = make_compensators(preset, compensator)
    comp = comps[preset.primary_channel] if set(comps) == {preset.primary_channel} else comps
    rng = np.random.default_rng(seed)
    t_build = time.perf_counter()
    partition, loading, info = kind.assemble(p, ground, comp, ideal, rng)
    build_s = time.perf_counter() - t_build
    drive_entry = _play_drive(drive, preset, partition, loading, ground, dt, ideal)
    n_steps = len(ground) - 1
    cols = partition.columns() + loading.columns()
    guards.check_history(cols, loading, n_steps, dt)
    rec = Record(cols, n_steps)
    partition.bind(rec)
    loading.bind(rec)
    schedule, watch = guards.arm(preset, loading, p, dt, fault_list, ideal)
    test = HybridTest(partition, loading, dt, n_steps, rec, faults=schedule, watchdogs=watch)
    t_prepare = time.perf_counter()
    test.prepare()          # the compiled steps, if any: compiled or loaded from the cache
    build_s += time.perf_counter() - t_prepare
    stream = None
    if live is not None:
        from vlab.live import LiveStream
        stream = live if isinstance(live, LiveStream) else LiveStream(live)
        stream.attach(test, preset, record)
    outcome = guards.attributed(test.run(progress), schedule, dt)
    n = outcome.steps
    t = dt * np.arange(1, n + 1)
    rec.add("time", t)
    kind.add_outputs(p, rec, ground[: n + 1])
    # a lab whose outputs depend on its parameters (e.g. the number of storeys) lists them
    outputs = kind.output_names(p) or preset.outputs
    # a realistic table's acceleration and its target (the report's tracking.table and fidelity)
    table_acc = None if ideal or n <= 1 else kind.table_acceleration(p, rec, ground[: n + 1], dt)
    tracking = {}
    if n > 1:
        for ch in preset.actuators:
            if ch == "table" and table_acc is not None:
                tracking[ch] = _track(table_acc[1][1:], table_acc[0][1:], dt)
            else:
                tracking[ch] = _track(rec[f"{ch}.target"], rec[f"{ch}.measured"], dt)
    def peak(column: str) -> float:
        return float(np.max(np.abs(rec[column]))) if n else 0.0

    limits = {}
    if not ideal:
        for ch, spec in zip(preset.actuators, kind.actuator_specs(p)):
            limits[ch] = {"stroke": [peak(f"{ch}.stroke"), spec.stroke_m],
                          "velocity": [peak(f"{ch}.velocity"), spec.velocity_capacity_m_s],
                          "force": [peak(f"{ch}.force"), spec.force_capacity_n]}
    names = {ch: getattr(c, "name", type(c).__name__) for ch, c in comps.items()}
    simulated = n * dt
    report = {
        "lab": preset.id,
        "status": outcome.status,
        "abort_reason": outcome.abort_reason,
        "ideal": bool(ideal),
        "compensator": None if ideal else names if isinstance(comp, dict) else names[preset.primary_channel],
        "seed": seed,
        "parameters": explicit,
        "motion": _applied_motion(preset, p, motion, pga_g, time_scale, overrides, mot, on_loop),
        "timing": {"dt_control_s": dt, "dt_physics_s": dt / loading.specimen.nsub,
                   "simulated_s": simulated, "wall_s": outcome.wall_s,
                   "real_time_factor": simulated / outcome.wall_s if outcome.wall_s > 0 else 0.0,
                   "setup_s": build_s, "compiled_steps": outcome.compiled_steps},
        "tracking": {k: {"delay_ms": round(v.delay_ms, 3), "rms_error_pct": round(v.rms_error_pct, 3),
                         "peak_error_pct": round(v.peak_error_pct, 3)} for k, v in tracking.items()},
        "accuracy": _accuracy(rec, "reference", outputs) if n > 1 else {},
        "accuracy_vs_target_motion": _accuracy(rec, "reference_target", outputs) if n > 1 else {},
        "peaks": {f"hybrid.{o}": peak(f"hybrid.{o}") for o in outputs},
        "limits": limits,
    }
    report.update(info)
    if drive_entry is not None:
        report["drive"] = drive_entry
    if "applied_motion" in report:          # the lab's own record of its factors: as applied
        report["applied_motion"].update({k: report["motion"][k] for k in
                                         ("intensity", "time_scale", "pga_g")})
    report.update(guards.report_entries(outcome, schedule, dt))
    if n > 1:
        report.update(kind.extra_report(p, rec, ideal))
        fidelity = _table_fidelity(table_acc, ground[: n + 1], dt)
        if fidelity is not None:
            report["table_fidelity"] = fidelity
    result = Result(report=report, record=rec, status=outcome.status,
                    abort_reason=outcome.abort_reason, tracking=tracking, preset=preset, params=p,
                    model=loading.specimen.model, qpos=test.qpos)
    if stream is not None:
        t0 = time.perf_counter()
        stream.finish(result)
        report["timing"]["live_finish_s"] = time.perf_counter() - t0
        if record is not None:
            report["recording"] = str(record)
    elif record is not None:
        from vlab.recording import write_recording
        t0 = time.perf_counter()
        write_recording(result, record)
        report["timing"]["record_s"] = time.perf_counter() - t0
        report["recording"] = str(record)
    return result
