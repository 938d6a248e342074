"""Readers of recorded ground motions: PEER ``.AT2`` files and two-column CSV.

Both return a :class:`~vlab.motion.record.Motion` in m/s². Every problem with
the file raises :class:`~vlab.errors.InputError` with one line that names the
file, the line where useful, the bad value and what was expected.
"""

from __future__ import annotations

import os
import re

import numpy as np

from vlab.errors import InputError
from vlab.motion.record import G, Motion

__all__ = ["read_at2", "read_csv"]

_FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?"
_FLOAT_RUN = re.compile(_FLOAT)
_NPTS_EQ = re.compile(r"NPTS\s*=\s*(\S+?)\s*(?:[,;]|\s|$)", re.IGNORECASE)
_DT_EQ = re.compile(r"\bDT\s*=\s*(\S+?)\s*(?:[,;]|\s|SEC|$)", re.IGNORECASE)
_NUMBERS_FIRST = re.compile(r"^\s*(\S+)\s*,?\s+(\S+?)\s*,?\s+NPTS\s*,?\s*DT\b", re.IGNORECASE)
_HEADER_LINES = 4          # title, event/station/component, units, NPTS/DT
_SEARCH_LINES = 10         # how far a misplaced NPTS/DT line is still found
_SHOW = 40                 # longest bad value quoted in a message


def _show(text: str) -> str:
    """A bad value quoted for a one-line message."""
    text = text.strip()
    if len(text) > _SHOW:
        text = text[: _SHOW - 1] + "…"
    return repr(text)


def _read_lines(path, what: str) -> list[str]:
    """The file's lines without line endings (CRLF, LF or CR), or InputError."""
    p = os.fspath(path)
    if not os.path.exists(p):
        raise InputError(f"{what} {p!r}: no such file")
    if os.path.isdir(p):
        raise InputError(f"{what} {p!r}: is a directory, expected a file")
    try:
        from vlab.bounds import check_file_size
        check_file_size(p, what)
        with open(p, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise InputError(f"{what} {p!r}: cannot be read ({exc.strerror})") from None
    text = raw.decode("latin-1")
    lines = text.splitlines()
    if not any(line.strip() for line in lines):
        raise InputError(f"{what} {p!r}: the file is empty; expected a ground-motion record")
    return lines


def _to_float(token: str) -> float:
    return float(token.replace("D", "E").replace("d", "e"))


def _parse_number(token: str, path: str, lineno: int, what: str, expected: str) -> float:
    try:
        x = _to_float(token)
    except ValueError:
        raise InputError(f"{path}: line {lineno}: {what} {_show(token)} is not a number; "
                         f"expected {expected}") from None
    return x


def _at2_header(lines: list[str], path: str):
    """(npts, dt, index of the first data line, scale to m/s²) from the header."""
    idx = None
    for i, line in enumerate(lines[:_SEARCH_LINES]):
        if re.search(r"\bNPTS\b", line, re.IGNORECASE):
            idx = i
            break
    if idx is None:
        n = min(len(lines), _HEADER_LINES)
        raise InputError(
            f"{path}: no 'NPTS=..., DT=... SEC' line in the header (line {n} reads "
            f"{_show(lines[n - 1])}); expected a PEER .AT2 file with a 4-line header")
    line, lineno = lines[idx], idx + 1
    m = _NUMBERS_FIRST.match(line)
    if m:
        npts_tok, dt_tok = m.group(1), m.group(2)
    else:
        mn, md = _NPTS_EQ.search(line), _DT_EQ.search(line)
        if mn is None or md is None:
            missing = "NPTS" if mn is None else "DT"
            raise InputError(
                f"{path}: line {lineno}: no {missing} value in {_show(line)}; expected "
                f"'NPTS= 5372, DT= .0100 SEC' or '3930 0.00500 NPTS, DT'")
        npts_tok, dt_tok = mn.group(1), md.group(1)
    npts_tok, dt_tok = npts_tok.strip(",;"), dt_tok.strip(",;")
    try:
        npts_f = float(npts_tok)
    except ValueError:
        raise InputError(f"{path}: line {lineno}: NPTS {_show(npts_tok)} is not a number; "
                         f"expected a whole number of samples > 0") from None
    if not np.isfinite(npts_f) or npts_f != int(npts_f) or npts_f <= 0:
        raise InputError(f"{path}: line {lineno}: NPTS {_show(npts_tok)}: expected a whole "
                         f"number of samples > 0")
    dt = _parse_number(dt_tok, path, lineno, "DT", "the time step in s, > 0")
    if not np.isfinite(dt) or dt <= 0.0:
        raise InputError(f"{path}: line {lineno}: DT {_show(dt_tok)} s: expected a time step > 0 s")
    # units: PEER acceleration files are in g; refuse velocity/displacement files
    header = " ".join(lines[:idx]).upper()
    if re.search(r"\b(VELOCITY|DISPLACEMENT)\b", header) and "ACCELERATION" not in header:
        kind = "velocity" if "VELOCITY" in header else "displacement"
        raise InputError(f"{path}: the header describes a {kind} time series; "
                         f"expected an acceleration record (.AT2, units of g)")
    scale = G
    if re.search(r"UNITS OF\s+(CM/S(EC)?(/S(EC)?|\^?2|\*\*2|2)|GALS?)\b", header):
        scale = 0.01
    return int(npts_f), dt, idx + 1, scale


def _values(lines: list[str], first: int, path: str) -> np.ndarray:
    """Every number on lines[first:], with line-located errors for bad tokens."""
    body = lines[first:]
    try:
        vals = np.array(" ".join(body).replace("D", "E").replace("d", "e").split(), dtype=float)
    except ValueError:
        vals = None
    if vals is not None and np.all(np.isfinite(vals)):
        return vals
    out: list[float] = []
    for j, line in enumerate(body):
        lineno = first + j + 1
        for token in line.split():
            try:
                x = _to_float(token)
            except ValueError:
                # fixed-width fields that touch (e.g. "0.1E-01-0.2E-01")
                parts = _FLOAT_RUN.findall(token)
                if (not parts or "".join(parts) != token
                        or not all(re.search(r"[EeDd]", q) for q in parts)):
                    raise InputError(
                        f"{path}: line {lineno}: {_show(token)} is not a number; expected "
                        f"acceleration values (g), e.g. '-.1234567E-02'") from None
                out.extend(_to_float(p) for p in parts)
                continue
            if not np.isfinite(x):
                raise InputError(f"{path}: line {lineno}: value {_show(token)}: expected a "
                                 f"finite acceleration (g)")
            out.append(x)
    return np.array(out, dtype=float)


def read_at2(path) -> Motion:
    """Read a PEER ``.AT2`` acceleration record.

    Parameters
    ----------
    path : str or os.PathLike
        The file. Accepted layouts: a 4-line header (title; event, date,
        station, component; ``ACCELERATION TIME SERIES IN UNITS OF G``;
        the NPTS/DT line) where the last line is the NGA-West2 form
        ``NPTS=   5372, DT=   .0100 SEC,``, the older PEER form
        ``NPTS=  4000, DT= .01000 SEC`` or the numbers-first form
        ``3930 0.00500 NPTS, DT``; then the values in g, five per line in
        E15.7 (any whitespace-separated numbers are accepted), the last line
        partial. LF, CRLF or CR line endings.

    Returns
    -------
    Motion
        Named after the file stem, acceleration in m/s².

    Raises
    ------
    InputError
        For a missing or empty file, a missing or malformed NPTS/DT line, a
        DT ≤ 0, a value that is not a number, or a number of values that does
        not match NPTS.
    """
    p = os.fspath(path)
    lines = _read_lines(p, "PEER .AT2 file")
    npts, dt, first, scale = _at2_header(lines, p)
    vals = _values(lines, first, p)
    if vals.size != npts:
        raise InputError(
            f"{p}: the header (line {first}) says NPTS={npts} but {vals.size} values follow; "
            f"expected exactly NPTS acceleration values")
    name = os.path.splitext(os.path.basename(p))[0]
    return Motion(name, dt, vals * scale)


def read_csv(path) -> Motion:
    """Read a two-column ground-motion file: time (s), acceleration (g).

    Parameters
    ----------
    path : str or os.PathLike
        The file (.csv or .txt). Columns separated by a comma, a semicolon or
        whitespace. An optional header line (any line of text before the
        first numeric row) and lines starting with ``#`` are skipped, as are
        blank lines.

    Returns
    -------
    Motion
        Named after the file stem, acceleration in m/s². The first time is
        taken as t = 0 (a record whose time column starts at t0 ≠ 0 is
        shifted to start at 0).

    Raises
    ------
    InputError
        For a missing or empty file, a row without exactly two numbers, fewer
        than two rows, a time that does not increase, or a time column that
        is not uniformly spaced: every time must lie within
        ``1e-6·|t_end| + 1e-3·dt`` of ``t0 + k·dt`` (the second term allows
        time columns rounded when they were printed). Non-uniform records are
        not resampled: resample them before, with a method you choose.
    """
    p = os.fspath(path)
    lines = _read_lines(p, "CSV motion file")
    times: list[float] = []
    accs: list[float] = []
    linenos: list[int] = []
    seen_header = False
    for i, line in enumerate(lines):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        tokens = [t for t in re.split(r"[,;\s]+", s) if t]
        try:
            nums = [float(t) for t in tokens]
        except ValueError:
            nums = None
        if nums is None:
            if not times and not seen_header:
                seen_header = True          # one header line before the data
                continue
            bad = next(t for t in tokens if not _is_float(t))
            raise InputError(f"{p}: line {i + 1}: {_show(bad)} is not a number; expected "
                             f"two columns: time (s), acceleration (g)")
        if len(nums) != 2:
            raise InputError(f"{p}: line {i + 1}: found {len(nums)} columns in {_show(s)}; "
                             f"expected two columns: time (s), acceleration (g)")
        if not all(np.isfinite(nums)):
            raise InputError(f"{p}: line {i + 1}: {_show(s)} holds a non-finite value; "
                             f"expected finite time (s) and acceleration (g)")
        times.append(nums[0])
        accs.append(nums[1])
        linenos.append(i + 1)
    if len(times) < 2:
        raise InputError(f"{p}: found {len(times)} data rows; expected at least two rows of "
                         f"time (s), acceleration (g)")
    t = np.array(times)
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0.0)
    if bad.size:
        k = bad[0] + 1
        raise InputError(f"{p}: line {linenos[k]}: time {times[k]!r} s does not increase "
                         f"(previous row {times[k - 1]!r} s); expected strictly increasing times")
    dt = (t[-1] - t[0]) / (t.size - 1)
    dev = np.abs(t - (t[0] + np.arange(t.size) * dt))
    tol = 1e-6 * max(abs(t[-1]), abs(t[0])) + 1e-3 * dt
    if np.max(dev) > tol:
        # point at the step that differs most from the typical one (a gap, a repeat)
        j = int(np.argmax(np.abs(step - np.median(step)))) + 1
        raise InputError(
            f"{p}: line {linenos[j]}: time {times[j]!r} s breaks the uniform step "
            f"(step here {step[j - 1]:.6g} s, typical {np.median(step):.6g} s); expected "
            f"uniformly spaced times")
    name = os.path.splitext(os.path.basename(p))[0]
    return Motion(name, float(dt), np.array(accs) * G)


def _is_float(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True
