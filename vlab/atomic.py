"""Atomic output files: a kill, a Ctrl-C or a full disk never leaves a truncated file.

Every file vlab writes for the user (``report.json``, ``histories.csv``/``.mat``,
``results.csv``, ``.rrd``) is first written to a temporary file in the same
folder, flushed to disk, and then renamed over the target with
:func:`os.replace` — atomic on POSIX and Windows for a rename within one
file system. A reader sees either the old complete file or the new complete
one; a failed write removes its temporary file and leaves the old file as it was.

>>> with atomic_path("out/report.json") as tmp:   # doctest: +SKIP
...     tmp.write_text("{}")
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator, Union

PathLike = Union[str, "os.PathLike[str]"]


@contextlib.contextmanager
def atomic_path(path: PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it over ``path``.

    The temporary file keeps the target's suffix (``.rrd``, ``.mat`` …) so that
    writers which look at the extension behave the same. If the body raises,
    the temporary file is removed and ``path`` is untouched.

    Parameters
    ----------
    path : str or path-like
        The file to (re)write; its folder is created when missing.

    Yields
    ------
    pathlib.Path
        Where to write the new content.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=f".tmp{target.suffix}",
                                dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _fsync(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_text(path: PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
        The file.
    text : str
        Its whole new content.
    encoding : str
        Text encoding.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding=encoding)
    return Path(path)


def write_bytes(path: PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
        The file.
    data : bytes
        Its whole new content.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def append_text(path: PathLike, text: str, header: str = "", encoding: str = "utf-8") -> Path:
    """Append ``text`` (e.g. one ``results.csv`` row) to ``path`` atomically.

    The file is copied with the new text to a temporary file that replaces it,
    so a kill leaves either the rows before or the rows after, never half a row.
    The cost is a copy of the file per append, small for a results table of
    thousands of rows.

    Parameters
    ----------
    path : str or path-like
        The file; created (starting with ``header``) when missing or empty.
    text : str
        What to append (end it with a newline for a CSV row).
    header : str
        Written first when the file does not exist yet or is empty.
    encoding : str
        Text encoding.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    target = Path(path)
    try:
        old = target.read_bytes()
    except FileNotFoundError:
        old = b""
    if not old:
        old = header.encode(encoding)
    with atomic_path(target) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(old)
            fh.write(text.encode(encoding))
    return target
