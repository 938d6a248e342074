"""``report.html``: the one page a PI, a lab manager and a student read together.

Every ``--out`` folder gets one self-contained HTML file: figures are inline
SVG (:mod:`vlab.report_figures`) or the folder's own PNGs as ``data:`` URIs,
the style sheet is a few inline lines with a print rule, and a
Content-Security-Policy forbids the page to load anything at all — it reads
the same on a laptop without vlab or a network, and prints.

The page is always rendered from the files in the folder (``report.json`` and
``histories.csv`` of a rehearsal or a served test; ``plan.json``,
``model.json`` or ``sweep.json`` and their PNGs), so ``vlab report DIR`` on a
folder gives the page its command wrote, byte for byte, and renders folders of
older versions the same way. Written atomically (:mod:`vlab.atomic`).

A rehearsal's page puts the verdict first (status, interlock and its time,
stability margin, worst tracking channel, worst output, the limit with the
least reserve), then the test as run (lab, motion and its response spectrum,
seed, loading system, compensators, versions, the command that reproduces
it), one figure per loading channel and per group of outputs, the limits, the
lab's own tables, and the faults and stops on a time line.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
import re
import shlex
import sys
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence

import numpy as np

from vlab import atomic
from vlab.errors import InputError

G = 9.80665
PAGE = "report.html"

#: report.json keys the rehearsal page shows in its own sections (the others: "the lab's tables")
SHOWN_KEYS = frozenset({
    "lab", "status", "abort_reason", "ideal", "compensator", "seed", "parameters", "motion",
    "timing", "tracking", "accuracy", "accuracy_vs_target_motion", "peaks", "limits", "faults",
    "interrupted", "command", "versions", "recording", "applied_motion", "kind", "partition"})

CSS = """
:root{--ok:#1e7b34;--bad:#b3261e;--warn:#a15c00;--ink:#1b1b1b;--mute:#5f6368;--line:#d9d9d9}
*{box-sizing:border-box}
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;
 color:var(--ink);margin:0 auto;max-width:1020px;padding:18px 22px 40px}
h1{font-size:22px;margin:0 0 2px}h2{font-size:18px;margin:28px 0 8px;border-bottom:2px solid
 var(--line);padding-bottom:3px}h3{font-size:15px;margin:18px 0 6px}h4{font-size:13px;margin:12px 0 4px}
.sub{color:var(--mute);margin:0 0 10px}
nav{font-size:12.5px;margin:6px 0 14px}nav a{margin-right:12px;color:#1a56a8;text-decoration:none}
.verdict{border:2px solid var(--line);border-left:10px solid var(--mute);border-radius:6px;
 padding:10px 14px;margin:8px 0 4px;background:#fafafa}
.verdict.completed{border-left-color:var(--ok)}.verdict.aborted{border-left-color:var(--bad)}
.verdict.interrupted{border-left-color:var(--warn)}
.badge{display:inline-block;font-weight:700;padding:1px 9px;border-radius:10px;color:#fff;
 background:var(--mute);letter-spacing:.04em}
.badge.completed{background:var(--ok)}.badge.aborted{background:var(--bad)}
.badge.interrupted{background:var(--warn)}
.verdict ul{margin:6px 0 0;padding-left:20px}.verdict li{margin:2px 0}
table{border-collapse:collapse;margin:4px 0 10px;font-size:12.5px}
th,td{border-bottom:1px solid var(--line);padding:3px 9px;text-align:left;vertical-align:top}
th{background:#f3f3f3;font-weight:600}td.n{text-align:right;font-variant-numeric:tabular-nums}
tr.worst td{background:#fff4e5}
table.kv th{background:none;color:var(--mute);font-weight:500;white-space:nowrap}
table.kv td.n{text-align:left}
code,pre{font:12px/1.4 ui-monospace,"DejaVu Sans Mono",Menlo,monospace}
pre{background:#f5f5f5;border:1px solid var(--line);padding:7px 9px;white-space:pre-wrap;
 word-break:break-all;margin:4px 0}
figure{margin:8px 0 16px}figcaption{color:var(--mute);font-size:12px}
svg.fig{width:100%;height:auto;display:block}img.fig{max-width:100%;height:auto;display:block}
.note{color:var(--mute);font-style:italic}
.scroll{overflow-x:auto}
footer{margin-top:30px;color:var(--mute);font-size:11.5px}
@media print{body{max-width:none;padding:0;font-size:10.5pt}nav{display:none}
 h2{break-after:avoid}figure,table,.verdict{break-inside:avoid}a{color:inherit}
 @page{size:A4;margin:14mm}}
"""

CSP = "default-src 'none'; style-src 'unsafe-inline'; img-src data:"


# --------------------------------------------------------------------------- small pieces
def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def fmt(value: Any) -> str:
    """A number (or any value) as the page writes it.

    Parameters
    ----------
    value : Any
        A number (4 significant digits), bool, None (a dash), a short list of
        numbers, or anything else (its text).

    Returns
    -------
    str
        Plain text (not escaped).
    """
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)) and all(_is_num(v) for v in value):
        return "[" + ", ".join(fmt(v) for v in value) + "]"
    return str(value)


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_scalar(v: Any) -> bool:
    return v is None or isinstance(v, (str, int, float, bool))


def _cell(v: Any) -> str:
    cls = ' class="n"' if _is_num(v) else ""
    return f"<td{cls}>{_e(fmt(v))}</td>"


def kv_table(items: Iterable[tuple[str, Any]], raw: bool = False) -> str:
    """A two-column table of names and values.

    Parameters
    ----------
    items : iterable of (name, value)
    raw : bool
        The values are HTML already (not escaped, not formatted).

    Returns
    -------
    str
        HTML.
    """
    rows = []
    for k, v in items:
        rows.append(f"<tr><th>{_e(k)}</th>" + (f"<td>{v}</td>" if raw else _cell(v)) + "</tr>")
    return '<table class="kv">' + "".join(rows) + "</table>" if rows else ""


def grid_table(header: Sequence[str], rows: Iterable[Sequence[Any]],
               worst: Optional[int] = None) -> str:
    """A table with a header row.

    Parameters
    ----------
    header : sequence of str
    rows : iterable of sequences
        Cells (formatted by :func:`fmt`).
    worst : int, optional
        Index of a row to highlight.

    Returns
    -------
    str
        HTML.
    """
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = []
    for i, r in enumerate(rows):
        cls = ' class="worst"' if i == worst else ""
        body.append(f"<tr{cls}>" + "".join(_cell(c) for c in r) + "</tr>")
    return f'<div class="scroll"><table><tr>{head}</tr>' + "".join(body) + "</table></div>"


def generic_html(obj: Any, depth: int = 3) -> str:
    """Any nested structure of numbers (a lab's own report section) as tables.

    Dicts of scalars become name/value tables; dicts of such dicts one table
    (rows × columns); lists of dicts a table with a column per key; lists of
    lists of numbers a matrix; deeper dicts nest under small headings.

    Parameters
    ----------
    obj : Any
        What ``json.load`` gives.
    depth : int
        Heading level of nested dicts (3: ``<h4>``).

    Returns
    -------
    str
        HTML.
    """
    if _is_scalar(obj):
        return f"<p>{_e(fmt(obj))}</p>"
    if isinstance(obj, list):
        if obj and all(isinstance(r, dict) for r in obj):
            cols = list(dict.fromkeys(k for r in obj for k in r))
            return grid_table(cols, [[_flat(r.get(c)) for c in cols] for r in obj])
        if obj and all(isinstance(r, list) and all(_is_num(v) for v in r) for r in obj):
            width = max(len(r) for r in obj)
            return grid_table([""] + [str(j + 1) for j in range(width)],
                              [[i + 1] + list(r) for i, r in enumerate(obj)])
        return f"<p>{_e(fmt(obj))}</p>"
    if not isinstance(obj, dict):
        return f"<p>{_e(obj)}</p>"
    if obj and all(isinstance(v, dict) and v and all(_is_scalar(x) or _short_list(x)
                                                    for x in v.values()) for v in obj.values()):
        cols = list(dict.fromkeys(k for v in obj.values() for k in v))
        return grid_table([""] + cols, [[k] + [v.get(c) for c in cols] for k, v in obj.items()])
    flat = [(k, v) for k, v in obj.items() if _is_scalar(v) or _short_list(v)]
    out = [kv_table(flat)] if flat else []
    for k, v in obj.items():
        if _is_scalar(v) or _short_list(v):
            continue
        h = min(depth + 1, 6)
        out.append(f"<h{h}>{_e(k)}</h{h}>" + generic_html(v, depth + 1))
    return "".join(out)


def _short_list(v: Any) -> bool:
    return isinstance(v, list) and len(v) <= 12 and all(_is_num(x) or x is None for x in v)


def _flat(v: Any) -> Any:
    if _is_scalar(v) or _short_list(v):
        return v
    return json.dumps(v)


def _series(obj: Mapping) -> Optional[tuple[str, list, dict]]:
    """Equal-length numeric lists (≥ 8) in a dict: (x key, x, {label: y}), or None."""
    lists = {k: v for k, v in obj.items() if isinstance(v, list) and len(v) >= 8
             and all(_is_num(x) for x in v)}
    if len(lists) < 2:
        return None
    n = len(next(iter(lists.values())))
    same = {k: v for k, v in lists.items() if len(v) == n}
    if len(same) < 2:
        return None
    xk = next((k for k in same if re.search(r"period|freq|time|^x$|_s$|_hz$", k)), next(iter(same)))
    return xk, same[xk], {k: v for k, v in same.items() if k != xk}


def _png_figure(path: Path, caption: str, kind: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure class="plot" data-kind="{_e(kind)}" data-name="{_e(path.name)}">'
            f'<img class="fig" alt="{_e(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{_e(caption)}</figcaption></figure>")


def _svg_figure(svg: str, caption: str, kind: str, name: str) -> str:
    return (f'<figure class="plot" data-kind="{_e(kind)}" data-name="{_e(name)}">{svg}'
            f"<figcaption>{_e(caption)}</figcaption></figure>")


def page(title: str, subtitle: str, sections: Sequence[tuple[str, str, str]],
         footer: str = "") -> str:
    """The whole HTML document.

    Parameters
    ----------
    title, subtitle : str
        Plain text of the heading and the line below it.
    sections : sequence of (anchor, heading, html)
        In order; the first may have an empty heading (shown without one).
    footer : str
        Plain text of the last line.

    Returns
    -------
    str
        ``<!DOCTYPE html>`` …
    """
    nav = " ".join(f'<a href="#{_e(a)}">{_e(h)}</a>' for a, h, _ in sections if h)
    body = []
    for anchor, heading, content in sections:
        head = f"<h2>{_e(heading)}</h2>" if heading else ""
        body.append(f'<section id="{_e(anchor)}">{head}{content}</section>')
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
            f'<meta http-equiv="Content-Security-Policy" content="{CSP}">\n'
            '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{_e(title)}</title>\n<style>{CSS}</style></head>\n<body>\n"
            f"<header><h1>{_e(title)}</h1><p class=\"sub\">{_e(subtitle)}</p></header>\n"
            f"<nav>{nav}</nav>\n<main>\n" + "\n".join(body) + "\n</main>\n"
            f"<footer>{_e(footer)}</footer>\n</body></html>\n")


# --------------------------------------------------------------------------- inputs
def library_versions() -> dict:
    """Versions of Python, vlab and the libraries a run depends on.

    Returns
    -------
    dict
        ``{name: version}`` (a library that is not installed is left out).
    """
    from importlib import metadata

    import vlab
    out = {"python": sys.version.split()[0], "vlab": vlab.__version__}
    for name in ("numpy", "scipy", "mujoco", "control", "numba", "matplotlib", "rerun-sdk"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return out


def read_histories(path, columns: Optional[Iterable[str]] = None) -> dict[str, np.ndarray]:
    """Columns of a ``histories.csv`` as arrays.

    Parameters
    ----------
    path : str or Path
        The file.
    columns : iterable of str, optional
        The columns wanted (those the file lacks are left out); default all.

    Returns
    -------
    dict
        ``{column: ndarray}``.

    Raises
    ------
    InputError
        When the file cannot be read as a histories table.
    """
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            header = next(csv.reader(fh))
    except (OSError, StopIteration, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{path}: cannot read a histories table ({exc or 'empty file'})") from None
    wanted = header if columns is None else [c for c in dict.fromkeys(columns) if c in header]
    if not wanted:
        return {}
    idx = [header.index(c) for c in wanted]
    try:
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")           # an empty table: no rows
            data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=idx, ndmin=2)
    except ValueError as exc:
        raise InputError(f"{path}: not a table of numbers ({exc})") from None
    return {c: data[:, k] for k, c in enumerate(wanted)}


def _load_json(path: Path) -> dict:
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"{path}: not a readable JSON file ({exc})") from None
    if not isinstance(doc, dict):
        raise InputError(f"{path}: expected a JSON object")
    return doc


# --------------------------------------------------------------------------- rehearsal page
def rebuilt_command(report: Mapping) -> str:
    """A command line equivalent to the one that made a report (when it did not say).

    Parameters
    ----------
    report : mapping
        ``report.json`` of a rehearsal or a served test.

    Returns
    -------
    str
        ``vlab rehearse LAB --motion … --pga … --seed …`` (shell-quoted).
    """
    served = "exchange" in report
    parts = ["vlab", "serve" if served else "rehearse", str(report.get("lab", "?"))]
    m = report.get("motion") or {}
    if not served and m:
        if m.get("name"):
            parts += ["--motion", str(m["name"])]
        if m.get("pga_g"):
            parts += ["--pga", f"{m['pga_g']:.6g}"]
        if m.get("time_scale") not in (None, 1, 1.0):
            parts += ["--time-scale", f"{m['time_scale']:.6g}"]
        if m.get("duration_s"):
            parts += ["--duration", f"{m['duration_s']:.6g}"]
    for k, v in (report.get("parameters") or {}).items():
        parts += ["--set", f"{k}={v}"]
    if report.get("ideal"):
        parts.append("--ideal")
    elif isinstance(report.get("compensator"), str):
        parts += ["--compensator", report["compensator"]]
    for f in report.get("faults") or []:
        if isinstance(f, dict) and f.get("kind") is not None and not served:
            ch = f":{f['channel']}" if f.get("channel") else ""
            parts += ["--fault", f"{f['kind']}{ch}@{fmt(f.get('time_s'))}"]
    if report.get("seed") is not None:
        parts += ["--seed", str(report["seed"])]
    return shlex.join(parts)


def _preset_info(lab: str) -> tuple[str, str]:
    """(title, partition) of a preset id, or empty strings."""
    try:
        from vlab.labs import get_preset
        p = get_preset(lab)
        return p.title, p.partition
    except Exception:           # a lab file elsewhere, or a lab of a newer version: no title
        return "", ""


def _stop_time(reason: Optional[str]) -> Optional[float]:
    m = re.search(r"at t=\s*([-+0-9.eE]+)\s*s", reason or "")
    try:
        return float(m.group(1)) if m else None
    except ValueError:
        return None


def _margins(report: Mapping) -> list[tuple[str, Any]]:
    """Every number in the report whose key names a stability margin."""
    found = []

    def walk(obj, path):
        if isinstance(obj, dict):
            for k, v in obj.items():
                key = f"{path}.{k}" if path else str(k)
                if re.search(r"margin|critical_delay|stable", str(k)) and (_is_num(v) or
                                                                         isinstance(v, bool)):
                    found.append((key, v))
                elif isinstance(v, dict):
                    walk(v, key)
    walk({k: v for k, v in report.items() if k not in ("timing",)}, "")
    return found


#: a specimen's own limits outside ``limits``: (report key, demand key, capacity key, limit)
LAB_LIMITS = (("drift", "peak_m", "limit_m", "drift"),
              ("base_strain", "peak_rths", "failure_strain", "strain"))

LIMIT_UNITS = {"stroke": "m", "velocity": "m/s", "force": "N", "oil_flow": "m³/s",
               "acceleration": "m/s²", "drift": "m", "strain": ""}


def _limit_rows(report: Mapping) -> list[tuple[str, str, float, float, float]]:
    """(channel, limit, demand, capacity, ratio) of every limit the report checks.

    The loading channels' ``[demand, capacity]`` pairs of ``limits``, then the
    specimen's own (the storey drift of a frame, the strain of a porcelain post).
    """
    pairs = []
    for ch, kinds in (report.get("limits") or {}).items():
        for kind, pair in (kinds.items() if isinstance(kinds, dict) else ()):
            if isinstance(pair, (list, tuple)) and len(pair) >= 2:
                pairs.append((str(ch), str(kind), pair[0], pair[1]))
    for key, dk, ck, kind in LAB_LIMITS:
        sec = report.get(key)
        if isinstance(sec, dict):
            pairs.append(("specimen", kind, sec.get(dk), sec.get(ck)))
    return [(ch, kind, float(d), float(c), float(d) / float(c) if c else math.inf)
            for ch, kind, d, c in pairs if _is_num(d) and _is_num(c)]


#: output name endings → (unit, factor from SI)
OUTPUT_UNITS = (("disp", "mm", 1e3), ("abs_acc", "g", 1 / G), ("acc", "g", 1 / G),
                ("force", "kN", 1e-3), ("strain", "µε", 1e6), ("vel", "m/s", 1.0))


def output_unit(name: str) -> tuple[str, float]:
    """The unit an output is drawn in, and its factor from SI.

    Parameters
    ----------
    name : str
        An output (``floor2.disp``, ``insulator.base_strain`` …).

    Returns
    -------
    (unit, factor) : tuple
    """
    tail = name.split(".")[-1]
    for end, unit, factor in OUTPUT_UNITS:
        if tail.endswith(end):
            return unit, factor
    return "SI", 1.0


def output_group(name: str) -> str:
    """The group an output is drawn with: its name without the number of its first part.

    ``floor3.disp`` → ``floor·disp``; ``damper1.force`` → ``damper·force``;
    ``insulator.base_strain`` stays alone.

    Parameters
    ----------
    name : str

    Returns
    -------
    str
    """
    head, _, rest = name.partition(".")
    stem = re.sub(r"\d+$", "", head)
    if stem != head:
        return f"{stem}·{rest}" if rest else stem
    return name


def _verdict(report: Mapping) -> str:
    status = str(report.get("status", "unknown"))
    items = []
    reason = report.get("abort_reason")
    if status == "aborted":
        t = _stop_time(reason)
        items.append(f"<b>Stopped</b> {'at t = ' + fmt(t) + ' s' if t is not None else ''}: "
                     f"{_e(reason or 'no reason recorded')}")
    intr = report.get("interrupted")
    if isinstance(intr, dict):
        items.append(f"<b>Interrupted</b> by {_e(intr.get('signal', 'a signal'))} at t = "
                     f"{_e(fmt(intr.get('at_s')))} s (after {_e(fmt(intr.get('steps')))} steps)")
    sim = (report.get("timing") or {}).get("simulated_s")
    dur = (report.get("motion") or {}).get("duration_s")
    if sim is not None and dur:
        items.append(f"Ran {fmt(sim)} s of a {fmt(dur)} s record")
    margins = _margins(report)
    if margins:
        items.append("Stability: " + "; ".join(f"{_e(k)} {_e(fmt(v))}" for k, v in margins))
    else:
        items.append("Stability margin: not in this report (predict it with <code>vlab "
                     f"stability {_e(report.get('lab', 'LAB'))}</code> or <code>vlab plan</code>)")
    tracking = report.get("tracking") or {}
    if tracking:
        name, v = max(tracking.items(), key=lambda kv: _num(kv[1].get("rms_error_pct")))
        items.append(f"Worst tracking: <b>{_e(name)}</b> — RMS error "
                     f"{_e(fmt(v.get('rms_error_pct')))} %, peak error "
                     f"{_e(fmt(v.get('peak_error_pct')))} %, delay {_e(fmt(v.get('delay_ms')))} ms")
    accuracy = report.get("accuracy") or {}
    if accuracy:
        name, v = max(accuracy.items(), key=lambda kv: _num(kv[1].get("rms_error_pct")))
        items.append(f"Worst output: <b>{_e(name)}</b> — RMS error "
                     f"{_e(fmt(v.get('rms_error_pct')))} %, peak error "
                     f"{_e(fmt(v.get('peak_error_pct')))} % against the reference simulation")
    rows = _limit_rows(report)
    if rows:
        ch, kind, d, c, ratio = max(rows, key=lambda r: r[4])
        unit = LIMIT_UNITS.get(kind, "")
        items.append(f"Least reserve: <b>{_e(ch)} {_e(kind)}</b> — {_e(fmt(d))} of "
                     f"{_e(fmt(c))} {_e(unit)} ({100 * ratio:.0f} % used, "
                     f"{100 * (1 - ratio):.0f} % reserve)")
    elif report.get("ideal"):
        items.append("Limits: not checked (ideal loading system)")
    faults = report.get("faults") or []
    if faults:
        items.append(f"Faults injected: {len(faults)} (see <a href=\"#events\">faults and "
                     "events</a>)")
    return verdict_box(status, items)


def verdict_box(status: str, items: Sequence[str]) -> str:
    """The box at the top of a page: a coloured badge and a list.

    Parameters
    ----------
    status : str
        The badge (``completed``, ``aborted`` and ``interrupted`` have a colour).
    items : sequence of str
        The lines, HTML.

    Returns
    -------
    str
        HTML.
    """
    cls = status if status in ("completed", "aborted", "interrupted") else ""
    lis = "".join(f"<li>{i}</li>" for i in items)
    return (f'<div class="verdict {cls}"><span class="badge {cls}">{_e(status.upper())}</span>'
            f"<ul>{lis}</ul></div>")


def _num(v: Any) -> float:
    return float(v) if _is_num(v) and math.isfinite(v) else -math.inf


def _setup(report: Mapping, title: str, partition: str, figures: list) -> str:
    m = report.get("motion") or {}
    t = report.get("timing") or {}
    comp = report.get("compensator")
    if isinstance(comp, dict):
        comp = ", ".join(f"{k}: {v}" for k, v in comp.items())
    rows = [("lab", f"{report.get('lab', '?')}" + (f" — {title}" if title else ""))]
    kind = report.get("kind") or report.get("partition") or partition
    if kind:
        rows.append(("kind / partition", kind if not partition or partition == kind
                     else f"{kind} / {partition}"))
    rows += [("motion", m.get("name")),
             ("PGA applied", f"{fmt(m.get('pga_g'))} g"),
             ("time scale", m.get("time_scale", 1.0)),
             ("intensity factor", m.get("intensity", 1.0)),
             ("duration", f"{fmt(m.get('duration_s'))} s (record step {fmt(m.get('dt_s'))} s)"),
             ("seed", report.get("seed")),
             ("loading system", "ideal (exact actuators and sensors)" if report.get("ideal")
              else "realistic (servo-hydraulics, sensor noise and delay)"),
             ("compensator", comp if comp else "none")]
    params = report.get("parameters") or {}
    if params:
        rows.append(("parameters set", ", ".join(f"{k}={v}" for k, v in params.items())))
    if t:
        rate = 1 / t["dt_control_s"] if t.get("dt_control_s") else None
        rows.append(("loop", f"{fmt(rate)} Hz control, physics step "
                     f"{fmt(1e3 * t['dt_physics_s']) if t.get('dt_physics_s') else '—'} ms; "
                     f"simulated {fmt(t.get('simulated_s'))} s in {fmt(t.get('wall_s'))} s "
                     f"(real-time factor {fmt(t.get('real_time_factor'))})"))
    if report.get("recording"):
        rows.append(("recording", report["recording"]))
    versions = report.get("versions")
    if isinstance(versions, dict) and versions:
        rows.append(("versions", ", ".join(f"{k} {v}" for k, v in versions.items())))
    else:
        rows.append(("versions", "not recorded (rendered with "
                     + ", ".join(f"{k} {v}" for k, v in library_versions().items()) + ")"))
    table = kv_table(rows)
    cmd = report.get("command")
    how = "the command that made it" if cmd else "an equivalent command (rebuilt from report.json)"
    cmd_html = f"<h3>Reproduce it: {how}</h3><pre>{_e(cmd or rebuilt_command(report))}</pre>"
    return table + cmd_html + "".join(figures)


def _motion_figure(h: Mapping[str, np.ndarray], dt: float, name: str) -> str:
    from vlab.motion import response_spectrum
    from vlab.report_figures import motion_figure
    acc = h.get("ground_acc")
    t = h.get("time")
    if acc is None or t is None or acc.size < 2:
        return '<p class="note">No ground-motion history in histories.csv.</p>'
    periods = np.geomspace(0.02, 5.0, 60)
    acc_ok = np.nan_to_num(acc)
    sa = response_spectrum(acc_ok, dt, 1.0 / periods, 0.05) / G
    svg = motion_figure(t, acc / G, periods, sa, "fig-motion", title=f"ground motion as applied")
    return _svg_figure(svg, f"{name}: acceleration as applied in the loop, and its 5 %-damped "
                       "pseudo-acceleration response spectrum", "motion", "ground_acc")


def _tracking(report: Mapping, h: Mapping[str, np.ndarray]) -> str:
    from vlab.report_figures import tracking_figure
    tracking = report.get("tracking") or {}
    if not tracking:
        return '<p class="note">No tracking figures (the run stopped before its second step).</p>'
    rows, names = [], list(tracking)
    for ch in names:
        v = tracking[ch]
        tgt, mea = h.get(f"{ch}.target"), h.get(f"{ch}.measured")
        rows.append([ch, v.get("delay_ms"), v.get("rms_error_pct"), v.get("peak_error_pct"),
                     float(np.nanmax(np.abs(tgt))) if tgt is not None and tgt.size else None,
                     float(np.nanmax(np.abs(mea))) if mea is not None and mea.size else None])
    worst = max(range(len(names)), key=lambda i: _num(rows[i][2]))
    out = [grid_table(["channel", "delay ms", "RMS error %", "peak error %", "peak |target|",
                       "peak |measured|"], rows, worst=worst)]
    t = h.get("time")
    for i, ch in enumerate(names):
        tgt, mea = h.get(f"{ch}.target"), h.get(f"{ch}.measured")
        if t is None or tgt is None or mea is None:
            out.append(f'<p class="note">{_e(ch)}: no target/measured history in histories.csv.</p>')
            continue
        v = tracking[ch]
        svg = tracking_figure(ch, t, tgt, mea, f"fig-trk{i}")
        out.append(_svg_figure(svg, f"{ch}: delay {fmt(v.get('delay_ms'))} ms, RMS error "
                               f"{fmt(v.get('rms_error_pct'))} %, peak error "
                               f"{fmt(v.get('peak_error_pct'))} % (SI units; the shaded band is "
                               "the zoom)", "tracking", ch))
    return "".join(out)


def _accuracy(report: Mapping, h: Mapping[str, np.ndarray]) -> str:
    from vlab.report_figures import output_group_figure
    accuracy = report.get("accuracy") or {}
    if not accuracy:
        return '<p class="note">No accuracy figures (the run stopped before its second step).</p>'
    tgt = report.get("accuracy_vs_target_motion") or {}
    peaks = report.get("peaks") or {}
    names = list(accuracy)
    rows = [[o, accuracy[o].get("rms_error_pct"), accuracy[o].get("peak_error_pct"),
             (tgt.get(o) or {}).get("rms_error_pct"), peaks.get(f"hybrid.{o}")] for o in names]
    worst = max(range(len(names)), key=lambda i: _num(rows[i][1]))
    head = ["output", "RMS error %", "peak error %", "RMS error % vs target-motion reference",
            "hybrid peak (SI)"]
    if not tgt:
        head.pop(3)
        rows = [r[:3] + r[4:] for r in rows]
    out = [grid_table(head, rows, worst=worst)]
    groups: dict[str, list[str]] = {}
    for o in names:
        groups.setdefault(output_group(o), []).append(o)
    t = h.get("time")
    for k, (group, members) in enumerate(groups.items()):
        unit, factor = output_unit(members[0])
        data = [(o, factor * h[f"hybrid.{o}"], factor * h[f"reference.{o}"]) for o in members
                if f"hybrid.{o}" in h and f"reference.{o}" in h]
        if t is None or not data:
            out.append(f'<p class="note">{_e(group)}: no hybrid/reference history in '
                       "histories.csv.</p>")
            continue
        svg = output_group_figure(group, data, t, f"fig-out{k}", unit=unit)
        errs = ", ".join(f"{o} {fmt(accuracy[o].get('rms_error_pct'))} %" for o in members)
        out.append(_svg_figure(svg, f"{group} ({unit}): hybrid test against the reference "
                               f"simulation of the whole structure; RMS error {errs}",
                               "output", group))
    return "".join(out)


def _limits(report: Mapping) -> str:
    from vlab.report_figures import limits_figure
    rows = _limit_rows(report)
    if not rows:
        return ('<p class="note">No limits checked'
                + (" (ideal loading system)." if report.get("ideal") else ".") + "</p>")
    worst = max(range(len(rows)), key=lambda i: rows[i][4])
    table = grid_table(["channel", "limit", "demand", "capacity", "unit", "used %"],
                       [[c, k, d, cap, LIMIT_UNITS.get(k, ""), 100 * r] for c, k, d, cap, r in rows],
                       worst=worst)
    bars = [(f"{c} · {k}" if k else c, r, f"{fmt(d)} / {fmt(cap)} {LIMIT_UNITS.get(k, '')}")
            for c, k, d, cap, r in rows]
    svg = limits_figure(bars, "fig-limits")
    return table + _svg_figure(svg, "peak demand over capacity of every limit (green < 50 %, "
                               "amber < 80 %, red ≥ 80 %)", "limits", "limits")


def _lab_tables(report: Mapping) -> str:
    """Every report.json key the other sections do not show, as tables (and a figure per series).

    ``KEY`` and ``KEY_reference`` (Lehigh's criteria of the hybrid test and of
    the reference simulation) share one table.
    """
    from vlab.report_figures import series_figure
    rest = {k: v for k, v in report.items() if k not in SHOWN_KEYS}
    if not rest:
        return '<p class="note">This lab reports nothing beyond the sections above.</p>'
    simple = lambda v: _is_scalar(v) or _short_list(v)  # noqa: E731
    scalars = [(k, v) for k, v in rest.items() if simple(v)]
    out = [kv_table(scalars)] if scalars else []
    for k, v in rest.items():
        if simple(v) or (k.endswith("_reference") and isinstance(rest.get(k[:-10]), dict)):
            continue
        block = f"<h3>{_e(k)}</h3>"
        ref = rest.get(f"{k}_reference")
        series = _series(v) if isinstance(v, dict) else None
        if isinstance(v, dict) and isinstance(ref, dict):
            keys = list(dict.fromkeys([*v, *ref]))
            block += grid_table(["", "hybrid", "reference"],
                                [[c, _flat(v.get(c)), _flat(ref.get(c))] for c in keys])
        elif series:
            xk, x, ys = series
            svg = series_figure(k, np.asarray(x, float),
                                {yk: np.asarray(y, float) for yk, y in ys.items()}, xk,
                                f"fig-lab-{len(out)}")
            block += _svg_figure(svg, f"{k}: {', '.join(ys)} against {xk}", "lab", k)
            left = {kk: vv for kk, vv in v.items() if kk != xk and kk not in ys}
            block += generic_html(left) if left else ""
        else:
            block += generic_html(v)
        out.append(block)
    return "".join(out)


def _events(report: Mapping) -> str:
    from vlab.report_figures import timeline_figure
    faults = [f for f in report.get("faults") or [] if isinstance(f, dict)]
    events = []
    for f in faults:
        what = f"{f.get('kind', 'fault')}" + (f" on {f['channel']}" if f.get("channel") else "")
        if _is_num(f.get("time_s")):
            events.append((float(f["time_s"]), f"{what} injected", "fault"))
        if _is_num(f.get("acted_at_s")) and f.get("acted_at_s") != f.get("time_s"):
            events.append((float(f["acted_at_s"]), f"{what} acted", "acted"))
    sim = (report.get("timing") or {}).get("simulated_s") or 0.0
    if report.get("status") == "aborted":
        t = _stop_time(report.get("abort_reason"))
        reason = str(report.get("abort_reason") or "stopped")
        events.append((t if t is not None else float(sim), reason.split(" at t=")[0][:80], "stop"))
    intr = report.get("interrupted")
    if isinstance(intr, dict) and _is_num(intr.get("at_s")):
        events.append((float(intr["at_s"]), f"interrupted ({intr.get('signal', 'signal')})",
                       "interrupt"))
    out = []
    if faults:
        out.append(generic_html(faults))
    else:
        out.append('<p class="note">No fault injected.</p>')
    if events:
        svg = timeline_figure(float(max(sim, max(e[0] for e in events))), events, "fig-events")
        out.append(_svg_figure(svg, "faults injected, when they acted, and what stopped the test",
                               "events", "timeline"))
    else:
        out.append('<p class="note">No interlock or watchdog tripped.</p>')
    return "".join(out)


def rehearsal_columns(report: Mapping) -> list[str]:
    """The histories.csv columns the rehearsal page draws.

    Parameters
    ----------
    report : mapping
        ``report.json``.

    Returns
    -------
    list of str
    """
    cols = ["time", "ground_acc"]
    for ch in report.get("tracking") or {}:
        cols += [f"{ch}.target", f"{ch}.measured"]
    for o in report.get("accuracy") or {}:
        cols += [f"hybrid.{o}", f"reference.{o}"]
    return cols


def render_rehearsal(report: Mapping, histories: Optional[Mapping[str, np.ndarray]]) -> str:
    """The page of a rehearsal (or a served test).

    Parameters
    ----------
    report : mapping
        ``report.json``.
    histories : mapping or None
        ``{column: array}`` from ``histories.csv`` (:func:`rehearsal_columns`);
        None when the folder has none (the page then has no time histories).

    Returns
    -------
    str
        The HTML document.
    """
    h = dict(histories or {})
    lab = str(report.get("lab", "?"))
    title, partition = _preset_info(lab)
    served = "exchange" in report
    dt = (report.get("timing") or {}).get("dt_control_s")
    if not dt and h.get("time") is not None and h["time"].size > 1:
        dt = float(np.median(np.diff(h["time"])))
    note = "" if histories is not None else ('<p class="note">histories.csv is missing: no time '
                                             "histories drawn.</p>")
    motion = _motion_figure(h, float(dt or 1e-3), str((report.get("motion") or {}).get("name", "")))
    sections = [("verdict", "Verdict", _verdict(report) + note),
                ("setup", "The test", _setup(report, title, partition, [motion])),
                ("tracking", "Tracking of the loading channels", _tracking(report, h)),
                ("accuracy", "Hybrid against reference", _accuracy(report, h)),
                ("limits", "Limits", _limits(report)),
                ("lab", "The lab's own figures", _lab_tables(report)),
                ("events", "Faults and events", _events(report))]
    timing = report.get("timing")
    if isinstance(timing, dict):
        sections.append(("timing", "Timing", generic_html(timing)))
    m = report.get("motion") or {}
    sub = (f"{'served test' if served else 'rehearsal'} · {m.get('name', '')} at "
           f"{fmt(m.get('pga_g'))} g · {'ideal' if report.get('ideal') else 'realistic'} "
           f"loading system · seed {fmt(report.get('seed'))}")
    return page(f"vlab {'serve' if served else 'rehearse'} {lab} — "
                f"{str(report.get('status', '?')).upper()}", sub, sections,
                footer="Written by vlab from report.json and histories.csv; "
                       "re-render with: vlab report DIR")


# --------------------------------------------------------------------------- other commands
def _pngs(out: Path, names: Sequence[str], kind: str) -> str:
    figs = [_png_figure(out / n, n, kind) for n in names if (out / n).is_file()]
    return "".join(figs) or '<p class="note">No figure in the folder.</p>'


def render_plan(doc: Mapping, out: Path) -> str:
    """The page of ``vlab plan --out``: verdict, demands as bars and a table, plan.png.

    Parameters
    ----------
    doc : mapping
        ``plan.json``.
    out : Path
        The folder (for ``plan.png``).

    Returns
    -------
    str
        The HTML document.
    """
    from vlab.report_figures import limits_figure
    demands = doc.get("demands") or {}
    units = doc.get("units") or {}
    rows = [(k, float(v[0]), float(v[1]), float(v[0]) / float(v[1]) if v[1] else math.inf)
            for k, v in demands.items() if isinstance(v, list) and len(v) >= 2
            and _is_num(v[0]) and _is_num(v[1])]
    gov = doc.get("governing")
    items = [f"Governing limit: <b>{_e(gov)}</b>",
             f"Largest safe scale of the motion: <b>{_e(fmt(doc.get('max_safe_scale')))}</b> "
             f"(PGA {_e(fmt(doc.get('max_safe_pga_g')))} g)"]
    if doc.get("first_exceedance"):
        items.append(f"First exceedance: {_e(fmt(doc['first_exceedance']))}")
    stab = doc.get("stability")
    if isinstance(stab, dict):
        items.append("Stability: " + ", ".join(f"{_e(k)} {_e(fmt(v))}" for k, v in stab.items()
                                               if _is_scalar(v)))
    verdict = verdict_box("plan", items)
    demand_html = grid_table(["limit", "demand", "capacity", "unit", "used %"],
                             [[k, d, c, units.get(k, ""), 100 * r] for k, d, c, r in rows],
                             worst=max(range(len(rows)), key=lambda i: rows[i][3]) if rows else None)
    if rows:
        svg = limits_figure([(k, r, f"{fmt(d)} / {fmt(c)} {units.get(k, '')}")
                             for k, d, c, r in rows], "fig-plan-limits")
        demand_html += _svg_figure(svg, "predicted peak demand over capacity", "limits", "demands")
    rest = {k: v for k, v in doc.items() if k not in ("demands", "units", "ratios", "governing",
                                                      "max_safe_scale", "max_safe_pga_g")}
    m = doc.get("motion") or {}
    sections = [("verdict", "Verdict", verdict), ("demands", "Demands", demand_html),
                ("figures", "Demand over the record", _pngs(out, ["plan.png"], "png")),
                ("details", "Details", generic_html(rest))]
    return page(f"vlab plan {doc.get('lab', '?')}",
                f"{m.get('name', '')} at {fmt(m.get('pga_g'))} g", sections,
                footer="Written by vlab from plan.json; re-render with: vlab report DIR")


def render_identification(doc: Mapping, out: Path) -> str:
    """The page of ``vlab identify --out``: the fitted model, its poles, bode.png.

    Parameters
    ----------
    doc : mapping
        ``model.json``.
    out : Path
        The folder (for ``bode.png``).

    Returns
    -------
    str
        The HTML document.
    """
    items = [f"Equivalent delay <b>{_e(fmt(doc.get('equivalent_delay_ms')))} ms</b> "
             f"(band {_e(fmt(doc.get('equivalent_delay_band_hz')))} Hz)",
             f"Mean phase delay {_e(fmt(doc.get('mean_phase_delay_ms')))} ms",
             f"Fit error {_e(fmt(doc.get('fit_error_pct')))} % "
             f"(band {_e(fmt(doc.get('fit_band_hz')))} Hz)"]
    verdict = verdict_box("identified", items)
    sections = [("verdict", "Result", verdict),
                ("figures", "Frequency response", _pngs(out, ["bode.png"], "png")),
                ("model", "Model", generic_html(doc))]
    return page(f"vlab identify {doc.get('lab', '?')}",
                f"channel {doc.get('channel', '?')}: {doc.get('input', '')} → "
                f"{doc.get('output', '')}", sections,
                footer="Written by vlab from model.json; re-render with: vlab report DIR")


def render_sweep(doc: Mapping, out: Path) -> str:
    """The page of ``vlab sweep --out``: the study, its results table, sweep.png.

    Parameters
    ----------
    doc : mapping
        ``sweep.json``.
    out : Path
        The folder (for ``results.csv`` and ``sweep.png``).

    Returns
    -------
    str
        The HTML document.
    """
    rows: list[list[str]] = []
    res = out / "results.csv"
    if res.is_file():
        with open(res, newline="") as fh:
            rows = list(csv.reader(fh))
    items = [f"{_e(fmt(doc.get('cases')))} cases, status {_e(doc.get('status'))}: "
             f"{_e(fmt(doc.get('completed')))} completed, {_e(fmt(doc.get('failed')))} failed",
             "Grid: " + _e("; ".join(f"{k} = {fmt(v)}" for k, v in (doc.get("grid") or {}).items()))]
    verdict = verdict_box("sweep", items)
    if rows:
        head, body = rows[0], rows[1:]
        keep = [j for j, c in enumerate(head) if c not in ("abort_reason",)][:40]
        table = grid_table([head[j] for j in keep],
                           [[_maybe_num(r[j]) if j < len(r) else "" for j in keep] for r in body])
        if len(head) > len(keep) + 1:
            table += f'<p class="note">{len(head) - len(keep)} more columns in results.csv.</p>'
    else:
        table = '<p class="note">No results.csv in the folder.</p>'
    sections = [("verdict", "Summary", verdict),
                ("figures", "Figures", _pngs(out, ["sweep.png"], "png")),
                ("results", "Results", table), ("details", "Details", generic_html(doc))]
    return page(f"vlab sweep {doc.get('lab', '?')}", "parametric study", sections,
                footer="Written by vlab from sweep.json and results.csv; re-render with: "
                       "vlab report DIR")


def _maybe_num(text: str) -> Any:
    try:
        return float(text)
    except ValueError:
        return text


# --------------------------------------------------------------------------- folder → page
def render_dir(out_dir) -> str:
    """The page of an output folder, from its files.

    Parameters
    ----------
    out_dir : str or Path
        A folder written by ``rehearse``/``serve`` (``report.json``), ``plan``
        (``plan.json``), ``identify`` (``model.json``) or ``sweep``
        (``sweep.json``).

    Returns
    -------
    str
        The HTML document.

    Raises
    ------
    InputError
        When the folder does not exist or holds none of these files.
    """
    out = Path(out_dir)
    if not out.is_dir():
        raise InputError(f"report: {out_dir!s} is not a folder (expected the --out folder of "
                         "vlab rehearse, serve, plan, identify or sweep)")
    if (out / "report.json").is_file():
        report = _load_json(out / "report.json")
        hist = out / "histories.csv"
        histories = read_histories(hist, rehearsal_columns(report)) if hist.is_file() else None
        return render_rehearsal(report, histories)
    for name, render in (("plan.json", render_plan), ("model.json", render_identification),
                         ("sweep.json", render_sweep)):
        if (out / name).is_file():
            return render(_load_json(out / name), out)
    raise InputError(f"report: {out_dir!s} holds no report.json, plan.json, model.json or "
                     "sweep.json (expected the --out folder of vlab rehearse, serve, plan, "
                     "identify or sweep)")


def write_report_html(out_dir) -> Path:
    """Render ``out_dir/report.html`` from the folder's files, atomically.

    Parameters
    ----------
    out_dir : str or Path
        An output folder (:func:`render_dir`).

    Returns
    -------
    Path
        The page written.
    """
    text = render_dir(out_dir)
    return atomic.write_text(Path(out_dir) / PAGE, text)


def report_command(out_dir, open_page: bool = False) -> Path:
    """``vlab report DIR [--open]``: render the page again, and open it in a browser.

    Parameters
    ----------
    out_dir : str or Path
        The output folder.
    open_page : bool
        Open the page with :mod:`webbrowser`.

    Returns
    -------
    Path
        The page written.
    """
    path = write_report_html(out_dir)
    if open_page:
        import webbrowser
        webbrowser.open(path.resolve().as_uri())
    return path


def write_page_or_warn(out_dir, prog: str = "vlab") -> Optional[Path]:
    """:func:`write_report_html` after a command's own outputs: a failure is a warning, not an error.

    The folder's other files are written before and stay complete; a page that
    cannot be drawn costs one line on stderr (with the way to retry), never the
    results.

    Parameters
    ----------
    out_dir : str or Path
        The output folder.
    prog : str
        The command, as the warning names it.

    Returns
    -------
    Path or None
        The page written, or None when it could not be.
    """
    try:
        return write_report_html(out_dir)
    except Exception as exc:                      # noqa: BLE001 - reported, results kept
        print(f"{prog}: warning: {Path(out_dir) / PAGE} not written ({type(exc).__name__}: "
              f"{exc}); the other outputs are complete (retry: vlab report {out_dir})",
              file=sys.stderr)
        return None
