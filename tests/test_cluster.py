"""Sweeps on a Dask cluster, lost workers, interruption and --resume (issue 14).

A ``dask scheduler`` and two ``dask worker`` processes (one thread each, no
nanny, loopback only) are started by the ``cluster`` fixture and always
stopped. The reference is the same 6-case Berkeley sweep run in local
processes; "identical" means every column of ``results.csv`` equal as text,
except the three that time the run (``wall_s``, ``real_time_factor``,
``case_wall_s``), which differ between any two runs of the same case.
"""

import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest

from vlab.cases import Progress, format_progress, run_cases
from vlab.cli import main
from vlab.cluster import LoopbackCluster, check_address, connect
from vlab.errors import InputError
from vlab.sweep import run_sweep

from tests import sweep_results
from tests.sweep_results import table

LAB = "berkeley-insulator"
GRID = {"support.damping_ratio": ["0.01", "0.05"], "support.frequency_hz": ["3", "5", "8"]}
# with sensor noise (the seed matters); no compensator: its identification would cost more
# than the short case itself
# than the short case itself; a Kanai-Tajimi record (the default IEEE 693 one takes seconds to
# synthesise)
MOTION = "synthetic:kanai-tajimi?duration=2&seed=1"
SETTINGS = dict(motion=MOTION, duration=1.0, seed=1, compensator="none")
CLI_GRID = [f"--grid={k}={','.join(v)}" for k, v in GRID.items()]


def values(path):
    """{case: {column: text}} without the timing columns."""
    return sweep_results.values(path, len(GRID))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The sweep in two local processes: the values every other run must equal."""
    out = tmp_path_factory.mktemp("local")
    rows = run_sweep(LAB, GRID, workers=2, out_dir=out, **SETTINGS)
    assert len(rows) == 6 and all(r["status"] == "completed" for r in rows)
    return values(out / "results.csv")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A loopback dask scheduler and two workers, stopped whatever happens."""
    with LoopbackCluster(n_workers=2, directory=tmp_path_factory.mktemp("dask")) as c:
        yield c


# ---------------------------------------------------------------------------
# The engine, with cheap cases
# ---------------------------------------------------------------------------
def test_progress_line_and_eta():
    p = Progress(total=36, done=12, running=2, failed=1, elapsed_s=65.0)
    assert p.eta_s == pytest.approx(65.0 / 12 * 24)
    assert format_progress(p) == "12/36 done, 2 running, 1 failed  1 min 05 s  ETA 2 min 10 s"
    assert Progress(3, 0, 1, 0, 4.0).eta_s is None
    assert format_progress(Progress(3, 3, 0, 0, 4.0)).endswith("done")


@pytest.mark.parametrize("workers", [1, 2])
def test_local_cases_failing_case_is_an_outcome(workers):
    seen = []
    out = run_cases(math.sqrt, [4.0, -1.0, 9.0], workers=workers, on_done=seen.append)
    assert [o.value for o in out] == [2.0, None, 3.0]
    assert out[1].error == "ValueError: math domain error" and out[0].ok and not out[1].ok
    assert sorted(o.index for o in seen) == [0, 1, 2]


def test_ctrl_c_stops_the_local_worker_processes():
    import multiprocessing
    seen = []

    def ctrl_c_once_both_run(p):
        seen.append(p)
        if p.running == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_cases(time.sleep, [600.0] * 4, workers=2, progress=ctrl_c_once_both_run)
    assert seen[-1].running == 2 and seen[-1].done == 0
    # the running cases are stopped, not awaited: the workers go within a minute (a terminated
    # process is reaped when the machine gets to it), ten minutes before their cases would end
    deadline = time.monotonic() + 60
    while multiprocessing.active_children() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert multiprocessing.active_children() == []


def test_scheduler_address_is_checked():
    for bad in ("localhost", "tcp://host", "http://a:1", "tcp://a:99999", ""):
        with pytest.raises(InputError, match="expected tcp://HOST:PORT"):
            check_address(bad)
    assert check_address("tcp://127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    with pytest.raises(InputError, match="expected tcp://HOST:PORT"):
        run_sweep(LAB, GRID, scheduler="127.0.0.1:8786", **SETTINGS)


def test_no_scheduler_there_is_a_one_line_error():
    import socket
    with socket.socket() as s:                  # a free port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(InputError, match="no Dask scheduler answered"):
        connect(f"tcp://127.0.0.1:{port}", timeout_s=1.0)


@pytest.mark.slow
def test_cluster_cases_failing_case_is_an_outcome(cluster):
    seen = []
    out = run_cases(math.sqrt, [4.0, -1.0, 9.0], scheduler=cluster.address,
                    progress=seen.append)
    assert [o.value for o in out] == [2.0, None, 3.0]
    assert out[1].error == "ValueError: math domain error"
    assert seen[-1] == Progress(3, 3, 0, 1, seen[-1].elapsed_s)


# ---------------------------------------------------------------------------
# A failing case in a sweep; the exit status counts the failures
# ---------------------------------------------------------------------------
@pytest.mark.slow
def test_failing_case_is_a_row_and_the_exit_status_counts_it(tmp_path, monkeypatch, capsys):
    import vlab.sweep as sweep
    real = sweep._run_case

    def flaky(lab, case, *args):
        if case["support.frequency_hz"] == 5.0:
            raise RuntimeError("worker out of memory")
        return real(lab, case, *args)

    monkeypatch.setattr(sweep, "_run_case", flaky)
    argv = ["sweep", LAB, "--grid", "support.frequency_hz=3,5", "--duration", "0.2",
            "--seed", "1", "--compensator", "none", "--motion", MOTION, "--workers", "1",
            "--out", str(tmp_path)]
    assert main(argv) == 11                          # 10 + 1 failed case
    head, body = table(tmp_path / "results.csv")
    st = {r[0]: (r[head.index("status")], r[head.index("abort_reason")]) for r in body}
    assert st == {"3": ("completed", ""), "5": ("error", "RuntimeError: worker out of memory")}
    assert json.loads((tmp_path / "sweep.json").read_text())["failed"] == 1
    assert "1 of 2 cases completed" in capsys.readouterr().out
    monkeypatch.setattr(sweep, "_run_case", real)    # the cause is gone
    before = (tmp_path / "results.csv").read_text()
    assert main(argv + ["--resume"]) == 11           # --resume alone keeps the error row …
    assert (tmp_path / "results.csv").read_text() == before
    meta = json.loads((tmp_path / "sweep.json").read_text())
    assert (meta["ran"], meta["resumed"], meta["failed"]) == (0, 2, 1)   # … and reruns nothing
    assert main(argv + ["--resume", "--retry-failed"]) == 0
    head, body = table(tmp_path / "results.csv")
    assert [r[0] for r in body] == ["3", "5"]
    assert all(r[head.index("status")] == "completed" for r in body)
    meta = json.loads((tmp_path / "sweep.json").read_text())
    assert (meta["ran"], meta["resumed"], meta["failed"]) == (1, 1, 0)


def test_resume_refuses_another_sweep(tmp_path):
    run_sweep(LAB, {"support.frequency_hz": [3]}, workers=1, out_dir=tmp_path, duration=0.2,
              seed=1, compensator="none", motion=MOTION)
    with pytest.raises(InputError, match="seed is 2 now but 1"):
        run_sweep(LAB, {"support.frequency_hz": [3, 5]}, workers=1, out_dir=tmp_path,
                  duration=0.2, seed=2, compensator="none", motion=MOTION, resume=True)
    with pytest.raises(InputError, match="grid_keys"):
        run_sweep(LAB, {"support.damping_ratio": [0.01]}, workers=1, out_dir=tmp_path,
                  duration=0.2, seed=1, compensator="none", motion=MOTION, resume=True)


# ---------------------------------------------------------------------------
# Must show: local = cluster = cluster with a lost worker; interrupt + --resume
# ---------------------------------------------------------------------------
@pytest.mark.slow
def test_cluster_sweep_equals_local(cluster, reference, tmp_path):
    rows = run_sweep(LAB, GRID, out_dir=tmp_path, scheduler=cluster.address, **SETTINGS)
    assert len(rows) == 6
    assert values(tmp_path / "results.csv") == reference
    meta = json.loads((tmp_path / "sweep.json").read_text())
    assert meta["scheduler"] == cluster.address and meta["status"] == "finished"


@pytest.mark.slow
def test_interrupted_cluster_sweep_resumes_on_the_cluster(cluster, reference, tmp_path):
    def ctrl_c_after_two(p):
        if p.done >= 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(LAB, GRID, out_dir=tmp_path, scheduler=cluster.address,
                  progress=ctrl_c_after_two, **SETTINGS)
    kept = values(tmp_path / "results.csv")
    assert len(kept) == 2 and all(reference[c] == v for c, v in kept.items())
    assert json.loads((tmp_path / "sweep.json").read_text())["status"] == "interrupted"
    run_sweep(LAB, GRID, out_dir=tmp_path, scheduler=cluster.address, resume=True, **SETTINGS)
    assert values(tmp_path / "results.csv") == reference
    meta = json.loads((tmp_path / "sweep.json").read_text())
    assert (meta["resumed"], meta["ran"]) == (2, 4)


@pytest.mark.slow
def test_interrupted_sweep_keeps_its_rows_and_resume_completes_it(reference, tmp_path):
    """Ctrl-C (SIGINT) to a running `vlab sweep`, then `--resume` of the same folder."""
    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "vlab", "sweep", LAB, *CLI_GRID, "--duration", "1.0",
           "--seed", "1", "--compensator", "none", "--motion", MOTION, "--workers", "1",
           "--out", str(out)]
    # SIGINT at its default, as from a terminal (a test run started in the background of a
    # non-interactive shell ignores SIGINT, and its children would inherit that). Niced: on a
    # loaded machine this watcher gets the CPU before the sweep, so the sweep cannot run its
    # last four cases (≈ 1.2 s unloaded) between the second row and the signal
    def child_setup():
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.nice(10)

    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "MPLBACKEND": "Agg"}, preexec_fn=child_setup)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "results.csv").exists() and len(table(out / "results.csv")[1]) >= 2:
                break
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err.decode()
    assert b"--resume" in err and b"Traceback" not in err
    kept = values(out / "results.csv")
    assert 2 <= len(kept) < 6
    assert all(reference[c] == v for c, v in kept.items())          # finished rows are whole
    assert json.loads((out / "sweep.json").read_text())["status"] == "interrupted"
    rows = run_sweep(LAB, GRID, workers=1, out_dir=out, resume=True, **SETTINGS)
    assert len(rows) == 6
    assert values(out / "results.csv") == reference                # none lost, none doubled
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["resumed"] == len(kept) and meta["ran"] == 6 - len(kept)


@pytest.mark.slow
def test_a_lost_worker_loses_no_case(cluster, reference, tmp_path):
    """SIGKILL one of the two workers while both run a case: its case runs on the other."""
    killed = []

    def kill_when_both_busy(p):
        if not killed and p.done >= 1 and p.running == 2:
            cluster.kill_worker("w2")
            killed.append(p.done)

    try:
        rows = run_sweep(LAB, GRID, out_dir=tmp_path, scheduler=cluster.address,
                         progress=kill_when_both_busy, **SETTINGS)
    finally:
        if cluster.alive_workers() != ["w1", "w2"]:
            cluster.add_worker(f"w{len(cluster.workers) + 1}")   # leave two for other tests
    assert killed and killed[0] < 6, "w2 was never killed while it ran a case"
    assert len(rows) == 6
    assert all(r["status"] == "completed" for r in rows), \
        [(r["status"], r["abort_reason"]) for r in rows]
    assert values(tmp_path / "results.csv") == reference


class _FakeFuture:
    """A Dask future as ``_run_on_dask`` sees it: done at once, its callback called at once."""

    def __init__(self, key, outcome):
        self.key, self.status, self._outcome = key, "finished", outcome

    def add_done_callback(self, callback):
        callback(self)

    def result(self):
        assert self.status == "finished", self.status
        return self._outcome


class _FakeClient:
    status = "running"

    def __init__(self):
        self.futures = []

    def submit(self, call, fn, case, key, retries):
        self.futures.append(_FakeFuture(key, call(fn, case)))
        return self.futures[-1]

    def processing(self):
        return {}

    def nthreads(self):
        return {}


def test_a_result_lost_while_its_batch_is_read_is_waited_for(monkeypatch):
    """Two cases end in one batch; finishing the first kills the worker that holds the second's
    result (its future turns "lost"): the second is not reported as cancelled, but taken once
    Dask has computed it again. (CI saw it once, SIGKILLing a worker from a progress callback.)"""
    from vlab import cases
    monkeypatch.setattr(cases, "REFRESH_S", 0.01)
    client = _FakeClient()
    got, lost = {}, []

    def finish(i, value, error, running):
        got[i] = (value, error)
        if not lost:                                    # the worker with the other result dies
            lost.append(client.futures[1 - i])          # submitted in the cases' order
            lost[0].status = "lost"

    def tell(running):
        if lost and lost[0].status == "lost":           # … and Dask computes it again
            lost[0].status = "finished"

    cases._run_on_dask(client, lambda c: c * 10, [1, 2], finish, tell, "t")
    assert got == {0: (10, None), 1: (20, None)}


# ---------------------------------------------------------------------------
# The Monte Carlo of `vlab stability` on the same engine
# ---------------------------------------------------------------------------
STABILITY = dict(compensator="polynomial", n_samples=30, seed=2,
                 overrides={"actuator.model": "pure-delay", "actuator.delay_ms": 8.0})


@pytest.mark.slow
def test_stability_monte_carlo_on_the_cluster_equals_local(cluster):
    """10 time-domain draws (one case each) and 20 cheap ones (one chunk): same figures."""
    from vlab.planning import stability_lab
    local = stability_lab("vrths-benchmark", **STABILITY)
    remote = stability_lab("vrths-benchmark", scheduler=cluster.address, **STABILITY)
    assert remote == local
    mc = local["monte_carlo"]
    assert mc["n_samples"] == 30 and mc["n_expected"] == 10
    assert mc["expected_delay_ms"]["n_finite"] == 10


def test_stability_scheduler_address_is_checked(capsys):
    assert main(["stability", "vrths-benchmark", "--scheduler", "nowhere"]) == 2
    assert "expected tcp://HOST:PORT" in capsys.readouterr().err
