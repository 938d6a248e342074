"""Child processes that never outlive the vlab process that started them.

Every long-lived child vlab starts — the rerun web viewer, the local worker
processes of a sweep, the Dask scheduler and workers of
:class:`vlab.cluster.LoopbackCluster` — asks the kernel, as soon as it is
forked, to be sent a signal when its parent dies (Linux
``prctl(PR_SET_PDEATHSIG)``), so that even a ``kill -9`` of vlab leaves no
orphan behind. A parent that died between the fork and the request is
caught by comparing the parent pid. Elsewhere (macOS, Windows) this is a
no-op: the children are then stopped by vlab's own clean-up only.
``VLAB_NO_PDEATHSIG=1`` in the environment turns the request off (children
then outlive a killed vlab, as before issue 30): it exists to show that the
tests of ``tests/test_children.py`` fail without it.

The death signal is tied to the *thread* that forked the child: start such
children from a thread that lives as long as they should (vlab starts them
from the main thread).
"""

from __future__ import annotations

import os
import signal
import sys
from typing import Callable, Optional

__all__ = ["die_with_parent", "preexec_die_with_parent"]

PR_SET_PDEATHSIG = 1

_libc = None
if sys.platform.startswith("linux"):
    try:
        import ctypes
        import ctypes.util
        _libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    except (OSError, AttributeError):  # pragma: no cover - no libc to call
        _libc = None


def die_with_parent(parent_pid: Optional[int] = None, sig: int = signal.SIGTERM) -> bool:
    """Ask the kernel to send this process ``sig`` when its parent dies (Linux only).

    Parameters
    ----------
    parent_pid : int, optional
        The pid of the parent as the parent saw it before the fork; when the
        current parent differs (it died already, the child was adopted), the
        signal is sent at once.
    sig : int
        The signal (SIGTERM lets the child clean up; SIGKILL cannot be caught).

    Returns
    -------
    bool
        True when the request was made (Linux), False where it is not available.
    """
    if _libc is None or os.environ.get("VLAB_NO_PDEATHSIG"):
        return False
    if _libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:  # pragma: no cover
        return False
    if parent_pid is not None and os.getppid() != parent_pid:
        os.kill(os.getpid(), int(sig))
    return True


def preexec_die_with_parent(sig: int = signal.SIGTERM,
                            also: Optional[Callable[[], None]] = None) -> Callable[[], None]:
    """A ``preexec_fn`` for :class:`subprocess.Popen` whose child dies with this process.

    Parameters
    ----------
    sig : int
        The signal the child receives when this process dies.
    also : callable, optional
        Something more to do in the child before ``exec``.

    Returns
    -------
    callable
        To pass as ``preexec_fn`` (it runs in the child, between fork and exec).
    """
    parent = os.getpid()

    def pre() -> None:
        die_with_parent(parent, sig)
        if also is not None:
            also()
    return pre
