"""The RTHS loop: one step every Δt, in the order of DESIGN.md.

Per step ``n → n+1`` (``t = (n+1)·Δt``):

1. the ground motion sample ``ü_g(t)`` (inside the partition);
2. the computational substructure predicts its state at ``t`` (explicit
   integrator) and
3. the partition maps it to one target per loading channel
   (:meth:`Partition.propose`);
4. compensation and control turn targets into commands and
5. command-path filters (D/A range) into servo-valve signals
   (:meth:`LoadingSystem.drive`);
6. the physical half advances its physics substeps in MuJoCo;
7. sensors are read through the measurement path (:meth:`LoadingSystem.measure`);
8. the partition maps the measurements back and the integrator commits
   (:meth:`Partition.commit`);
9. the step is recorded and the interlocks see it (a limit, a NaN, a MuJoCo
   divergence stops the run like a lab interlock, keeping what was recorded).

Compiled steps: a loading system whose every part has a compiled kernel
offers :meth:`LoadingSystem.compiled_steps` — the same nine steps, for a
block of steps, in one compiled call (``vlab/jit.py``). The loop then runs
blocks of up to :data:`BLOCK` steps and does between them what needs Python:
watchdogs, progress, the stop signal, the reasons of a stop. The state lives in
the same arrays either way, so the two paths give the same histories (to
rounding; tested). A compensator without a kernel (a user's controller, a
built-in one that has none) is called from the block through object mode
(:mod:`vlab.controllers.kernel`), the rest of the step staying compiled. The
loop falls back to the plain steps for a configuration a lab's block does not
cover (a non-default part) and from the first lab fault on (faults change the
physical half from Python).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from typing import Callable, Optional, Protocol

import numpy as np

from vlab import jit
from vlab.controllers.kernel import take_failure
from vlab.controllers.user import ControllerError
from vlab.interrupt import STOP, deferred_signals
from vlab.record import Record
from vlab.specimen import DivergenceError, Specimen
from vlab.jit import njit
from vlab.watchdogs import CHECK_EVERY, watchdogs_step

#: what a block of compiled steps returns besides the steps done (:meth:`LoadingSystem.compiled_steps`)
STEP_OK, STEP_LIMIT, STEP_NONFINITE, STEP_DIVERGED, STEP_WATCHDOG, STEP_CONTROLLER = 0, 1, 2, 3, 4, 5
@njit
def end_of_step(n: int, within_limits: bool, targets, interface, watchdogs) -> int:
    """How compiled step ``n`` ends: :data:`STEP_OK` (go on) or why the test stops.

    The checks of the plain loop after a recorded step, in its order: the
    interlocks (``within_limits``, the lab's kernels), a non-finite target or
    measurement, the watchdogs (:func:`vlab.watchdogs.watchdogs_step`).

    Parameters
    ----------
    n : int
        The step just recorded.
    within_limits : bool
        Every interlock of the lab satisfied.
    targets, interface : ndarray
        The step's targets and interface measurements.
    watchdogs : tuple
        :func:`vlab.watchdogs.watchdogs_kernel`.
    """
    if not within_limits:
        return STEP_LIMIT
    if not math.isfinite(targets[0] + targets[-1] + interface[0] + interface[-1]):
        return STEP_NONFINITE
    if not watchdogs_step(watchdogs, n):
        return STEP_WATCHDOG
    return STEP_OK


#: use a loading system's compiled steps when it offers them (``VLAB_COMPILED_STEPS=0``: never;
#: tests switch it to compare the two paths)
COMPILED_STEPS = os.environ.get("VLAB_COMPILED_STEPS", "1").strip().lower() not in ("0", "false", "no", "off")
#: most steps in one compiled call (progress, watchdogs and the stop signal are seen between calls)
BLOCK = 256

class Partition(Protocol):
    """The computational substructure and its interface to the loading channels."""

    channels: tuple[str, ...]

    def propose(self, n: int, targets: np.ndarray) -> None:
        """Fill ``targets`` (one per channel) for the end of step ``n``."""

    def commit(self, n: int, interface: np.ndarray) -> None:
        """Take the interface measurements at the end of step ``n``; finish the step."""

    def record(self, n: int, row: np.ndarray) -> None:
        """Write the hybrid outputs of step ``n`` into a record row."""


class LoadingSystem(Protocol):
    """Compensation, control, actuators and sensors of the physical half."""

    specimen: Specimen

    def drive(self, n: int, t: float, targets: np.ndarray) -> None:
        """Turn targets into servo-valve commands (or, ideal, exact loads)."""

    def measure(self, n: int) -> np.ndarray:
        """Read the sensors after the physics step; return the interface measurements."""

    def record(self, n: int, row: np.ndarray) -> None:
        """Write targets, commands and measurements of step ``n`` into a record row."""

    def check(self, t: float) -> Optional[str]:
        """Return the reason to stop (a limit exceeded) or None."""

    # optional:
    # def compiled_steps(self, partition, rows, qpos, watchdogs) -> Optional[Callable[[int, int], tuple[int, int]]]:
    #     """Steps ``start … stop − 1`` in one compiled call, or None for this configuration.
    #
    #     ``rows`` is the record's data, ``qpos`` the loop's joint-position history,
    #     ``watchdogs`` a :class:`vlab.watchdogs.Watchdogs` (checked in the kernel every
    #     :data:`CHECK_EVERY` steps, after step n with ``n % CHECK_EVERY == CHECK_EVERY − 1``,
    #     :func:`vlab.watchdogs.watchdogs_check`) or None.
    #     The callable runs the steps (record rows and ``qpos`` filled) and returns
    #     ``(n_done, status)``: :data:`STEP_OK` (``n_done == stop``), or the first
    #     stop — :data:`STEP_LIMIT` (step ``n_done − 1`` recorded; :meth:`check`
    #     says why), :data:`STEP_NONFINITE` (recorded) or :data:`STEP_DIVERGED`
    #     (step ``n_done`` not recorded).
    #     """


@dataclass
class RunOutcome:
    """How a run ended.

    Attributes
    ----------
    status : str
        ``"completed"``, ``"aborted"`` or ``"interrupted"`` (SIGINT/SIGTERM,
        :mod:`vlab.interrupt`).
    abort_reason : str or None
        Why and when an interlock stopped the run.
    steps : int
        Loop steps completed.
    wall_s : float
        Wall time of the loop alone, s.
    compiled_steps : int
        How many of the steps ran as compiled blocks (the rest one by one in Python).
    """

    status: str
    abort_reason: Optional[str]
    steps: int
    wall_s: float
    compiled_steps: int = 0


class HybridTest:
    """A real-time hybrid test: a partition, a loading system and a record.

    Parameters
    ----------
    partition : Partition
    loading : LoadingSystem
    dt : float
        Control step, s.
    n_steps : int
        Steps to run.
    record : Record
        Preallocated histories, one row per step (row ``n`` = end of step ``n``).
    faults : vlab.faults.FaultSchedule, optional
        Lab faults to inject (installed on the physical half when they hit).
    watchdogs : vlab.watchdogs.Watchdogs, optional
        Checked every :data:`vlab.watchdogs.CHECK_EVERY` steps.
    """

    def __init__(self, partition: Partition, loading: LoadingSystem, dt: float,
                 n_steps: int, record: Record, faults=None, watchdogs=None):
        self.partition = partition
        self.loading = loading
        self.dt = dt
        self.n_steps = n_steps
        self.record = record
        self.faults = faults
        self.watchdogs = watchdogs
        self.targets = np.zeros(len(partition.channels))
        #: joint positions of the physical half after every step, for 3D replay (recording)
        self.qpos = np.zeros((n_steps, loading.specimen.model.nq))
        #: rows of ``record`` (and ``qpos``) written so far; read by a live stream's thread
        self.steps_done = 0
        self._compiled = None       # built on the first run_steps: False when unavailable
        #: steps run as compiled blocks so far
        self.compiled_steps = 0

    def run(self, progress: Optional[Callable[[float], None]] = None) -> RunOutcome:
        """Run every step; stop at the first interlock, watchdog or stop signal.

        A stop request (:data:`vlab.interrupt.STOP`, set by SIGINT/SIGTERM inside
        :func:`vlab.interrupt.stop_on_signals`) ends the run at the next step
        boundary with status ``"interrupted"``, every finished step kept.

        Parameters
        ----------
        progress : callable, optional
            Called with the completed fraction about every half second of wall time.
        """
        self.prepare()
        wall0 = time.perf_counter()
        n_done, reason = self.run_steps(0, self.n_steps, progress)
        wall = time.perf_counter() - wall0
        self.record.truncate(n_done)
        self.qpos = self.qpos[:n_done]
        if progress is not None:
            progress(n_done / self.n_steps)
        compiled = self.compiled_steps
        if reason is not None:
            return RunOutcome("aborted", reason, n_done, wall, compiled)
        if STOP.requested and n_done < self.n_steps:
            return RunOutcome("interrupted", f"interrupted by {STOP.signal_name} at "
                              f"t={n_done * self.dt:.3f} s", n_done, wall, compiled)
        return RunOutcome("completed", None, n_done, wall, compiled)

    def run_steps(self, start: int, stop: int,
                  progress: Optional[Callable[[float], None]] = None) -> tuple[int, Optional[str]]:
        """Run steps ``start`` … ``stop − 1`` (one interval of a longer test); stop at an interlock.

        Parameters
        ----------
        start, stop : int
            First step and one past the last (``stop ≤ n_steps``).
        progress : callable, optional
            Called with the completed fraction about every half second of wall time.

        Returns
        -------
        (n_done, reason) : tuple
            Steps completed since the test began, and why it stopped (None: it did not).
        """
        self.prepare()
        if self._compiled:
            faults = self.faults
            end = min(stop, faults.next_step) if faults is not None and faults.next_step >= 0 else stop
            n_done, reason, go_on = self._run_compiled(start, end, progress)
            if not go_on or n_done == stop:
                return n_done, reason
            start = n_done
        return self._run_plain(start, stop, progress)

    def prepare(self) -> None:
        """Build (and compile, or load from numba's cache) the compiled steps, once.

        Done before the loop's clock starts; a loading system without them, a
        configuration they do not cover, ``COMPILED_STEPS`` off or the kernels
        not compiled leave the plain steps.
        """
        if self._compiled is not None:
            return
        build = getattr(self.loading, "compiled_steps", None) if COMPILED_STEPS and jit.ENABLED else None
        run = build(self.partition, self.record.data, self.qpos, self.watchdogs) if build else None
        if run is not None:
            run(0, 0)           # no step: compiles or loads the block
        self._compiled = run or False

    def _run_compiled(self, start: int, stop: int, progress) -> tuple[int, Optional[str], bool]:
        """Compiled blocks for steps ``start … stop − 1``; (n_done, reason, whether to go on)."""
        run, watch, dt = self._compiled, self.watchdogs, self.dt
        n = start
        next_report = time.perf_counter()      # report at once, then every 0.5 s of wall time
        while n < stop:
            end = min(stop, (n // BLOCK + 1) * BLOCK)
            # a signal that raises (vlab.interrupt.raise_on_signals: sweeps, Monte Carlo) waits
            # for the block's end: raised inside a compensator called from it, numba's object
            # mode would turn it into an ordinary error
            with deferred_signals():
                n_done, status = run(n, end)
                self.compiled_steps += n_done - n
                self.steps_done = n_done
            t = n_done * dt
            if status == STEP_LIMIT:
                return n_done, self.loading.check(t) or f"interlock at t={t:.3f} s", False
            if status == STEP_NONFINITE:
                return n_done, f"non-finite value in the loop at t={t:.3f} s", False
            if status == STEP_DIVERGED:
                return n_done, self.loading.specimen.divergence_message(), False
            if status == STEP_WATCHDOG:
                return n_done, watch.reason(watch.fired[0], t), False
            if status == STEP_CONTROLLER:       # a compensator called from the block raised
                return n_done, take_failure(t), False
            n = n_done
            if STOP.requested:
                return n, None, False
            if progress is not None:
                now = time.perf_counter()
                if now >= next_report:
                    progress(n / self.n_steps)
                    next_report = now + 0.5
        return n, None, True

    def _run_plain(self, start: int, stop: int,
                   progress: Optional[Callable[[float], None]] = None) -> tuple[int, Optional[str]]:
        """The steps one by one in Python (see :meth:`run_steps`)."""
        partition, loading, specimen = self.partition, self.loading, self.loading.specimen
        targets, rows, dt, qpos = self.targets, self.record.data, self.dt, self.qpos
        qpos_now = specimen.data.qpos
        reason = None
        stop_flag = STOP
        faults, watch = self.faults, self.watchdogs
        next_fault = faults.next_step if faults is not None else -1
        watch_mask = CHECK_EVERY - 1 if watch is not None else -1
        n_done = start
        next_report = time.perf_counter()      # report at once, then every 0.5 s of wall time
        for n in range(start, stop):
            if n == next_fault:
                next_fault = faults.fire(n)
            t = (n + 1) * dt
            partition.propose(n, targets)
            try:
                loading.drive(n, t, targets)
                specimen.advance()
            except (DivergenceError, ControllerError) as exc:
                reason = str(exc)
                break
            interface = loading.measure(n)
            partition.commit(n, interface)
            row = rows[n]
            partition.record(n, row)
            loading.record(n, row)
            qpos[n] = qpos_now
            n_done = n + 1
            self.steps_done = n_done
            reason = loading.check(t)
            if reason is None and not math.isfinite(targets[0] + targets[-1] + interface[0] + interface[-1]):
                reason = f"non-finite value in the loop at t={t:.3f} s"
            if reason is None and (n & watch_mask) == watch_mask:
                reason = watch.check(t)
            if reason is not None:
                break
            if stop_flag.requested:
                break
            if progress is not None and (n & 255) == 0:
                now = time.perf_counter()
                if now >= next_report:
                    progress(n_done / self.n_steps)
                    next_report = now + 0.5
        return n_done, reason
