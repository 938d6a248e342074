"""Dask distributed clusters: connecting to one, and a loopback one on this machine.

vlab does not manage clusters: a user starts ``dask scheduler`` on one
machine and ``dask worker tcp://HOST:PORT`` on each of the others (every one
with vlab installed), and passes ``--scheduler tcp://HOST:PORT``.
:func:`connect` opens the client of :func:`vlab.cases.run_cases`.

:class:`LoopbackCluster` starts such a scheduler and workers as child
processes listening on 127.0.0.1 only — for the tests, the benchmarks, and
for trying ``--scheduler`` on one machine — and always stops them: on exit,
and (Linux) by the kernel when the process that started them is killed
(:mod:`vlab.children`).
Both need the ``cluster`` extra (``pip install 'vlab[cluster]'``).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

from vlab.errors import InputError

__all__ = ["connect", "check_address", "LoopbackCluster"]

#: seconds to wait for a scheduler to answer
CONNECT_TIMEOUT_S = 20.0

_ADDRESS = re.compile(r"^(tcp|tls)://(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")


def _need_distributed():
    try:
        import distributed
    except ImportError:
        raise InputError("--scheduler needs Dask distributed: pip install 'vlab[cluster]'") \
            from None
    return distributed


def check_address(address: str) -> str:
    """Check the form of a scheduler address.

    Parameters
    ----------
    address : str
        ``tcp://HOST:PORT`` (or ``tls://HOST:PORT``).

    Returns
    -------
    str
        The address.

    Raises
    ------
    InputError
        For any other form.
    """
    m = _ADDRESS.match(str(address).strip())
    if m is None or not 0 < int(m.group(3)) < 65536:
        raise InputError(f"--scheduler {address!r}: expected tcp://HOST:PORT, the address "
                         "'dask scheduler' prints, e.g. tcp://10.0.0.5:8786")
    return str(address).strip()


def connect(address: str, timeout_s: float = CONNECT_TIMEOUT_S):
    """A Dask client of the scheduler at ``address``.

    Parameters
    ----------
    address : str
        ``tcp://HOST:PORT``.
    timeout_s : float
        Seconds to wait for the scheduler.

    Returns
    -------
    distributed.Client
        Not set as the default client; close it when done.

    Raises
    ------
    InputError
        For a malformed address, a scheduler that does not answer, or a
        missing ``distributed``.
    """
    address = check_address(address)
    distributed = _need_distributed()
    try:
        return distributed.Client(address, timeout=f"{timeout_s}s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"--scheduler {address}: no Dask scheduler answered within "
                         f"{timeout_s:g} s ({type(exc).__name__}); start one with "
                         "'dask scheduler'") from None


def _dask_command() -> list[str]:
    exe = Path(sys.executable).with_name("dask")
    if exe.exists():
        return [str(exe)]
    found = shutil.which("dask")
    return [found] if found else [sys.executable, "-m", "dask"]


class LoopbackCluster:
    """A ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1, started and stopped here.

    Use it as a context manager::

        with LoopbackCluster(n_workers=2) as cluster:
            run_sweep(..., scheduler=cluster.address)

    Every worker runs one thread (``--nthreads 1``), without a nanny (a
    killed worker is a lost worker, not restarted) and without a dashboard,
    and imports vlab before it connects (``--preload vlab.rehearsal``); the
    scheduler's dashboard is off too.

    Parameters
    ----------
    n_workers : int
        Workers started with the scheduler.
    directory : str or Path, optional
        Scratch folder (scheduler file, logs, worker spill); a temporary one
        by default, removed on :meth:`stop`.
    """

    def __init__(self, n_workers: int = 2, directory=None):
        _need_distributed()
        self.n_workers = int(n_workers)
        self._own_dir = directory is None
        self.directory = Path(tempfile.mkdtemp(prefix="vlab-dask-") if directory is None
                              else directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.scheduler_file = self.directory / "scheduler.json"
        self.address: Optional[str] = None
        self._scheduler: Optional[subprocess.Popen] = None
        self.workers: dict[str, subprocess.Popen] = {}
        self._logs: list = []

    def __enter__(self) -> "LoopbackCluster":
        try:
            self.start()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _spawn(self, args: list[str], log_name: str) -> subprocess.Popen:
        log = open(self.directory / log_name, "wb")
        self._logs.append(log)
        # a case whose worker died is run once more elsewhere, then it is an error row
        # (KilledWorker) rather than a worker-killer that takes the cluster down one by one
        env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1",
               "DASK_DISTRIBUTED__WORKER__DAEMON": "False",
               "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1"}
        # a process group of its own: a Ctrl-C at the terminal reaches the client, not the
        # cluster; the same session (so the same CPU-scheduler autogroup) as the caller, so
        # that timings compare with local runs
        group = ({"process_group": 0} if sys.version_info >= (3, 11)
                 else {"start_new_session": True})
        from vlab.children import preexec_die_with_parent
        # and it dies with this process, even one killed outright: by SIGKILL, since a Dask
        # process's orderly SIGTERM shutdown waits on peers that are dying too (seen > 60 s)
        return subprocess.Popen(_dask_command() + args, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=env,
                                preexec_fn=preexec_die_with_parent(signal.SIGKILL), **group)

    def start(self, timeout_s: float = 120.0) -> None:
        """Start the scheduler and the workers; return when every worker is connected.

        Parameters
        ----------
        timeout_s : float
            Seconds to wait for them (the machine may be loaded).
        """
        self._scheduler = self._spawn(
            ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(self.scheduler_file)], "scheduler.log")
        deadline = time.monotonic() + timeout_s
        while not self.scheduler_file.exists() or not self.scheduler_file.read_text().strip():
            if self._scheduler.poll() is not None:
                raise RuntimeError("dask scheduler exited: "
                                   + (self.directory / "scheduler.log").read_text()[-2000:])
            if time.monotonic() > deadline:
                raise RuntimeError(f"dask scheduler did not start within {timeout_s:g} s")
            time.sleep(0.1)
        self.address = json.loads(self.scheduler_file.read_text())["address"]
        for k in range(self.n_workers):
            self.add_worker(f"w{k + 1}", wait=False)
        self.wait_for_workers(self.n_workers, timeout_s)

    def add_worker(self, name: str, wait: bool = True, timeout_s: float = 120.0) -> None:
        """Start one more worker (one thread, no nanny).

        Parameters
        ----------
        name : str
            Worker name (unique).
        wait : bool
            Return only when it is connected.
        timeout_s : float
            Seconds to wait for it.
        """
        self.workers[name] = self._spawn(
            ["worker", "--scheduler-file", str(self.scheduler_file), "--host", "127.0.0.1",
             "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", name,
             "--preload", "vlab.rehearsal",               # connected = ready to rehearse
             "--local-directory", str(self.directory / name)], f"{name}.log")
        if wait:
            self.wait_for_workers(len(self.alive_workers()), timeout_s)

    def alive_workers(self) -> list[str]:
        """Names of the worker processes still running."""
        return [n for n, p in self.workers.items() if p.poll() is None]

    def wait_for_workers(self, n: int, timeout_s: float = 120.0) -> None:
        """Wait until ``n`` workers are connected to the scheduler.

        Parameters
        ----------
        n : int
        timeout_s : float
        """
        client = connect(self.address)
        try:
            client.wait_for_workers(n, timeout=timeout_s)
        finally:
            client.close()

    def kill_worker(self, name: str) -> None:
        """Kill a worker at once (SIGKILL): the scheduler sees it lost, not retired.

        Parameters
        ----------
        name : str
        """
        proc = self.workers[name]
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)

    def stop(self) -> None:
        """Stop every worker and the scheduler (SIGTERM, then SIGKILL); remove a temporary folder."""
        procs = list(self.workers.values()) + ([self._scheduler] if self._scheduler else [])
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=15)
        for log in self._logs:
            log.close()
        self._logs.clear()
        if self._own_dir:
            shutil.rmtree(self.directory, ignore_errors=True)
