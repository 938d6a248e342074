"""Scripts never hang and no child outlives vlab (issue 30).

* ``vlab rehearse --live web`` with stdin not a terminal returns after the run, with its
  recording, and stops its web viewer;
* a ``vlab`` killed outright (SIGKILL) leaves no child behind: the rerun web viewer of
  ``vlab view --web``, the local worker processes of ``vlab sweep --workers 2``, the Dask
  scheduler and worker of a :class:`vlab.cluster.LoopbackCluster`.

Everything listens on 127.0.0.1 only. Each test waits on what the process shows (a line on
stdout, children in /proc), never on a fixed sleep, and kills what it started.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from vlab.live import _listening

ROOT = Path(__file__).resolve().parents[1]
LINUX = sys.platform.startswith("linux")
pytestmark = pytest.mark.skipif(not LINUX, reason="the kernel's parent-death signal is Linux's")


def _env():
    return {**os.environ, "MPLBACKEND": "Agg",
            "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


def _vlab(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "vlab", *args], env=_env(), **kw)


def _children(pid: int) -> set[int]:
    out: set[int] = set()
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/children") as fh:
                out.update(int(x) for x in fh.read().split())
    except (FileNotFoundError, ProcessLookupError):
        pass
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            state = fh.read().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")          # a zombie waits for its (new) parent to reap it


def _wait_until(cond, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = cond()
        if got:
            return got
        time.sleep(0.05)
    raise AssertionError(f"{what} within {timeout_s:g} s")


def _kill_all(pids):
    for pid in pids:
        if _alive(pid):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


def _stop(proc):
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=60)


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    """``vlab rehearse --live web --duration 3 --record FILE < /dev/null``, timed."""
    d = tmp_path_factory.mktemp("live")
    rrd = d / "live.rrd"
    t0 = time.monotonic()
    proc = _vlab("rehearse", "--live", "web", "--duration", "3", "--record", str(rrd),
                 stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                 text=True, cwd=d)
    try:
        # it returns, not "fast": the limit only catches a hang (before this change it served
        # until Ctrl-C). A fresh cache (any source change) first identifies the compensator:
        # ~50 s of the wall time on a busy 2-core machine, ~10 s warm.
        out, err = proc.communicate(timeout=300)
    finally:
        _stop(proc)
    return proc.returncode, out, err, rrd, time.monotonic() - t0


def test_live_web_returns_after_the_run_when_stdin_is_not_a_terminal(live_run):
    rc, out, err, rrd, wall = live_run
    assert rc == 0, err
    assert "Traceback" not in err
    assert "the web viewer stops" in out and "keeps serving" not in out
    url = next(line for line in out.splitlines() if "http://127.0.0.1:" in line)
    port = int(url.split("http://127.0.0.1:", 1)[1].split("/", 1)[0])
    assert not _listening(port)                          # the viewer went with it
    pytest.importorskip("rerun")
    from rerun.chunk import RrdReader
    chunks = list(RrdReader(rrd).stream().to_chunks())
    assert rrd.stat().st_size > 0 and len(chunks) > 10
    print(f"--live web < /dev/null: exit {rc} after {wall:.1f} s, {rrd.stat().st_size} B "
          f"recording, {len(chunks)} chunks")

def test_keep_serving_keeps_the_viewer_up_until_ctrl_c(tmp_path):
    """``--keep-serving`` with stdin not a terminal: the viewer stays up; Ctrl-C ends it, exit 0."""
    # SIGINT at its default, as from a terminal (a test run in the background of a
    # non-interactive shell ignores SIGINT, and its children would inherit that)
    proc = subprocess.Popen(
        [sys.executable, "-m", "vlab", "rehearse", "--live", "web", "--keep-serving",
         "--duration", "0.5"], env=_env(), cwd=tmp_path, stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        first = proc.stdout.readline()
        assert "http://127.0.0.1:" in first, first
        port = int(first.split("http://127.0.0.1:", 1)[1].split("/", 1)[0])
        line = ""
        while "the run is over" not in line:           # the report, then this line
            line = proc.stdout.readline()
            assert line, proc.stderr.read()
        assert "keeps serving" in line
        assert proc.poll() is None and _listening(port)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 0
        _wait_until(lambda: not _listening(port), 30, "the viewer's port is still served")
    finally:
        _stop(proc)



def test_keep_serving_and_live_exit_are_checked(capsys):
    from vlab import cli
    assert cli.main(["rehearse", "--live", "web", "--keep-serving", "--live-exit"]) == 2
    assert "give one" in capsys.readouterr().err
    assert cli.main(["rehearse", "--keep-serving"]) == 2
    assert "--live web" in capsys.readouterr().err


def test_sigkilled_vlab_view_web_leaves_no_viewer(live_run):
    rrd = live_run[3]
    proc = _vlab("view", str(rrd), "--web", stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                 stderr=subprocess.DEVNULL, text=True)
    kids: set[int] = set()
    try:
        line = proc.stdout.readline()
        assert "http://127.0.0.1:" in line, line
        port = int(line.split("http://127.0.0.1:", 1)[1].split("/", 1)[0])
        kids = _wait_until(lambda: _children(proc.pid), 30, "no viewer process")
        assert _listening(port)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        _wait_until(lambda: not any(_alive(k) for k in kids), 30, "the viewer outlived vlab")
        _wait_until(lambda: not _listening(port), 30, "the viewer's port is still served")
    finally:
        _stop(proc)
        _kill_all(kids)


def test_sigkilled_sweep_leaves_no_worker_process(tmp_path):
    proc = _vlab("sweep", "berkeley-insulator", "--grid", "support.frequency_hz=3,4,5,6,7,8",
                 "--duration", "20", "--compensator", "none", "--workers", "2",
                 "--motion", "synthetic:kanai-tajimi?duration=20&seed=1",
                 "--out", str(tmp_path / "s"), stdin=subprocess.DEVNULL,
                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kids: set[int] = set()
    try:
        kids = _wait_until(lambda: (lambda c: c if len(c) >= 2 else None)(_children(proc.pid)),
                           120, "the sweep started no two workers")
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        _wait_until(lambda: not any(_alive(k) for k in kids), 30,
                    "a sweep worker outlived vlab")
    finally:
        _stop(proc)
        _kill_all(kids)


CLUSTER = """
import sys
from vlab.cluster import LoopbackCluster
c = LoopbackCluster(n_workers=1)
c.start()
print(c._scheduler.pid, *(p.pid for p in c.workers.values()), flush=True)
sys.stdin.read()
"""


def test_sigkilled_owner_of_a_loopback_cluster_leaves_no_dask_process():
    pytest.importorskip("distributed")
    proc = subprocess.Popen([sys.executable, "-c", CLUSTER], env=_env(), text=True,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL)
    pids: list[int] = []
    try:
        line = proc.stdout.readline()
        pids = [int(x) for x in line.split()]
        assert len(pids) == 2 and all(_alive(p) for p in pids), line
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        _wait_until(lambda: not any(_alive(p) for p in pids), 60,
                    "the dask scheduler or worker outlived its owner")
    finally:
        _stop(proc)
        _kill_all(pids)
