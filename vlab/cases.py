"""Run many independent cases, locally or on a Dask distributed cluster.

:func:`run_cases` is the one engine under ``vlab sweep`` and the Monte Carlo
of ``vlab stability``: it calls a pure function once per case,

* in this process (``workers=1``),
* in local processes (:class:`concurrent.futures.ProcessPoolExecutor`), or
* on a running Dask distributed cluster (``scheduler="tcp://HOST:PORT"``,
  started with ``dask scheduler`` and ``dask worker``; see
  :mod:`vlab.cluster`),

and hands every finished case to a callback in the calling process at once
(in completion order), so the caller can write it before the next one
arrives. The function must be *pure*: its result depends on its case only
(a seed is part of the case, never drawn from the execution order) and it
has no side effect, so a case may run twice — Dask runs a lost worker's
cases again elsewhere — with the same result.

A case whose function raises is an outcome with its error (``"Type:
message"``), not a crashed run; so is a case that killed the workers it ran
on (Dask's ``KilledWorker``), whose local worker process died twice (it is
run again once, alone, after the first death), or that could
not run because the scheduler was lost (after the client's reconnection
time-out, 20 s by default). Ctrl-C
(:class:`KeyboardInterrupt`) cancels the cases not yet finished, stops the
local worker processes, and propagates: every case handed to the callback
before it is kept by the caller.
"""

from __future__ import annotations

import math
import os
import signal
import time
import uuid
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

__all__ = ["CaseOutcome", "Progress", "run_cases", "format_progress", "terminal_progress"]

#: how often the progress callback is refreshed while no case finishes, s
REFRESH_S = 1.0


@dataclass(frozen=True)
class CaseOutcome:
    """One finished case.

    Attributes
    ----------
    index : int
        Its position in the list of cases.
    value : object
        What the function returned (None when it failed).
    error : str or None
        ``"Type: message"`` when the case failed, else None.
    wall_s : float
        Seconds from submission to the result reaching this process.
    """

    index: int
    value: Any
    error: Optional[str]
    wall_s: float

    @property
    def ok(self) -> bool:
        """True when the case returned a value."""
        return self.error is None


@dataclass(frozen=True)
class Progress:
    """Where a run of cases stands.

    Attributes
    ----------
    total : int
        Cases in this run.
    done : int
        Finished cases (failed ones included).
    running : int
        Cases executing now.
    failed : int
        Finished cases that failed.
    elapsed_s : float
        Seconds since the run started.
    """

    total: int
    done: int
    running: int
    failed: int
    elapsed_s: float

    @property
    def eta_s(self) -> Optional[float]:
        """Estimated seconds left at the rate so far (None before the first case finishes)."""
        if self.done == 0:
            return None
        return self.elapsed_s / self.done * (self.total - self.done)


def _duration(s: Optional[float]) -> str:
    if s is None or not math.isfinite(s):
        return "?"
    s = int(round(s))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


def format_progress(p: Progress) -> str:
    """One line: cases done / running / failed, elapsed time and the time left.

    Parameters
    ----------
    p : Progress

    Returns
    -------
    str
        E.g. ``"12/36 done, 2 running, 1 failed  1 min 05 s  ETA 3 min 10 s"``.
    """
    left = "done" if p.done == p.total else f"ETA {_duration(p.eta_s)}"
    return (f"{p.done}/{p.total} done, {p.running} running, {p.failed} failed  "
            f"{_duration(p.elapsed_s)}  {left}")


def terminal_progress(stream=None) -> Callable[[Progress], None]:
    """A progress callback: one line kept up to date on a terminal, plain lines in a log.

    Parameters
    ----------
    stream : file, optional
        Default ``sys.stderr``. When it is not a terminal (a CI log, a pipe)
        a plain line is written every 10 % of the cases or 30 s
        (:class:`vlab.progress.LogCadence`) and when every case is done.

    Returns
    -------
    callable
        ``show(progress)``; it ends the line when every case is done.
    """
    import sys

    from vlab.progress import LogCadence, is_terminal
    out = sys.stderr if stream is None else stream
    tty = is_terminal(out)
    cadence = LogCadence()

    def show(p: Progress) -> None:
        if tty:
            out.write("\r  " + format_progress(p).ljust(60))
            if p.done == p.total:
                out.write("\n")
        elif cadence.due(p.done / p.total if p.total else 1.0):
            out.write("  " + format_progress(p) + "\n")
        else:
            return
        out.flush()
    return show


def _error_text(exc: BaseException) -> str:
    msg = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__


def _call(fn: Callable[[Any], Any], case: Any) -> tuple[Any, Optional[str]]:
    """Run one case where it is scheduled; an exception becomes its error text."""
    try:
        return fn(case), None
    except Exception as exc:  # noqa: BLE001 - a failing case is a result, not a crash
        return None, _error_text(exc)


def _ignore_sigint(parent_pid: Optional[int] = None) -> None:
    """Local worker processes leave Ctrl-C to the calling process, which stops them.

    They also die with the calling process, even one killed outright
    (:func:`vlab.children.die_with_parent`).
    """
    from vlab.children import die_with_parent
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent_pid, signal.SIGKILL)


def run_cases(fn: Callable[[Any], Any], cases: Sequence[Any], *,
              scheduler: Optional[str] = None, workers: Optional[int] = None,
              on_done: Optional[Callable[[CaseOutcome], None]] = None,
              progress: Optional[Callable[[Progress], None]] = None,
              label: str = "vlab-case") -> list[CaseOutcome]:
    """Run ``fn(case)`` for every case, locally or on a Dask cluster.

    Parameters
    ----------
    fn : callable
        A module-level (importable, picklable) pure function of one case.
    cases : sequence
        The cases (picklable).
    scheduler : str, optional
        Address of a running Dask scheduler, ``tcp://HOST:PORT``; without
        it the cases run locally.
    workers : int, optional
        Local processes (default: every local core; 1 runs the cases in
        this process, in order). Ignored with ``scheduler``.
    on_done : callable, optional
        Called in this process with each :class:`CaseOutcome` as soon as it
        arrives (completion order).
    progress : callable, optional
        Called with a :class:`Progress` after every case and about every
        second in between.
    label : str
        Prefix of the Dask task keys (shown on the Dask dashboard).

    Returns
    -------
    list of CaseOutcome
        One per case, in the order of ``cases``.

    Raises
    ------
    InputError
        For ``workers < 1``, a malformed scheduler address, a scheduler that
        does not answer, or ``scheduler`` without the ``cluster`` extra.
    KeyboardInterrupt
        On Ctrl-C, after cancelling the unfinished cases.
    """
    from vlab.errors import InputError
    cases = list(cases)
    n = len(cases)
    outcomes: list[Optional[CaseOutcome]] = [None] * n
    state = {"failed": 0, "done": 0}
    t0 = time.perf_counter()

    def finish(i: int, value: Any, error: Optional[str], running: int) -> None:
        out = CaseOutcome(i, value, error, time.perf_counter() - t0)
        outcomes[i] = out
        state["done"] += 1
        state["failed"] += error is not None
        if on_done is not None:
            on_done(out)
        tell(running)

    def tell(running: int) -> None:
        if progress is not None:
            progress(Progress(n, state["done"], running, state["failed"],
                              time.perf_counter() - t0))

    if scheduler is not None:
        from vlab.cluster import check_address, connect
        if n == 0:
            check_address(scheduler)
            return []
        client = connect(scheduler)
        try:
            _run_on_dask(client, fn, cases, finish, tell, label)
        finally:
            client.close()
        return [o for o in outcomes if o is not None]
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 1:
        raise InputError(f"workers {workers!r}: expected at least 1")
    workers = max(1, min(workers, n))
    tell(0)
    if workers == 1:
        for i, case in enumerate(cases):
            tell(1)
            value, error = _call(fn, case)
            finish(i, value, error, 0)
        return [o for o in outcomes if o is not None]
    _run_in_processes(fn, cases, workers, finish, tell)
    return [o for o in outcomes if o is not None]


def _run_in_processes(fn, cases, workers: int, finish, tell) -> None:
    """Run the cases in local processes; a case whose process died runs once more, alone.

    When a worker process dies (killed, out of memory, a crash in compiled
    code) the pool breaks and every case it held fails with
    ``BrokenProcessPool``. The cases not started yet run again in a new
    pool; each case that was running runs again alone in a pool of one
    process, so a second death is that case's own: it is then an outcome
    with the error, not a crashed run.
    """
    todo = list(range(len(cases)))
    suspects: list[int] = []
    while todo:
        running, todo = _pool_round(fn, cases, todo, workers, finish, tell)
        suspects += running
    for i in suspects:
        running, rest = _pool_round(fn, cases, [i], 1, finish, tell, alone=True)
        assert not running and not rest


def _pool_round(fn, cases, indices, workers: int, finish, tell, alone: bool = False):
    """One pool over ``indices``: (cases running when it broke, cases not started then)."""
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool
    pool = ProcessPoolExecutor(max_workers=min(workers, len(indices)),
                               initializer=_ignore_sigint, initargs=(os.getpid(),))
    pending: dict = {}
    started: set = set()
    broken: list[tuple[int, bool]] = []
    procs: list = []
    try:
        pending = {pool.submit(_call, fn, cases[i]): i for i in indices}
        procs = list(getattr(pool, "_processes", {}).values())
        while pending:
            started.update(f for f in pending if f.running())
            done, _ = wait(pending, timeout=REFRESH_S, return_when=FIRST_COMPLETED)
            for fut in done:
                i = pending.pop(fut)
                try:
                    value, error = fut.result()
                except BrokenProcessPool:
                    if not alone:
                        broken.append((i, fut in started))
                        continue
                    pool.shutdown(wait=True)    # its manager thread reaps the dead process
                    value, error = None, _died_text(procs)
                except Exception as exc:  # noqa: BLE001 - the case could not be run
                    value, error = None, _error_text(exc)
                finish(i, value, error, _running_local(pending, workers))
            if not done:
                tell(_running_local(pending, workers))
    except BaseException:
        for fut in pending:
            fut.cancel()
        _stop_processes(pool)
        raise
    pool.shutdown(wait=True)
    running = [i for i, was in broken if was]
    waiting = [i for i, was in broken if not was]
    if broken and not running:          # it broke before any case was seen running
        running, waiting = waiting, []
    return running, waiting


def _died_text(procs) -> str:
    # Read after the pool's shutdown: its manager thread and this one both wait on the
    # dead process, and the one that loses that race reads no exit status until the
    # winner has stored it.
    codes = [p.exitcode for p in procs if getattr(p, "exitcode", None) not in (None, 0)]
    how = ""
    if codes and codes[0] < 0:
        try:
            how = f" (killed by {signal.Signals(-codes[0]).name})"
        except ValueError:
            how = f" (killed by signal {-codes[0]})"
    elif codes:
        how = f" (exit status {codes[0]})"
    return ("WorkerDied: the process running this case died" + how
            + ", and again when the case was run alone")


def _running_local(pending, workers: int) -> int:
    return min(workers, sum(1 for f in pending if f.running()))


def _stop_processes(pool) -> None:
    """Stop a process pool now, its running cases included (on Ctrl-C)."""
    terminate = getattr(pool, "terminate_workers", None)      # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    procs = list(getattr(pool, "_processes", {}).values())    # no public way before 3.14
    for p in procs:
        if p.is_alive():
            p.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


def _run_on_dask(client, fn, cases, finish, tell, label: str) -> None:
    import queue
    token = uuid.uuid4().hex[:8]
    pending: dict = {}
    arrived: queue.Queue = queue.Queue()
    try:
        # explicit keys: a case is one task, however its arguments tokenise; no retries of
        # an exception (a case that raises fails as itself); a lost worker's tasks are
        # rescheduled by Dask (up to distributed.scheduler.allowed-failures times)
        pending = {client.submit(_call, fn, case, key=f"{label}-{i}-{token}", retries=0): i
                   for i, case in enumerate(cases)}
        for fut in pending:
            fut.add_done_callback(arrived.put)     # called in the client's thread
        tell(0)
        while pending:
            done = []
            try:
                done.append(arrived.get(timeout=REFRESH_S))
                while True:
                    done.append(arrived.get_nowait())
            except queue.Empty:
                pass
            # "lost" is not an end: the result was on a worker that died, Dask computes it
            # again (its callback has fired, so the end is found by looking)
            done = set(f for f in done if f in pending) | set(
                f for f in pending if f.status in _FINAL)
            done = [f for f in done if f.status in _FINAL]
            running = _running_dask(client, pending)
            for fut in done:
                status = fut.status
                if status not in _FINAL:
                    # lost since it was seen done: a progress callback of this loop may
                    # have stopped the worker that held its result; Dask computes it again
                    continue
                i = pending.pop(fut)
                if status == "finished":
                    value, error = fut.result()
                else:               # "error" (KilledWorker …) or "cancelled" (scheduler gone)
                    exc = fut.exception() if status == "error" else None
                    lost = getattr(client, "status", "running") != "running"
                    value, error = None, (
                        _error_text(exc) if exc is not None
                        else "not run: the connection to the Dask scheduler was lost" if lost
                        else "not run: the cluster cancelled the case")
                finish(i, value, error, max(0, min(running, len(pending))))
            if not done:
                tell(running)
    except BaseException:
        if pending:
            try:
                client.cancel(list(pending))
            except Exception:  # noqa: BLE001 - the scheduler may be gone already
                pass
        raise


_FINAL = ("finished", "error", "cancelled")


def _running_dask(client, pending) -> int:
    """Cases executing now: per worker, the cases it processes, at most its threads."""
    try:
        processing = client.processing()
        nthreads = client.nthreads()
    except Exception:  # noqa: BLE001 - progress is best effort; the results are not
        return 0
    keys = {f.key for f in pending}
    return sum(min(sum(1 for k in ks if k in keys), nthreads.get(w, 1))
               for w, ks in processing.items())
