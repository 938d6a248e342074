"""Parametric studies: one rehearsal per point of a grid of preset parameters, in parallel.

:func:`run_sweep` expands a grid ``{dotted key: [values]}`` into its cartesian
product (the first key varies slowest), validates every case like ``--set``
before anything runs, and runs each case as one
:func:`vlab.rehearsal.rehearse` call in a
:class:`concurrent.futures.ProcessPoolExecutor` on all local cores. The ground
motion is loaded, scaled and cut once, in the calling process, and handed to
every case.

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
import itertools
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

from vlab.errors import InputError

__all__ = ["parse_grid", "expand_grid", "flatten_report", "run_sweep", "generic_plot",
           "write_results", "format_sweep"]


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


def _run_case(lab: str, case: dict, overrides: dict, motion, compensator, ideal: bool,
              seed) -> dict:
    """One case, in a worker process: rehearse, then the row of scalars."""
    from vlab.rehearsal import rehearse
    t0 = time.perf_counter()
    row: dict = dict(case)
    try:
        result = rehearse(lab, motion=motion, overrides={**overrides, **case},
                          compensator=compensator, ideal=ideal, seed=seed)
    except InputError as exc:        # validated beforehand; a run-time input problem
        row.update({"status": "error", "abort_reason": str(exc)})
        return row
    row.update(flatten_report(result.report))
    mod = result.preset.module
    if hasattr(mod, "sweep_metrics"):
        row.update(mod.sweep_metrics(result.params, result))
    row["case_wall_s"] = time.perf_counter() - t0
    return row


def run_sweep(lab: str, grid: Mapping[str, Sequence[Any]], workers: Optional[int] = None,
              out_dir=None, motion: Any = None, pga_g: Optional[float] = None,
              duration: Optional[float] = None, overrides: Optional[Mapping[str, Any]] = None,
              compensator: Any = None, seed: Optional[int] = None,
              progress: Optional[Callable[[float], None]] = None, ideal: bool = False) -> list[dict]:
    """Run a parametric study of a preset over a grid of its parameters.

    Parameters
    ----------
    lab : str
        Preset id.
    grid : mapping
        ``{dotted key: [values]}`` (text or Python values, validated like
        ``--set``); every combination is one case.
    workers : int, optional
        Parallel processes (default: every local core; 1 runs in this
        process).
    out_dir : str or Path, optional
        Write ``results.csv``, ``sweep.png`` and ``sweep.json`` there.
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
        Seed of every case (and of a synthetic motion).
    progress : callable, optional
        Called with the completed fraction after every case.
    ideal : bool, optional
        Ideal loading system in every case.

    Returns
    -------
    list of dict
        One row per case, in grid order: the grid values, then the
        flattened report (:func:`flatten_report`), then the lab's metrics.

    Raises
    ------
    InputError
        For an unknown preset, grid key or compensator, a bad value, an
        empty grid, a key both in the grid and in ``overrides``, or a bad
        motion — before any case runs.
    """
    from vlab.labs import get_preset
    from vlab.params import ParamSet
    from vlab.rehearsal import make_compensators, prepare_motion
    preset = get_preset(lab)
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
    mod = preset.module
    if motion is None and pga_g is None and hasattr(mod, "sweep_defaults"):
        pga_g = mod.sweep_defaults(ParamSet(preset.params, overrides)).get("pga_g")
    mot = prepare_motion(preset, motion, pga_g, None, duration, seed)
    n = len(parsed)
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 1:
        raise InputError(f"sweep: workers {workers!r}: expected at least 1")
    workers = min(workers, n)
    rows: list[Optional[dict]] = [None] * n
    t0 = time.perf_counter()
    args = [(lab, case, overrides, mot, compensator, ideal, seed) for case in parsed]
    done = 0
    if workers == 1:
        for i, a in enumerate(args):
            rows[i] = _run_case(*a)
            done += 1
            if progress is not None:
                progress(done / n)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(_run_case, *a): i for i, a in enumerate(args)}
            for fut in as_completed(futures):
                rows[futures[fut]] = fut.result()
                done += 1
                if progress is not None:
                    progress(done / n)
    wall = time.perf_counter() - t0
    out = [r for r in rows if r is not None]
    if out_dir is not None:
        path = Path(out_dir)
        path.mkdir(parents=True, exist_ok=True)
        write_results(out, path / "results.csv", list(grid))
        plot = getattr(mod, "sweep_plot", None)
        if plot is not None:
            plot(out, path / "sweep.png")
        else:
            generic_plot(out, path / "sweep.png", list(grid), preset.outputs)
        meta = {"lab": lab, "grid": {k: list(dict.fromkeys(c[k] for c in parsed)) for k in grid},
                "cases": n, "workers": workers, "wall_s": round(wall, 3),
                "motion": {"name": mot.name, "scaled_to_pga_g": pga_g if pga_g is not None
                           else (preset.default_pga_g if motion is None else None),
                           "pga_g": float(mot.pga_g), "dt_s": float(mot.dt),
                           "duration_s": float(mot.duration)},
                "overrides": {k: str(v) for k, v in overrides.items()},
                "compensator": compensator, "ideal": bool(ideal), "seed": seed,
                "completed": sum(1 for r in out if r.get("status") == "completed")}
        (path / "sweep.json").write_text(json.dumps(meta, indent=2, default=str) + "\n")
    return out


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
        metrics = tuple(getattr(get_preset(lab).module, "SWEEP_SUMMARY", ()))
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
