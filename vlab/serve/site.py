"""The experimental site: the physical half of a lab, driven by a remote numerical model.

The site owns what ``vlab rehearse`` owns on the physical side — the lab's
commissioning (identification, compensator design: the lab's ``assemble``),
its loading system and compensator, its sensors and interlocks — and runs
them at the lab's loop rate through :meth:`HybridTest.run_steps
<vlab.hybrid.loop.HybridTest.run_steps>`, the same loop body as a rehearsal.
The computational half is the client's: it sends trial displacements of the
interface DOFs (relative to the ground) at its own time step.

Interval handling
-----------------
OpenSees sends one *step* between two commitStates (5): one or more
setTrialResponse (3) at the step's time, each followed by get-requests (10
getForce, 13 getTangentStiff, 14 getDamp). Measured with openseespy 3.7:

* explicit integrators (``NewmarkExplicit``, ``AlphaOS``): ``3 x, 14, 10, 14,
  3 x, 5`` — the second trial repeats the first, which is final (AlphaOS's
  elements only ever see its predictor);
* implicit ones (``Newmark``, ``HHT``, ``GeneralizedAlpha`` with ``Linear``):
  ``3 x_pred, 13, 14, 10, 14, 3 x, 5`` — the first trial is the predictor
  (the last committed displacement), the last the solution; ``HHT`` and
  ``GeneralizedAlpha`` send their trials at ``t_k + α_f Δt`` and one more,
  the committed displacement, just before 5; ``Newton`` (``test FixedNumIter
  N``) adds a trial and a force request per iteration.

The rule: **the physical half moves once per step, toward the step's final
trial**, over the loop steps ``n`` with ``t_k < (n+1)Δt ≤ t_{k+1}`` (times
rounded to the loop step), and never toward a predictor or an intermediate
iterate. The target on the interval is the quadratic through the last two
executed trials and the new one (linear on the first interval): it starts at
the last executed trial and ends at the new one, and its curvature is the
trials' second difference, so an ideal loading system reads the specimen's
inertia force. Which trial is final depends on the integrator:

* *explicit* (the site's start): the first trial at a new time is final; the
  interval runs at the first getForce (or commitState, or the next new-time
  trial) and getForce answers the measured force;
* *implicit*: from the first step whose trial is corrected — a trial at the
  same time with other displacements, after a force request — the last
  trial before commitState is final; the interval runs at commitState (or
  the next new-time trial), and a force request before it is answered from
  the last measurement and the specimen's tangent ``K``:
  ``f = f_m + K (x_trial − x_m)`` (``f_m``, ``x_m``: the measured interface
  forces and displacements at the end of the last interval). For a linear
  specimen and the right ``K`` this is the force the implicit integrator
  would have measured; the specimen's damping and inertia in ``f_m`` enter
  one step late.

A trial at the same time after the interval ran becomes the start of the
next interval (the physical state never reverts; only the step in which an
implicit client is recognised does this). A trial at an earlier time stops
the test.
"""

from __future__ import annotations

import copy
import math
import time
from typing import Any, Optional, Mapping

import numpy as np

from vlab.errors import InputError
from vlab.hybrid.loop import HybridTest
from vlab.labs import get_preset
from vlab.params import ParamSet
from vlab.record import Record, WritesColumns
from vlab.rehearsal import loop_motion, make_compensators, neutral_lab_factors, _track
from vlab.serve.interface import site_interface
from vlab.serve.stiffness import PROBE_FREQ_HZ, STIFFNESS_SOURCES, identify_stiffness
from vlab.specimen import substeps_per_control_step

__all__ = ["TrialPath", "ExperimentalSite", "DEFAULT_MAX_DURATION_S"]

#: longest test a site is built for (sensor noise and histories are preallocated), s
DEFAULT_MAX_DURATION_S = 300.0


class TrialPath(WritesColumns):
    """The partition of a served test: the loading targets follow the client's trials.

    The path of an interval ``t0 → t1`` is ``x0 + s·(t − t0) + c·(t − t0)(t − t1)``
    per DOF (Python floats: a served lab has a few interface DOFs, and this runs
    at every loop step).

    Parameters
    ----------
    dofs : sequence of str
        Interface DOF names.
    channels : sequence of str
        The lab's loading channels (one per interface DOF).
    dt : float
        Loop step, s.
    ideal_inertia : ndarray, shape (n, n)
        Mass added to the measured forces (see :mod:`vlab.serve.interface`), kg.
    state : object, optional
        The lab partition's integrator, when the lab's loading system reads its
        ``x, v, a, v_pred``: the interface entries are kept on the target path.
    state_index : sequence of int, optional
        The interface DOFs' positions in ``state``.
    """

    def __init__(self, dofs, channels, dt: float, ideal_inertia: np.ndarray, state=None,
                 state_index=None):
        n = len(dofs)
        self.dofs = tuple(dofs)
        self.channels = tuple(channels)
        self.dt = float(dt)
        self.n = n
        self.t0 = self.t1 = 0.0
        self.x0 = [0.0] * n
        self.slope = [0.0] * n
        self.curv = [0.0] * n
        self.inertia = np.asarray(ideal_inertia, float)
        self.has_inertia = bool(np.any(self.inertia))
        self.measured = np.zeros(n)
        self.force = np.zeros(n)     # answered to the client
        self.target = [0.0] * n
        self.vel = [0.0] * n
        self._acc = np.zeros(n)
        self._state = state
        self._idx = [int(i) for i in (state_index if state_index is not None else range(n))]
        self._cols: list[int] = []

    def set_interval(self, t0: float, x0, t1: float, x1, t_prev: Optional[float], x_prev) -> None:
        """The target path of the interval ``t0 → t1``.

        Parameters
        ----------
        t0, t1 : float
            Start and end times, s (``t1 > t0``).
        x0, x1 : ndarray
            Trials at ``t0`` and ``t1``, m.
        t_prev : float or None
            Time of the trial before ``t0`` (None: first interval, linear path).
        x_prev : ndarray or None
            That trial, m.
        """
        self.t0, self.t1 = float(t0), float(t1)
        for i in range(self.n):
            a0, a1 = float(x0[i]), float(x1[i])
            s1 = (a1 - a0) / (t1 - t0)
            self.x0[i] = a0
            self.slope[i] = s1
            self.curv[i] = 0.0 if t_prev is None else \
                (s1 - (a0 - float(x_prev[i])) / (t0 - t_prev)) / (t1 - t_prev)
            self._acc[i] = 2.0 * self.curv[i]

    # -------------------------------------------------------------- partition protocol
    def columns(self) -> list[str]:
        """Record columns of the served interface."""
        cols = []
        for d in self.dofs:
            cols += [f"trial.{d}.disp", f"trial.{d}.vel", f"interface.{d}.force"]
        return cols

    def propose(self, n: int, targets: np.ndarray) -> None:
        """Targets on the path at the end of step ``n``.

        Parameters
        ----------
        n : int
            Step.
        targets : ndarray
            Filled with the interface displacements, m.
        """
        t = (n + 1) * self.dt
        a, b = t - self.t0, t - self.t1
        ab, apb = a * b, a + b
        x0, sl, cv, tgt, vel = self.x0, self.slope, self.curv, self.target, self.vel
        st = self._state
        if st is not None:          # the path at the start of the step, for the loading system
            a0 = a - self.dt
            b0 = b - self.dt
            for i, j in enumerate(self._idx):
                st.x[j] = x0[i] + sl[i] * a0 + cv[i] * a0 * b0
                st.v[j] = sl[i] + cv[i] * (a0 + b0)
                st.a[j] = 2.0 * cv[i]
        for i in range(self.n):
            x = x0[i] + sl[i] * a + cv[i] * ab
            tgt[i] = x
            vel[i] = sl[i] + cv[i] * apb
            targets[i] = x
        if st is not None:
            for i, j in enumerate(self._idx):
                st.v_pred[j] = vel[i]

    def commit(self, n: int, interface: np.ndarray) -> None:
        """Keep the measured interface forces of step ``n`` (N).

        Parameters
        ----------
        n : int
            Step.
        interface : ndarray
            Measured forces on the interface DOFs, N (resisting sign).
        """
        self.measured[:] = interface
        if self.has_inertia:
            np.dot(self.inertia, self._acc, out=self.force)
            self.force += interface
        else:
            self.force[:] = interface

    def record(self, n: int, row: np.ndarray) -> None:
        """Trial path and the answered forces of step ``n``.

        Parameters
        ----------
        n : int
            Step.
        row : ndarray
            The record row.
        """
        c, f = self._cols, self.force
        for i in range(self.n):
            row[c[3 * i]] = self.target[i]
            row[c[3 * i + 1]] = self.vel[i]
            row[c[3 * i + 2]] = f[i]


class ExperimentalSite:
    """One served test of a lab: commissioning, then intervals driven by the client's trials.

    Parameters
    ----------
    lab : str
        Preset id.
    overrides : mapping, optional
        ``{dotted key: value}`` as ``--set``.
    compensator : str, optional
        ``--compensator`` (default: the lab's).
    ideal : bool
        Ideal loading system and exact sensors.
    seed : int, optional
        Seed of every random element.
    max_duration_s : float
        Longest test, s (histories and sensor noise are preallocated for it).
    stiffness : {"identified", "nominal"}
        The specimen stiffness answered (:mod:`vlab.serve.stiffness`).
    """

    def __init__(self, lab: str, overrides: Optional[Mapping[str, Any]] = None,
                 compensator: Any = None, ideal: bool = False, seed: Optional[int] = None,
                 max_duration_s: Optional[float] = DEFAULT_MAX_DURATION_S,
                 stiffness: str = "identified", motion: Any = None,
                 pga_g: Optional[float] = None):
        t_build = time.perf_counter()
        preset = get_preset(lab)
        if pga_g is not None and motion is None:
            raise InputError(f"--pga {pga_g!r} g without --motion: give the motion to scale")
        # a motion's own factors are folded into it (as rehearse does): the lab applies none
        p = ParamSet(preset.params, overrides if motion is None
                     else neutral_lab_factors(preset, overrides))
        self.preset, self.p, self.ideal, self.seed = preset, p, bool(ideal), seed
        self.interface = iface = site_interface(preset, p)
        _check_damper_law(preset, p, iface, motion is not None)
        kind = preset.kind
        dt, dt_phys = kind.loop_steps(p)
        substeps_per_control_step(dt, dt_phys)
        if stiffness not in STIFFNESS_SOURCES:
            raise InputError(f"--stiffness {stiffness!r}: expected one of "
                             f"{', '.join(STIFFNESS_SOURCES)}")
        self.dt = dt
        self.motion = None
        ground = None
        if motion is not None:
            mot, on_loop = loop_motion(preset, motion, pga_g, None, None, seed, dt, overrides)
            ground = np.asarray(on_loop.acc, float)
            self.motion = {"name": mot.name, "pga_g": float(on_loop.pga_g), "dt_s": float(mot.dt),
                           "duration_s": float(mot.duration), "clock": "the client's trial times"}
            if max_duration_s is None:
                max_duration_s = (len(ground) - 1) * dt
            elif max_duration_s > (len(ground) - 1) * dt + 1e-9:
                raise InputError(f"--motion {mot.name}: {mot.duration:g} s, shorter than the test "
                                 f"the site is built for ({max_duration_s:g} s, --max-duration)")
        elif max_duration_s is None:
            max_duration_s = DEFAULT_MAX_DURATION_S
        if not (max_duration_s > 0 and math.isfinite(max_duration_s)):
            raise InputError(f"maximum duration {max_duration_s!r} s: expected a positive number")
        self.n_max = int(math.ceil(max_duration_s / dt - 1e-9))
        self._ground = np.zeros(self.n_max + 1)
        if ground is not None:
            self._ground[:] = ground[: self.n_max + 1]
        comps = make_compensators(preset, compensator)
        comp = comps[preset.primary_channel] if set(comps) == {preset.primary_channel} else comps
        self.compensator_names = {ch: getattr(c, "name", type(c).__name__) for ch, c in comps.items()}
        rng = np.random.default_rng(seed)
        self._compensator_spec = compensator
        twin_rng = copy.deepcopy(rng)       # the twin of the stiffness probe draws the same
        parts = self._assemble(self.n_max, rng, comp, self._ground)
        lab_partition, loading, info, self.path, self.record, self.test = parts
        self.info = info
        self.monitor_note = _without_energy_monitor(lab_partition)
        self.loading = loading
        self.stiffness_mode = stiffness
        self.probe = None
        if stiffness == "identified":
            self.probe = self._identify(twin_rng)
            self.stiffness = np.asarray(self.probe["stiffness"], float)
            self.stiffness_source = (f"identified at commissioning: {PROBE_FREQ_HZ:g} Hz sine of "
                                     f"{1e3 * min(self.probe['amplitude_m']):g} mm per DOF on a "
                                     f"twin of the loading system")
        else:
            self.stiffness = np.asarray(iface.specimen_stiffness, float)
            self.stiffness_source = iface.stiffness_source
        self.setup_s = time.perf_counter() - t_build
        n = len(iface.dofs)
        self.n = n
        # trials: (t_prev, x_prev) → (t_a, x_a) → (t_b, x_b) pending end
        self._t_prev: Optional[float] = None
        self._x_prev = np.zeros(n)
        self._t_a = 0.0
        self._x_a = np.zeros(n)
        self._t_b = 0.0
        self._x_b = np.zeros(n)
        self._pending = False
        self._eps = 1e-6 * dt
        # implicit client: force requests before commit answered f_m + K (x − x_m)
        self.implicit = False
        self.implicit_from_step: Optional[int] = None
        self.tangent_answers = 0
        self.steps = 0                  # commitStates
        self._answer = np.zeros(n)
        self._dx = np.zeros(n)
        self._x_meas = np.zeros(n)
        self._meas_cols = [self.record.col(f"{ch}.measured") for ch in preset.actuators]
        self.n_done = 0
        self.intervals = 0
        self.corrections = 0
        self.empty_intervals = 0
        self.loop_wall_s = 0.0
        self.status = "running"
        self.abort_reason: Optional[str] = None

    def _assemble(self, n_steps: int, rng, comp, ground=None):
        """The lab's loading system under a trial path.

        Returns ``(partition, loading, info, path, record, test)``.

        ``ground`` (loop rate, m/s²) reaches only what reads it besides the
        specimen (a damper law's absolute accelerations): the client applies
        the ground motion to the structure; zero by default.
        """
        preset, p, iface = self.preset, self.p, self.interface
        g = np.zeros(n_steps + 1) if ground is None else ground
        partition, loading, info = preset.kind.assemble(p, g, comp, self.ideal, rng)
        integ = getattr(partition, "integrator", None) if iface.loading_reads_state else None
        path = TrialPath(iface.dofs, preset.actuators, self.dt, iface.ideal_inertia, integ,
                         iface.interface_index)
        record = Record(path.columns() + loading.columns(), n_steps)
        path.bind(record)
        loading.bind(record)
        test = HybridTest(path, loading, self.dt, n_steps, record)
        return partition, loading, info, path, record, test

    def _identify(self, rng) -> dict:
        """The stiffness probe on a twin of the loading system (:mod:`vlab.serve.stiffness`)."""
        preset = self.preset

        def build(n_steps):
            comps = make_compensators(preset, self._compensator_spec)
            primary = preset.primary_channel
            comp = comps[primary] if set(comps) == {primary} else comps
            partition, _, _, path, record, test = self._assemble(n_steps, rng, comp)
            _without_energy_monitor(partition)
            return path, test, record, [record.col(f"{ch}.measured") for ch in preset.actuators]
        strokes = [s.stroke_m for s in preset.kind.actuator_specs(self.p)]
        res = identify_stiffness(build, len(self.interface.dofs), self.dt, strokes)
        if res["stiffness"] is None:
            raise InputError(f"{preset.id}: the stiffness probe at commissioning stopped "
                             f"({res['aborted']}); serve with --stiffness nominal")
        return res

    # ------------------------------------------------------------------ client actions
    @property
    def stopped(self) -> bool:
        """True once an interlock (or a bad trial) has stopped the physical test."""
        return self.abort_reason is not None

    @property
    def time(self) -> float:
        """Test time reached by the physical half, s."""
        return self.n_done * self.dt

    def trial(self, disp: np.ndarray, t: float) -> None:
        """A setTrialResponse: trial interface displacements (m) at time ``t`` (s).

        Parameters
        ----------
        disp : ndarray, shape (n,)
            Displacements relative to the ground, m.
        t : float
            The client's time, s.
        """
        if self.stopped:
            return
        if not (math.isfinite(t) and all(math.isfinite(v) for v in disp)):
            self._stop(f"non-finite trial from the client at t={self._t_b:.4f} s "
                       f"(time {t!r}, displacements {np.asarray(disp).tolist()})")
            return
        if t > self._t_b + self._eps:
            if self._pending:
                self._run_interval()
                if self.stopped:
                    return
            if self._t_b > 0.0 or self._t_prev is not None or self.intervals:
                self._t_prev, self._x_prev[:] = self._t_a, self._x_a
            self._t_a, self._x_a[:] = self._t_b, self._x_b
            self._t_b, self._x_b[:] = t, disp
            self._pending = True
        elif t >= self._t_b - self._eps:
            if not self._pending:
                self.corrections += 1
                if not self.implicit:
                    xb = self._x_b
                    for i in range(self.n):
                        if float(disp[i]) != xb[i]:     # it iterates: the last trial is final
                            self.implicit = True
                            self.implicit_from_step = self.steps + 1
                            break
            self._x_b[:] = disp
        else:
            self._stop(f"trial at t={t:.6g} s is earlier than the last one at t={self._t_b:.6g} s; "
                       f"the physical state cannot revert")

    def force(self) -> np.ndarray:
        """getForce: the interface forces at the current trial, N.

        Explicit client: the interval runs and the measured forces at its end
        are answered. Implicit client: nothing runs; the answer is
        ``f_m + K (x_trial − x_m)`` (see the module's docstring).
        """
        if not self.implicit or self.stopped:
            if self._pending and not self.stopped:
                self._run_interval()
            return self.path.force
        dx, xm, xb = self._dx, self._x_meas, self._x_b
        for i in range(self.n):
            dx[i] = xb[i] - xm[i]
        np.dot(self.stiffness, dx, out=self._answer)
        self._answer += self.path.force
        self.tangent_answers += 1
        return self._answer

    def commit(self) -> None:
        """commitState: the step's last trial is final; its interval runs (if not yet)."""
        self.steps += 1
        if self._pending and not self.stopped:
            self._run_interval()

    def _run_interval(self) -> None:
        self._pending = False
        t_a, t_b = self._t_a, self._t_b
        n1 = int(round(t_b / self.dt))
        if n1 > self.n_max:
            if self.motion is not None:
                self._stop(f"the client's time {t_b:.4f} s is past the end of --motion "
                           f"{self.motion['name']} ({self.n_max * self.dt:g} s): the motion is "
                           f"shorter than the test")
            else:
                self._stop(f"the client's time {t_b:.4f} s is past the longest test the site "
                           f"was built for ({self.n_max * self.dt:g} s, --max-duration)")
            return
        self.intervals += 1
        self.path.set_interval(t_a, self._x_a, t_b, self._x_b, self._t_prev,
                               self._x_prev if self._t_prev is not None else None)
        if n1 <= self.n_done:
            self.empty_intervals += 1
            return
        w0 = time.perf_counter()
        self.n_done, reason = self.test.run_steps(self.n_done, n1)
        self.loop_wall_s += time.perf_counter() - w0
        if self.n_done:
            row = self.record.data[self.n_done - 1]
            for i, c in enumerate(self._meas_cols):
                self._x_meas[i] = row[c]
        if reason is not None:
            self._stop(reason)

    def _stop(self, reason: str) -> None:
        self.abort_reason = reason
        self.status = "aborted"

    # ------------------------------------------------------------------ results
    def finish(self, status: str, reason: Optional[str] = None):
        """End the test; return the :class:`~vlab.rehearsal.Result` (report, record).

        Parameters
        ----------
        status : str
            ``completed``, ``aborted`` or ``interrupted`` (an interlock already
            recorded keeps ``aborted`` and its reason).
        reason : str, optional
            Why the test ended early.
        """
        from vlab.rehearsal import Result
        if self.abort_reason is not None:
            status, reason = "aborted", self.abort_reason
        self.status, self.abort_reason = status, reason
        n = self.n_done
        rec = Record(self.record.columns, 0)      # the rows run, not the preallocated test
        rec.data = self.record.data[:n].copy()
        rec.n = n
        rec.add("time", self.dt * np.arange(1, n + 1))
        preset, p = self.preset, self.p
        tracking = {}
        if n > 1:
            for ch in preset.actuators:
                tracking[ch] = _track(rec[f"{ch}.target"], rec[f"{ch}.measured"], self.dt)

        def peak(column: str) -> float:
            return float(np.max(np.abs(rec[column]))) if n and column in rec else 0.0

        limits = {}
        if not self.ideal:
            for ch, spec in zip(preset.actuators, preset.kind.actuator_specs(p)):
                limits[ch] = {"stroke": [peak(f"{ch}.stroke"), spec.stroke_m],
                              "velocity": [peak(f"{ch}.velocity"), spec.velocity_capacity_m_s],
                              "force": [peak(f"{ch}.force"), spec.force_capacity_n]}
        names = self.compensator_names
        simulated = n * self.dt
        wall = self.loop_wall_s
        report = {
            "lab": preset.id, "status": status, "abort_reason": reason, "ideal": self.ideal,
            "compensator": None if self.ideal else (names[preset.primary_channel]
                                                    if set(names) == {preset.primary_channel}
                                                    else names),
            "seed": self.seed, "parameters": p.changed(),
            "interface": {"dofs": list(self.interface.dofs), "channels": list(preset.actuators),
                          "stiffness_answered": self.stiffness.tolist(),
                          "stiffness_source": self.stiffness_source,
                          "stiffness_nominal": np.asarray(self.interface.specimen_stiffness,
                                                          float).tolist(),
                          "ideal_inertia_added_kg": np.diag(self.interface.ideal_inertia).tolist()},
            "timing": {"dt_control_s": self.dt, "dt_physics_s": self.dt / self.loading.specimen.nsub,
                       "simulated_s": simulated, "wall_s": wall,
                       "real_time_factor": simulated / wall if wall > 0 else 0.0,
                       "setup_s": self.setup_s},
            "intervals": {"count": self.intervals, "corrections": self.corrections,
                          "without_loop_steps": self.empty_intervals, "loop_steps": n},
            "client": {"integrator": "implicit" if self.implicit else "explicit",
                       "steps": self.steps, "implicit_from_step": self.implicit_from_step,
                       "tangent_answers": self.tangent_answers,
                       "rule": ("each step's last trial before commitState executed; force "
                                "requests before it answered f_m + K (x_trial - x_m)")
                       if self.implicit else
                       "each step's first trial executed at the first force request"},
            "tracking": {k: {"delay_ms": round(v.delay_ms, 3), "rms_error_pct": round(v.rms_error_pct, 3),
                             "peak_error_pct": round(v.peak_error_pct, 3)} for k, v in tracking.items()},
            "peaks": {f"trial.{d}.disp": peak(f"trial.{d}.disp") for d in self.interface.dofs}
            | {f"interface.{d}.force": peak(f"interface.{d}.force") for d in self.interface.dofs},
            "limits": limits,
            "accuracy": {},
        }
        report["motion"] = self.motion or {"name": None, "note": "no ground motion on the site: "
                                           "the client applies it to the structure"}
        if self.probe is not None:
            report["interface"]["stiffness_probe"] = {
                k: self.probe[k] for k in ("amplitude_m", "freq_hz", "duration_s", "fit_r2")}
        if self.monitor_note:
            report["instability_monitor"] = self.monitor_note
        report.update(self.info)
        return Result(report=report, record=rec, status=status, abort_reason=reason,
                      tracking=tracking, preset=preset, params=p,
                      model=self.loading.specimen.model, qpos=self.test.qpos[:n])

    def history_columns(self) -> list[str]:
        """Columns of histories.csv: time, the channels, the served interface, the rest."""
        cols = list(self.record.columns) + ["time"]
        head = ["time"]
        for ch in self.preset.actuators:
            head += [c for c in (f"{ch}.target", f"{ch}.command", f"{ch}.measured") if c in cols]
        head += self.path.columns()
        return head + [c for c in cols if c not in head]


def _check_damper_law(preset, p: ParamSet, iface, has_motion: bool) -> None:
    """Refuse a damper law whose absolute floor accelerations the site cannot form.

    They are the trials' accelerations plus the ground's: the ground on the
    client's clock comes with ``--motion``, and every floor the law reads must
    be an interface DOF (the others' accelerations stay in the client).
    """
    if "damper.control" not in {q.key for q in preset.params}:
        return
    law = p["damper.control"]
    if law in ("passive-on", "passive-off"):
        return
    hidden = [d for d in iface.substructure_dofs if d not in iface.dofs]
    if hidden:
        raise InputError(f"damper.control={law!r}: {preset.id}'s damper law reads the absolute "
                         f"accelerations of {', '.join(hidden)}, which stay in the client "
                         f"(genericClient carries the interface DOFs only); served, use "
                         f"passive-on or passive-off (--set damper.control=passive-on)")
    if not has_motion:
        raise InputError(f"damper.control={law!r}: {preset.id}'s damper law needs the absolute "
                         f"floor accelerations, which need the ground acceleration: give the "
                         f"client's motion with --motion (and --pga), or use passive-on or "
                         f"passive-off (--set damper.control=passive-on)")


def _without_energy_monitor(partition) -> Optional[str]:
    """Switch off an energy-balance instability monitor that reads the lab's own partition.

    Its dissipated energy is the numerical substructure's, which stays in the
    client: the lab partition is not run here, so it would read zero.
    """
    if hasattr(partition, "energy_dissipated"):
        partition.energy_dissipated = math.inf
        return ("off: the energy-balance monitor needs the numerical substructure's dissipated "
                "energy, which stays in the client")
    return None
