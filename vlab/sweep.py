"""Parametric studies: one rehearsal per point of a grid of preset parameters, in parallel.

:func:`run_sweep` expands a grid ``{dotted key: [values]}`` into its cartesian
product (the first key varies slowest), validates every case like ``--set``
before anything runs, and runs each case as one
:func:`vlab.rehearsal.rehearse` call through :func:`vlab.cases.run_cases`:
in local processes on all cores, or on the workers of a Dask distributed
cluster (``scheduler="tcp://HOST:PORT"``), with the same rows either way. The
ground motion is loaded, scaled and cut once, in the calling process, and
handed to every case.

Every finished case is appended to ``results.csv`` at once (one write, then
fsync: never a half row); a case that fails is a row with status ``error``
and its error, not a crashed sweep; Ctrl-C or SIGTERM keeps every finished
case, and ``resume=True`` (``--resume``) runs only the cases not yet in
``results.csv``, identified by their grid values (rows with status
``error`` are kept unless ``retry_failed=True``, ``--retry-failed``). Each
case's seed is derived from the sweep's seed and its grid values
(:func:`case_seed`) and written in its row.

Each case becomes one row of scalars: the grid values, the run's status, its
accuracy, peaks, tracking and limits flattened (``accuracy.OUT.rms_error_pct``,
``peaks.hybrid.OUT``, ``tracking.CH.delay_ms``, ``limits.CH.stroke`` …), the
real-time factor, and the lab's own metrics. A lab module may provide

``sweep_metrics(p, result) -> dict``
    scalar metrics of one case (``p`` its :class:`~vlab.params.ParamSet`,
    ``result`` the :class:`~vlab.rehearsal.Result`);
``sweep_plot(rows, path)``
    the study's figure (PNG);
``sweep_defaults(p) -> dict`` (optional)
    defaults of the study itself, e.g. ``{"pga_g": 0.2}`` when the preset's
    default level would exceed the loading system in part of a typical grid.

and ``SWEEP_SUMMARY`` (optional), the columns :func:`format_sweep` prints.
Without them a generic figure is drawn (:func:`generic_plot`). ``out_dir``
receives ``results.csv`` (one row per case), ``sweep.png`` and
``sweep.json`` (what was run).
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

from vlab import strict_json
from vlab.errors import InputError

__all__ = ["parse_grid", "expand_grid", "flatten_report", "run_sweep", "generic_plot", "case_seed",
           "write_results", "format_sweep", "ResultsFile", "TIMING_COLUMNS"]


def parse_grid(items: Sequence[str]) -> dict[str, list[str]]:
    """Turn ``--grid KEY=V1,V2,…`` arguments into a grid.

    Parameters
    ----------
    items : sequence of str
        Each ``KEY=V1,V2,…`` (values as text; validated by :func:`run_sweep`).

    Returns
    -------
    dict
        ``{KEY: [V1, V2, …]}`` in the order given.

    Raises
    ------
    InputError
        For an item without ``=``, without values, or a key given twice.
    """
    grid: dict[str, list[str]] = {}
    for item in items:
        key, sep, values = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise InputError(f"--grid {item!r}: expected KEY=V1,V2,…, e.g. "
                             "--grid support.damping_ratio=0.01,0.03,0.05")
        vals = [v.strip() for v in values.split(",") if v.strip()]
        if not vals:
            raise InputError(f"--grid {item!r}: no values after '='")
        if key in grid:
            raise InputError(f"--grid: key {key!r} given twice")
        grid[key] = vals
    return grid


def expand_grid(grid: Mapping[str, Sequence[Any]]) -> list[dict]:
    """The cartesian product of a grid, first key slowest.

    Parameters
    ----------
    grid : mapping
        ``{key: [values]}``.

    Returns
    -------
    list of dict
        One ``{key: value}`` per case.
    """
    keys = list(grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(list(grid[k]) for k in keys))]


def flatten_report(report: Mapping) -> dict:
    """The scalar figures of a rehearsal report, with dotted names.

    Parameters
    ----------
    report : mapping
        ``Result.report``.

    Returns
    -------
    dict
        ``status``, ``abort_reason``, ``accuracy.OUT.rms_error_pct`` /
        ``.peak_error_pct``, ``peaks.NAME``, ``tracking.CH.delay_ms`` /
        ``.rms_error_pct`` / ``.peak_error_pct``, ``limits.CH.stroke`` /
        ``.velocity`` / ``.force`` (the peaks; capacities are in sweep.json),
        ``benchmark.J…`` / ``criteria.J…`` where the lab reports them,
        ``real_time_factor``, ``wall_s``.
    """
    row: dict = {"status": report.get("status"), "abort_reason": report.get("abort_reason") or ""}
    for out, v in report.get("accuracy", {}).items():
        for k, x in v.items():
            row[f"accuracy.{out}.{k}"] = x
    for name, x in report.get("peaks", {}).items():
        row[f"peaks.{name}"] = x
    for ch, v in report.get("tracking", {}).items():
        for k, x in v.items():
            row[f"tracking.{ch}.{k}"] = x
    for ch, v in report.get("limits", {}).items():
        for k, x in v.items():
            row[f"limits.{ch}.{k}"] = x[0] if isinstance(x, (list, tuple)) else x
    for key in ("benchmark", "criteria"):  # lab evaluation criteria (vRTHS J1–J9, Lehigh J1–J8)
        for k, x in (report.get(key) or {}).items():
            if isinstance(x, (int, float)):
                row[f"{key}.{k}"] = x
    t = report.get("timing", {})
    row["real_time_factor"] = t.get("real_time_factor")
    row["wall_s"] = t.get("wall_s")
    return row


#: columns that measure the run, not the case: they differ from run to run of the same case
TIMING_COLUMNS = ("real_time_factor", "wall_s", "case_wall_s")


#: how ``results.csv``'s seed column is derived (stated in sweep.json; resume checks it)
SEEDING = "per-case: SeedSequence(seed, sha256 of the sorted grid values)"


def case_seed(seed: Optional[int], case: Mapping[str, Any]) -> int:
    """The seed of one case of a sweep: derived from the sweep's seed and the case's values.

    ``numpy.random.SeedSequence`` over the sweep's seed and a stable hash
    (SHA-256) of the case's sorted ``(key, value)`` items, the values written
    as ``results.csv`` writes them. It depends on nothing else — not on the
    order the cases run in nor on where they run (this process, local
    processes, a Dask worker) — so a case gives the same row on every path
    and when resumed.

    Parameters
    ----------
    seed : int or None
        The sweep's ``--seed`` (None: :data:`vlab.rehearsal.DEFAULT_SEED`).
    case : mapping
        ``{dotted key: value}`` of the case's grid values.

    Returns
    -------
    int
        A seed in [0, 2**63).
    """
    import hashlib

    import numpy as np

    from vlab import bounds
    from vlab.rehearsal import DEFAULT_SEED
    base = bounds.check_seed(DEFAULT_SEED if seed is None else seed)
    text = json.dumps(sorted((str(k), _fmt(v)) for k, v in case.items()))
    digest = hashlib.sha256(text.encode()).digest()
    words = [int.from_bytes(digest[i:i + 4], "little") for i in range(0, 16, 4)]
    state = np.random.SeedSequence([base & 0xFFFFFFFF, base >> 32, *words]).generate_state(
        2, np.uint32)
    return int((int(state[0]) | int(state[1]) << 32) >> 1)


def _run_case(lab, case: dict, overrides: dict, motion, compensator, ideal: bool,
              seed, seed_given: bool = True) -> dict:
    """One case, in a worker process: rehearse, then the row of scalars.

    Pure: the row depends on the arguments only (``seed`` is the case's own,
    :func:`case_seed`), so a case may run twice — a lost cluster worker's
    case is run again elsewhere — with the same row. Without a sweep seed
    (``seed_given`` False) uncertain parameters stay nominal, as for
    ``vlab rehearse`` without ``--seed``.
    """
    from vlab.rehearsal import UNCERTAINTY_MODE, rehearse
    t0 = time.perf_counter()
    row: dict = dict(case)
    values = {**overrides, **case}
    try:
        from vlab.labs import get_preset
        keys = {q.key for q in get_preset(lab).params}
        if not seed_given and UNCERTAINTY_MODE in keys \
                and str(values.get(UNCERTAINTY_MODE, "auto")) == "auto":
            values[UNCERTAINTY_MODE] = "nominal"     # drawn only from a seed one gives
        result = rehearse(lab, motion=motion, overrides=values,
                          compensator=compensator, ideal=ideal, seed=seed)
    except InputError as exc:        # validated beforehand; a run-time input problem
        row.update({"status": "error", "abort_reason": str(exc), "seed": seed})
        return row
    flat = flatten_report(result.report)
    row.update({"status": flat.pop("status"), "abort_reason": flat.pop("abort_reason"),
                "seed": seed})
    row.update(flat)
    row.update(result.preset.kind.sweep_metrics(result.params, result))
    row["case_wall_s"] = time.perf_counter() - t0
    return row


def _case_row(args: tuple) -> dict:
    """The function :func:`vlab.cases.run_cases` runs: one case's arguments → its row."""
    return _run_case(*args)


def run_sweep(lab: str, grid: Mapping[str, Sequence[Any]], workers: Optional[int] = None,
              out_dir=None, motion: Any = None, pga_g: Optional[float] = None,
              duration: Optional[float] = None, overrides: Optional[Mapping[str, Any]] = None,
              compensator: Any = None, seed: Optional[int] = None,
              progress: Optional[Callable[[Any], None]] = None, ideal: bool = False,
              scheduler: Optional[str] = None, resume: bool = False,
              retry_failed: bool = False) -> list[dict]:
    """Run a parametric study of a preset over a grid of its parameters.

    Every case runs with its own seed, derived from ``seed`` and the case's
    grid values (:func:`case_seed`) and stated in its row (``seed``); a row
    never depends on the order the cases run in or on where they run, so a
    sweep gives the same rows in this process, in local processes and on a
    cluster. A case whose local worker process died is run again once, alone;
    if it dies again it is a row with status ``error`` and the reason.

    Parameters
    ----------
    lab : str, path-like or Preset
        Preset id or lab file (read once, here; the cases run that lab).
    grid : mapping
        ``{dotted key: [values]}`` (text or Python values, validated like
        ``--set``); every combination is one case.
    workers : int, optional
        Parallel local processes (default: every local core; 1 runs in this
        process). Ignored with ``scheduler``.
    out_dir : str or Path, optional
        Write ``results.csv`` (each finished case appended at once),
        ``sweep.png`` and ``sweep.json`` there.
    motion : str or Motion, optional
        Motion spec or Motion (default: the preset's, at its default PGA
        unless ``pga_g`` or the lab's ``sweep_defaults`` say otherwise).
    pga_g : float, optional
        Scale the record to this PGA, g.
    duration : float, optional
        Simulate only the first ``duration`` seconds.
    overrides : mapping, optional
        ``--set`` values common to every case (a key may not also be in the
        grid).
    compensator : str or dict, optional
        Compensator name (as ``--compensator``), or ``{channel: name}``, for
        every case.
    seed : int, optional
        Seed the cases' seeds are derived from (:func:`case_seed`; default
        :data:`vlab.rehearsal.DEFAULT_SEED`, and uncertain parameters stay
        nominal as for ``vlab rehearse`` without ``--seed``), and the seed of
        a synthetic motion.
    progress : callable, optional
        Called with a :class:`vlab.cases.Progress` (cases done / running /
        failed, elapsed time, ETA) after every case and about every second.
    ideal : bool, optional
        Ideal loading system in every case.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running Dask scheduler: run the cases on its
        workers (:func:`vlab.cases.run_cases`).
    resume : bool, optional
        Keep the cases already in ``out_dir/results.csv`` (identified by
        their grid values; rows with status ``error`` included) and run only
        the missing ones. The sweep's other settings must be those of
        ``out_dir/sweep.json``.
    retry_failed : bool, optional
        With ``resume``: run the cases whose row has status ``error`` again.

    Returns
    -------
    list of dict
        One row per case, in grid order: the grid values, then the
        flattened report (:func:`flatten_report`), then the lab's metrics.
        A case that failed has status ``error`` and its error in
        ``abort_reason``. Rows kept by ``resume`` hold the values read back
        from ``results.csv`` (9 significant digits).

    Raises
    ------
    InputError
        For an unknown preset, grid key or compensator, a bad value, an
        empty grid, a key both in the grid and in ``overrides``, a bad
        motion, a bad scheduler address, or ``resume`` of a different sweep
        — before any case runs.
    KeyboardInterrupt
        On Ctrl-C (or :class:`vlab.interrupt.Interrupted` for SIGINT/SIGTERM
        inside :func:`vlab.interrupt.raise_on_signals`), after
        ``results.csv`` holds every case finished so far and ``sweep.json``
        says ``"status": "interrupted"``.
    """
    from vlab.cases import run_cases
    from vlab.labs import LabKind, get_preset
    from vlab.params import ParamSet
    from vlab.rehearsal import make_compensators, prepare_motion
    preset = get_preset(lab)
    lab_name = str(lab) if not hasattr(lab, "id") else lab.id
    overrides = dict(overrides or {})
    if not grid:
        raise InputError("sweep: the grid is empty; give at least one --grid KEY=V1,V2,…")
    both = sorted(set(grid) & set(overrides))
    if both:
        raise InputError(f"sweep: {', '.join(both)} given both in the grid and in --set")
    cases = expand_grid(grid)
    parsed = []
    for case in cases:
        p = ParamSet(preset.params, {**overrides, **case})
        parsed.append({k: p[k] for k in case})
    if compensator is not None and not isinstance(compensator, (str, dict)):
        raise InputError("sweep: compensator must be a name (see 'vlab describe') or "
                         "{channel: name}")
    make_compensators(preset, compensator)             # checks the names
    if scheduler is not None:
        from vlab.cluster import check_address
        check_address(scheduler)
    if workers is not None and int(workers) < 1:
        raise InputError(f"sweep: workers {workers!r}: expected at least 1")
    if resume and out_dir is None:
        raise InputError("sweep: --resume needs the --out folder of the sweep to resume")
    if retry_failed and not resume:
        raise InputError("sweep: --retry-failed goes with --resume (it reruns the failed rows "
                         "of a sweep's results.csv)")
    kind = preset.kind
    if motion is None and pga_g is None:
        pga_g = kind.sweep_defaults(ParamSet(preset.params, overrides)).get("pga_g")
    mot = prepare_motion(preset, motion, pga_g, None, duration, seed)
    keys = list(grid)
    request = {"lab": lab_name, "grid_keys": keys,
               "motion": motion if motion is None or isinstance(motion, str)
               else getattr(motion, "name", str(motion)),
               "pga_g": pga_g, "duration_s": duration,
               "overrides": {k: str(v) for k, v in overrides.items()},
               "compensator": compensator, "ideal": bool(ideal), "seed": seed,
               "seeding": SEEDING}
    path = Path(out_dir) if out_dir is not None else None
    table = None
    if path is not None:
        path.mkdir(parents=True, exist_ok=True)
        if resume:
            _check_resume(path, request)
        table = ResultsFile(path / "results.csv", keys, resume=resume)
    kept = {} if table is None else table.finished(retry_failed=retry_failed)
    todo = [i for i, c in enumerate(parsed) if _case_key(c, keys) not in kept]
    n = len(parsed)
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    workers = max(1, min(workers, len(todo) or 1))
    meta = {"lab": lab_name, "status": "running",
            "grid": {k: list(dict.fromkeys(c[k] for c in parsed)) for k in grid},
            "cases": n, "resumed": n - len(todo), "ran": 0,
            "scheduler": scheduler, "workers": None if scheduler else workers,
            "motion": {"name": mot.name, "scaled_to_pga_g": pga_g if pga_g is not None
                       else (preset.default_pga_g if motion is None else None),
                       "pga_g": float(mot.pga_g), "dt_s": float(mot.dt),
                       "duration_s": float(mot.duration)},
            "overrides": request["overrides"], "compensator": compensator,
            "ideal": bool(ideal), "seed": seed, "seeding": SEEDING,
            "retried_failed": bool(retry_failed), "request": request}
    if path is not None:
        _write_json(path / "sweep.json", meta)
    seeds = [case_seed(seed, c) for c in parsed]
    args = [(preset, parsed[i], overrides, mot, compensator, ideal, seeds[i], seed is not None)
            for i in todo]
    new_rows: dict[int, dict] = {}

    def on_done(outcome) -> None:
        from vlab.interrupt import deferred_signals
        i = todo[outcome.index]
        row = outcome.value if outcome.ok else {
            **parsed[i], "status": "error", "abort_reason": outcome.error, "seed": seeds[i]}
        with deferred_signals():                    # a signal waits for the whole row
            new_rows[i] = row
            if table is not None:
                table.append(row)

    t0 = time.perf_counter()
    try:
        run_cases(_case_row, args, scheduler=scheduler, workers=workers, on_done=on_done,
                  progress=progress, label=f"vlab-sweep-{preset.id}")
    except KeyboardInterrupt:
        if path is not None:
            meta.update(status="interrupted", ran=len(new_rows),
                        wall_s=round(time.perf_counter() - t0, 3),
                        finished=len(new_rows) + n - len(todo))
            _write_json(path / "sweep.json", meta)
        raise
    wall = time.perf_counter() - t0
    out = [new_rows[i] if i in new_rows else kept[_case_key(c, keys)]
           for i, c in enumerate(parsed)]
    if path is not None:
        table.rewrite(out)                             # grid order, once all are in
        if kind.offers(LabKind.sweep_plot):
            kind.sweep_plot(out, path / "sweep.png")
        else:
            generic_plot(out, path / "sweep.png", keys, preset.outputs)
        meta.update(status="finished", ran=len(new_rows), wall_s=round(wall, 3),
                    completed=sum(1 for r in out if r.get("status") == "completed"),
                    failed=sum(1 for r in out if r.get("status") == "error"))
        _write_json(path / "sweep.json", meta)
    return out


def _write_json(path: Path, obj) -> None:
    _atomic_write(path, (strict_json.dumps(obj, indent=2, default=str) + "\n").encode())


def _atomic_write(path: Path, data: bytes) -> None:
    """Write a whole file so that a reader sees the old or the new one, never a part."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _check_resume(path: Path, request: Mapping) -> None:
    """Refuse to resume a folder whose sweep had other settings than this one."""
    meta_path, csv_path = path / "sweep.json", path / "results.csv"
    if not csv_path.exists():
        return                                          # nothing finished yet: run it all
    if not meta_path.exists():
        raise InputError(f"--resume: {meta_path} is missing, so {csv_path} cannot be "
                         "checked to come from the same sweep; use another --out")
    try:
        before = json.loads(meta_path.read_text()).get("request")
    except json.JSONDecodeError as exc:
        raise InputError(f"--resume: {meta_path} is not valid JSON ({exc})") from None
    if not isinstance(before, dict):
        raise InputError(f"--resume: {meta_path} does not record the sweep's settings "
                         "(written by an older vlab); use another --out")
    now = json.loads(strict_json.dumps(request, default=str))   # as sweep.json stores it
    for k, v in now.items():
        if before.get(k) != v:
            raise InputError(f"--resume: {k} is {v!r} now but {before.get(k)!r} in the sweep "
                             f"in {path}; resume with the same settings, or use another --out")


def _case_key(case: Mapping, keys: Sequence[str]) -> tuple:
    """A case's identity: its grid values as results.csv writes them."""
    return tuple(_fmt(case.get(k)) for k in keys)


def _parse_cell(text: str, exact: bool = False):
    if text == "":
        return None
    if exact and text.isdigit():
        return int(text)                # a seed: every digit of it
    try:
        x = float(text)
    except ValueError:
        return text
    return x if math.isfinite(x) else text


class ResultsFile:
    """``results.csv`` written one finished case at a time, never with a half row.

    A row is appended with one ``write`` of the whole encoded line, then
    flushed to disk (``fsync``), so a crash or Ctrl-C leaves only whole rows.
    When a row brings columns the header lacks, or replaces an earlier row of
    the same case (a case that failed, run again by ``--resume``), the whole
    file is rewritten atomically (temporary file, then rename).

    Parameters
    ----------
    path : str or Path
        The CSV file.
    grid_keys : sequence of str
        The grid's keys (the first columns, the identity of a case).
    resume : bool
        Keep the rows already in the file (a partial last line, which
        vlab never writes, is dropped); otherwise start it afresh.

    Raises
    ------
    InputError
        When resuming a file whose first columns are not ``grid_keys``.
    """

    def __init__(self, path, grid_keys: Sequence[str], resume: bool = False):
        self.path = Path(path)
        self.keys = list(grid_keys)
        self.columns: list[str] = list(grid_keys)
        self.rows: list[dict] = []
        if resume and self.path.exists():
            self._load()
        self.rewrite(self.rows)

    def _load(self) -> None:
        text = self.path.read_text()
        if text and not text.endswith("\n"):
            text = text[: text.rfind("\n") + 1]       # a half line: never written by vlab
        table = list(csv.reader(io.StringIO(text)))
        if not table:
            return
        head = table[0]
        if head[: len(self.keys)] != self.keys:
            raise InputError(f"--resume: {self.path} has the grid keys "
                             f"{', '.join(head[: len(self.keys)])}, not {', '.join(self.keys)}")
        self.columns = list(head)
        for cells in table[1:]:
            if len(cells) == len(head):
                self.rows.append({h: _parse_cell(c, exact=h == "seed")
                                  for h, c in zip(head, cells)})

    def finished(self, retry_failed: bool = False) -> dict[tuple, dict]:
        """The rows of cases that need not run again, by case key.

        Parameters
        ----------
        retry_failed : bool
            Leave out the rows with status ``error`` (their cases run again).

        Returns
        -------
        dict
            ``{case key: row}``.
        """
        return {_case_key(r, self.keys): r for r in self.rows
                if not (retry_failed and r.get("status") == "error")}

    def _line(self, row: Mapping) -> bytes:
        buf = io.StringIO()
        csv.writer(buf).writerow([_fmt(row.get(c)) for c in self.columns])
        return buf.getvalue().encode()

    def append(self, row: Mapping) -> None:
        """Add one finished case to the file, on disk before this returns.

        Parameters
        ----------
        row : mapping
        """
        key = _case_key(row, self.keys)
        same = [i for i, r in enumerate(self.rows) if _case_key(r, self.keys) == key]
        new_cols = [k for k in row if k not in self.columns]
        if same or new_cols:
            self.columns += new_cols
            self.rows = [r for i, r in enumerate(self.rows) if i not in same] + [dict(row)]
            self.rewrite(self.rows)
            return
        self.rows.append(dict(row))
        data = self._line(row)
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)

    def rewrite(self, rows: Sequence[Mapping]) -> None:
        """Replace the file atomically by ``rows`` (and the rows of other cases it holds).

        Parameters
        ----------
        rows : sequence of mapping
            Written first, in this order; rows already in the file for cases
            not among them (e.g. outside a narrowed grid) follow.
        """
        keys = {_case_key(r, self.keys) for r in rows}
        rest = [r for r in self.rows if _case_key(r, self.keys) not in keys]
        self.rows = [dict(r) for r in rows] + rest
        self.columns = _columns(self.rows, self.columns)
        data = b"".join([self._line(dict(zip(self.columns, self.columns)))]
                        + [self._line(r) for r in self.rows])
        _atomic_write(self.path, data)


def _columns(rows: Sequence[Mapping], first: Sequence[str]) -> list[str]:
    cols = list(first)
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return cols


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.9g}"
    return str(v)


def write_results(rows: Sequence[Mapping], path, grid_keys: Sequence[str]) -> None:
    """Write ``results.csv``: a header, then one row per case (grid keys first).

    Parameters
    ----------
    rows : sequence of mapping
        The rows of :func:`run_sweep`.
    path : str or Path
        The CSV file.
    grid_keys : sequence of str
        The grid's keys (the first columns).
    """
    cols = _columns(rows, grid_keys)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_fmt(r.get(c)) for c in cols])


def _num(v) -> Optional[float]:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def generic_plot(rows: Sequence[Mapping], path, grid_keys: Sequence[str],
                 outputs: Sequence[str] = ()) -> None:
    """The fallback figure: a peak against the first grid key, one line per other combination.

    The plotted metric is ``peaks.hybrid.OUT`` of the first named output
    (or the first numeric column when there is none).

    Parameters
    ----------
    rows : sequence of mapping
    path : str or Path
        PNG file.
    grid_keys : sequence of str
    outputs : sequence of str, optional
        The preset's named outputs.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    metric = f"peaks.hybrid.{outputs[0]}" if outputs else None
    if metric is None or not any(metric in r for r in rows):
        metric = next((c for c in _columns(rows, []) if c not in grid_keys
                       and any(_num(r.get(c)) is not None for r in rows)), None)
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    x_key, others = grid_keys[0], list(grid_keys[1:])
    groups: dict = {}
    for r in rows:
        groups.setdefault(tuple(r.get(k) for k in others), []).append(r)
    for label, grp in groups.items():
        pts = sorted((_num(r.get(x_key)), _num(r.get(metric))) for r in grp
                     if _num(r.get(x_key)) is not None and _num(r.get(metric)) is not None)
        if pts:
            name = ", ".join(f"{k}={v}" for k, v in zip(others, label)) or metric
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=name)
    ax.set_xlabel(x_key)
    ax.set_ylabel(metric or "")
    ax.grid(True, alpha=0.3)
    if groups:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def format_sweep(rows: Sequence[Mapping], grid_keys: Sequence[str],
                 metrics: Sequence[str] = (), lab: Optional[str] = None) -> str:
    """A compact table of a study for the terminal.

    Parameters
    ----------
    rows : sequence of mapping
    grid_keys : sequence of str
    metrics : sequence of str, optional
        Columns to show after the grid keys and the status. Default: the
        lab module's ``SWEEP_SUMMARY`` columns when ``lab`` is given and has
        them, else the first four lab metrics, else the first accuracy column.
    lab : str, optional
        Preset id.

    Returns
    -------
    str
    """
    if not metrics and lab is not None:
        from vlab.labs import get_preset
        metrics = tuple(get_preset(lab).kind.sweep_summary)
    if not metrics:
        cols = _columns(rows, [])
        metrics = [c for c in cols if "." not in c and c not in grid_keys and c not in (
            "status", "abort_reason", "real_time_factor", "wall_s", "case_wall_s")][:4]
        if not metrics:
            metrics = [c for c in cols if c.startswith("accuracy.")][:1]
    head = list(grid_keys) + ["status"] + list(metrics)
    table = [[_fmt(r.get(c)) if not isinstance(r.get(c), float) else f"{r[c]:.4g}" for c in head]
             for r in rows]
    w = [max(len(h), *(len(t[i]) for t in table)) if table else len(h) for i, h in enumerate(head)]
    lines = ["  ".join(h.ljust(w[i]) for i, h in enumerate(head))]
    lines += ["  ".join(t[i].ljust(w[i]) for i in range(len(head))) for t in table]
    n_ok = sum(1 for r in rows if r.get("status") == "completed")
    lines.append(f"{n_ok} of {len(rows)} cases completed")
    return "\n".join(lines)
