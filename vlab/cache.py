"""On-disk cache of designs identified on a virtual set-up.

A virtual identification (tens of simulated seconds) is deterministic for a
given set of parameters and a given vlab source, so its result is kept in
``$VLAB_CACHE`` (default ``~/.cache/vlab``) under a hash of the lab, the
parameters and the package's source files (any code change invalidates it). Delete the folder to start afresh; set
``VLAB_CACHE=off`` to disable it. A cache that cannot be read or written is
ignored.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
from pathlib import Path
from typing import Any, Callable

import vlab


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """A hash of every source file of the vlab package and of its specimen files."""
    h = hashlib.sha256()
    root = Path(vlab.__file__).parent
    for f in sorted([*root.rglob("*.py"), *root.glob("assets/*.xml")]):
        h.update(f.relative_to(root).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def cache_dir() -> Path | None:
    """The cache folder, or None when caching is off."""
    where = os.environ.get("VLAB_CACHE", "")
    if where.lower() in ("off", "0", "no", "false"):
        return None
    return Path(where) if where else Path.home() / ".cache" / "vlab"


def _specimen_digests(key: Any) -> tuple:
    """Content hashes of the specimen files a parameter key names (``specimen.*file``)."""
    out = []
    if isinstance(key, tuple):
        for item in key:
            if (isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str)
                    and item[0].startswith("specimen.") and isinstance(item[1], str)
                    and item[1]):
                try:
                    out.append(hashlib.sha256(Path(item[1]).read_bytes()).hexdigest())
                except OSError:
                    out.append("unreadable")
    return tuple(out)


def cached_design(kind: str, key: Any, compute: Callable[[], Any]) -> Any:
    """``compute()``, or its cached value for ``(kind, key, vlab source)``.

    Parameters
    ----------
    kind : str
        What is cached (a lab id).
    key : object
        Everything the result depends on (its ``repr`` is hashed).
    compute : callable
        Produces the value (must be picklable).
    """
    folder = cache_dir()
    if folder is None:
        return compute()
    digest = hashlib.sha256(repr((kind, key, _specimen_digests(key), source_digest())
                                 ).encode()).hexdigest()[:24]
    path = folder / f"{kind}-{digest}.pkl"
    try:
        with open(path, "rb") as fh:
            return pickle.load(fh)
    except Exception:  # noqa: BLE001 - a missing or stale cache entry is recomputed
        pass
    value = compute()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        with open(tmp, "wb") as fh:
            pickle.dump(value, fh)
        os.replace(tmp, path)
    except OSError:
        pass
    return value
