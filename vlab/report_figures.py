"""The figures of ``report.html``: matplotlib (Agg, no pyplot state) drawn as inline SVG.

Every function here takes plain arrays and returns the markup of one ``<svg>``
element, ready to be placed in a page: no XML prologue, no fixed size (the
page's CSS sets the width, the ``viewBox`` keeps the aspect), text kept as text
(``svg.fonttype = none``: the reader's own sans-serif font, nothing to load),
and clip-path ids unique to the figure (its ``salt``), so that many figures
share one page. The output is deterministic: the same arrays give the same
bytes.

Long histories are thinned for drawing by :func:`decimate`, which keeps the
minimum and the maximum of every bucket: a 40 s record at 1 kHz draws as
about 1600 points per line and still shows every peak.
"""

from __future__ import annotations

import io
import re
from typing import Mapping, Optional, Sequence

import numpy as np

#: colours shared with the rerun recording: measured blue, hybrid orange, error red
TARGET, MEASURED, HYBRID, REFERENCE, ERROR = "#222222", "#1f77b4", "#ff7f0e", "#555555", "#d62728"
#: buckets of :func:`decimate` for a full-width panel (two points each)
BUCKETS = 800

_RC = {"svg.fonttype": "none", "font.size": 8.0, "axes.titlesize": 9.0, "axes.labelsize": 8.0,
       "legend.fontsize": 7.0, "xtick.labelsize": 7.0, "ytick.labelsize": 7.0,
       "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.5, "lines.linewidth": 0.9,
       "axes.spines.top": False, "axes.spines.right": False, "path.simplify": True,
       "font.family": "sans-serif"}


def decimate(t: np.ndarray, y: np.ndarray, buckets: int = BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """Thin a history for drawing, keeping every bucket's minimum and maximum.

    Parameters
    ----------
    t, y : ndarray
        Abscissa and values, same length.
    buckets : int
        Number of buckets; a history of at most ``2 * buckets`` points is
        returned as it is.

    Returns
    -------
    (t, y) : tuple of ndarray
        The kept points, in their original order (the first and the last
        point always among them). Non-finite values are kept where they are
        a bucket's extreme (they break the drawn line, as they should).
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    n = y.size
    if n <= 2 * buckets:
        return t, y
    k = -(-n // buckets)                      # points per bucket
    m = -(-n // k)
    finite = np.nan_to_num(y, nan=0.0, posinf=np.finfo(float).max, neginf=-np.finfo(float).max)
    padded = np.concatenate([finite, np.full(m * k - n, finite[-1])]).reshape(m, k)
    base = k * np.arange(m)
    lo, hi = base + padded.argmin(axis=1), base + padded.argmax(axis=1)
    idx = np.stack([np.minimum(lo, hi), np.maximum(lo, hi)], axis=1).ravel()
    idx = np.unique(np.concatenate([[0], np.minimum(idx, n - 1), [n - 1]]))
    return t[idx], y[idx]


def _figure(width_in: float, height_in: float, left: float = 0.75, right: float = 0.15,
            top: float = 0.3, bottom: float = 0.42, wspace: float = 0.25, hspace: float = 0.35):
    """A figure with fixed margins in inches (a layout engine costs more than the drawing).

    ``wspace`` and ``hspace`` are fractions of the mean axes width and height (matplotlib's).
    """
    from matplotlib.backends.backend_svg import FigureCanvasSVG
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width_in, height_in))
    FigureCanvasSVG(fig)
    fig.subplots_adjust(left=left / width_in, right=1 - right / width_in,
                        top=1 - top / height_in, bottom=bottom / height_in,
                        wspace=wspace, hspace=hspace)
    return fig


def _tidy(fig) -> None:
    """Few ticks per axis: each tick is five artists, and they cost more than the lines."""
    from matplotlib.ticker import FixedLocator, MaxNLocator
    for ax in fig.axes:
        for axis, n in ((ax.xaxis, 7), (ax.yaxis, 4)):
            # named ticks (the limits' bars) and log axes keep theirs
            if axis.get_scale() == "linear" and not isinstance(axis.get_major_locator(),
                                                              FixedLocator):
                axis.set_major_locator(MaxNLocator(n))


def to_svg(fig, salt: str, label: str = "") -> str:
    """The markup of a figure as an inline ``<svg>`` element.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    salt : str
        Unique in the page: seeds the ids matplotlib gives clip paths.
    label : str
        Accessible name of the figure (``aria-label``).

    Returns
    -------
    str
        ``<svg class="fig" ...>...</svg>`` with a ``viewBox`` and no width or height.
    """
    import matplotlib
    _tidy(fig)
    buf = io.StringIO()
    with matplotlib.rc_context({"svg.hashsalt": salt, "svg.fonttype": "none"}):
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    text = buf.getvalue()
    text = text[text.index("<svg"):]
    head_end = text.index(">")
    head = re.sub(r'\s(width|height)="[^"]*"', "", text[:head_end])
    aria = label.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")
    head += f' class="fig" role="img" aria-label="{aria}"'
    # the comment lines of matplotlib's SVG (a script name, a version) are noise in a page
    body = re.sub(r"<!--.*?-->\n?", "", text[head_end:], flags=re.S)
    return head + body.rstrip() + "\n"


def _legend(ax) -> None:
    """The legend above the axes' right corner, out of the data's way."""
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncols=3, frameon=False,
              borderaxespad=0.1)


def _rc():
    import matplotlib
    return matplotlib.rc_context(_RC)


def motion_figure(t: np.ndarray, acc_g: np.ndarray, periods_s: np.ndarray, sa_g: np.ndarray,
                  salt: str, title: str = "") -> str:
    """The applied ground motion and its 5 %-damped response spectrum.

    Parameters
    ----------
    t : ndarray
        Time, s.
    acc_g : ndarray
        Ground acceleration, g.
    periods_s, sa_g : ndarray
        Oscillator periods, s, and pseudo-spectral acceleration, g.
    salt : str
        Unique in the page (:func:`to_svg`).
    title : str
        Figure title.

    Returns
    -------
    str
        SVG markup.
    """
    with _rc():
        fig = _figure(9.0, 2.6, wspace=0.3)
        ax, ax_s = fig.subplots(1, 2, width_ratios=[2.2, 1])
        ax.plot(*decimate(t, acc_g), color=TARGET, lw=0.7)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("ground acceleration (g)")
        if title:
            ax.set_title(title, loc="left")
        ax_s.semilogx(periods_s, sa_g, color=MEASURED, lw=1.2)
        ax_s.set_xlabel("period (s)")
        ax_s.set_ylabel("Sa (g), 5 % damping")
        ax_s.set_title("response spectrum", loc="left")
        return to_svg(fig, salt, "ground motion and its response spectrum")


def tracking_figure(name: str, t: np.ndarray, target: np.ndarray, measured: np.ndarray,
                    salt: str, unit: str = "SI", zoom_half_s: Optional[float] = None) -> str:
    """One loading channel: target vs measured (whole record and around the peak), the error.

    Parameters
    ----------
    name : str
        The channel.
    t, target, measured : ndarray
        Time (s) and the channel's target and measured histories.
    salt : str
        Unique in the page (:func:`to_svg`).
    unit : str
        Unit of the histories (axis labels).
    zoom_half_s : float, optional
        Half-width of the zoom around the peak of the target, s (default: 5 %
        of the record, between 10 steps and 1 s).

    Returns
    -------
    str
        SVG markup.
    """
    t, target, measured = (np.asarray(a, float) for a in (t, target, measured))
    err = measured - target
    with _rc():
        fig = _figure(9.0, 3.6, hspace=0.5, wspace=0.3)
        gs = fig.add_gridspec(2, 3, height_ratios=[1.5, 1])
        ax = fig.add_subplot(gs[0, :2])
        az = fig.add_subplot(gs[0, 2])
        ae = fig.add_subplot(gs[1, :], sharex=ax)
        ax.plot(*decimate(t, measured), color=MEASURED, lw=0.9, label="measured")
        ax.plot(*decimate(t, target), color=TARGET, lw=0.8, label="target")
        ax.set_ylabel(f"{name} ({unit})")
        ax.set_title(f"{name}: target and measured", loc="left")
        _legend(ax)
        ax.tick_params(labelbottom=False)
        if t.size:
            dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
            span = float(t[-1] - t[0]) if t.size > 1 else 1.0
            half = zoom_half_s if zoom_half_s else min(max(0.05 * span, 10 * dt), 1.0)
            finite = np.where(np.isfinite(target), np.abs(target), -1.0)
            tp = float(t[int(np.argmax(finite))])
            sel = (t >= tp - half) & (t <= tp + half)
            az.plot(*decimate(t[sel], measured[sel], 300), color=MEASURED, lw=0.9, marker=".",
                    ms=1.5 if sel.sum() < 400 else 0)
            az.plot(*decimate(t[sel], target[sel], 300), color=TARGET, lw=1.0)
            az.set_title(f"around the peak (t = {tp:.3g} s)", loc="left")
            ax.axvspan(tp - half, tp + half, color="#f2c14e", alpha=0.25, lw=0)
        az.set_xlabel("time (s)")
        ae.plot(*decimate(t, err), color=ERROR, lw=0.7)
        ae.axhline(0.0, color="#999999", lw=0.5)
        ae.set_ylabel(f"error ({unit})")
        ae.set_xlabel("time (s)")
        ae.set_title("error: measured − target", loc="left")
        return to_svg(fig, salt, f"tracking of {name}")


def output_group_figure(group: str, members: Sequence[tuple[str, np.ndarray, np.ndarray]],
                        t: np.ndarray, salt: str, unit: str = "SI") -> str:
    """A group of outputs: hybrid vs reference time history and the error, one row each.

    Parameters
    ----------
    group : str
        Title of the group (e.g. ``floor·disp``).
    members : sequence of (name, hybrid, reference)
        The outputs of the group, in the unit ``unit``.
    t : ndarray
        Time, s.
    salt : str
        Unique in the page (:func:`to_svg`).
    unit : str
        Unit of the histories (axis labels).

    Returns
    -------
    str
        SVG markup.
    """
    n = len(members)
    with _rc():
        fig = _figure(9.0, 0.75 + 1.2 * n, left=0.9, wspace=0.18, hspace=0.25)
        axes = np.atleast_2d(fig.subplots(n, 2, width_ratios=[2, 1], sharex=True, squeeze=False))
        for k, (name, hyb, ref) in enumerate(members):
            a, e = axes[k]
            a.plot(*decimate(t, ref), color=REFERENCE, lw=1.2, ls="--", label="reference")
            a.plot(*decimate(t, hyb), color=HYBRID, lw=0.8, label="hybrid")
            a.set_ylabel(f"{name}\n({unit})")
            e.plot(*decimate(t, np.asarray(hyb) - np.asarray(ref)), color=ERROR, lw=0.7)
            e.axhline(0.0, color="#999999", lw=0.5)
            if k == 0:
                a.set_title(f"{group}: hybrid and reference", loc="left")
                _legend(a)
                e.set_title(f"error: hybrid − reference ({unit})", loc="left")
        axes[-1, 0].set_xlabel("time (s)")
        axes[-1, 1].set_xlabel("time (s)")
        return to_svg(fig, salt, f"outputs {group}: hybrid and reference")


def limits_figure(rows: Sequence[tuple[str, float, str]], salt: str) -> str:
    """Demand over capacity of every limit as horizontal bars.

    Parameters
    ----------
    rows : sequence of (label, ratio, text)
        One bar each: its label (``channel · limit``), demand/capacity, and
        the text written beside it.
    salt : str
        Unique in the page (:func:`to_svg`).

    Returns
    -------
    str
        SVG markup.
    """
    n = len(rows)
    ratios = np.array([r[1] if np.isfinite(r[1]) else 0.0 for r in rows], float)
    with _rc():
        fig = _figure(9.0, 0.75 + 0.3 * n, left=1.5, top=0.12)
        ax = fig.subplots()
        colours = ["#2ca02c" if r < 0.5 else "#f0a30a" if r < 0.8 else ERROR for r in ratios]
        y = np.arange(n)[::-1]
        ax.barh(y, ratios, color=colours, height=0.6)
        ax.axvline(1.0, color="k", ls="--", lw=1.0)
        ax.set_yticks(y, [r[0] for r in rows])
        top = max(1.15, float(ratios.max()) * 1.35 if n else 1.15)
        ax.set_xlim(0, top)
        for yi, (_, ratio, text) in zip(y, rows):
            ax.text(min(max(ratio, 0.0), top) + 0.01 * top, yi, text, va="center", fontsize=6.5)
        ax.set_xlabel("demand / capacity (dashed: capacity)")
        ax.grid(axis="y", visible=False)
        return to_svg(fig, salt, "demand over capacity of every limit")


def timeline_figure(duration_s: float, events: Sequence[tuple[float, str, str]],
                    salt: str) -> str:
    """Faults, watchdogs and interlocks on the time axis of the run.

    Parameters
    ----------
    duration_s : float
        Simulated time of the run (the axis ends there), s.
    events : sequence of (time_s, label, kind)
        ``kind`` is ``fault`` (injected), ``acted`` (a fault acting),
        ``stop`` (interlock or watchdog) or ``interrupt``.
    salt : str
        Unique in the page (:func:`to_svg`).

    Returns
    -------
    str
        SVG markup.
    """
    style = {"fault": ("v", "#9467bd"), "acted": ("o", "#f0a30a"), "stop": ("X", ERROR),
             "interrupt": ("s", "#7f7f7f")}
    with _rc():
        fig = _figure(9.0, 1.0 + 0.22 * len(events), left=0.3, top=0.12)
        ax = fig.subplots()
        ax.axhline(0, color="#bbbbbb", lw=3)
        ax.plot([0, duration_s], [0, 0], "|", color="k", ms=12)
        for k, (ts, label, kind) in enumerate(sorted(events)):
            marker, colour = style.get(kind, ("o", "k"))
            lvl = 1 + k
            ax.plot([ts, ts], [0, lvl], color=colour, lw=0.8)
            ax.plot(ts, 0, marker, color=colour, ms=7)
            ax.text(ts, lvl, f" {ts:.3f} s  {label}", va="center", fontsize=6.5, color=colour,
                    ha="left" if ts < 0.6 * max(duration_s, 1e-9) else "right")
        ax.set_ylim(-0.8, len(events) + 0.8)
        ax.set_xlim(-0.02 * max(duration_s, 1e-9), 1.02 * max(duration_s, 1e-9))
        ax.set_yticks([])
        ax.spines["left"].set_visible(False)
        ax.set_xlabel("time (s)")
        ax.grid(axis="y", visible=False)
        return to_svg(fig, salt, "faults and stops on the time axis")


def series_figure(title: str, x: np.ndarray, ys: Mapping[str, np.ndarray], xlabel: str,
                  salt: str) -> str:
    """Lines of a lab's own table of numbers (a spectrum ratio, strains …) against one axis.

    Parameters
    ----------
    title : str
        Figure title.
    x : ndarray
        The common abscissa (log scale when positive over more than a decade).
    ys : mapping
        ``{label: values}``, each as long as ``x``.
    xlabel : str
        Label of the abscissa.
    salt : str
        Unique in the page (:func:`to_svg`).

    Returns
    -------
    str
        SVG markup.
    """
    x = np.asarray(x, float)
    with _rc():
        fig = _figure(9.0, 2.4, left=0.75)
        ax = fig.subplots()
        for label, y in ys.items():
            ax.plot(x, np.asarray(y, float), lw=1.1, marker=".", ms=2.5, label=label)
        if x.size and np.all(x > 0) and x.max() > 10 * x.min():
            ax.set_xscale("log")
        ax.set_xlabel(xlabel)
        ax.set_title(title, loc="left")
        if ys:
            _legend(ax)
        return to_svg(fig, salt, title)
