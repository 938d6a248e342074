"""Sweeps lose nothing (issue 30): SIGTERM keeps every finished row, --resume completes it,
error rows stay unless --retry-failed, per-case seeds, a dead worker's case runs once more.

The sweep runs as a real ``python -m vlab sweep`` subprocess (the worktree first on its
PYTHONPATH); the signal is sent as soon as results.csv holds its first row (polled, never a
fixed sleep), and the subprocess is always stopped by the test.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from vlab.cases import run_cases
from vlab.sweep import TIMING_COLUMNS, case_seed, run_sweep

from tests.sweep_results import table, values

ROOT = Path(__file__).resolve().parents[1]
LAB = "berkeley-insulator"
GRID = {"support.frequency_hz": ["3", "5", "8"]}
MOTION = "synthetic:kanai-tajimi?duration=2&seed=1"
SETTINGS = dict(motion=MOTION, duration=1.0, seed=1, compensator="none")
CLI = [LAB, "--grid", "support.frequency_hz=3,5,8", "--duration", "1.0", "--seed", "1",
       "--compensator", "none", "--motion", MOTION, "--workers", "1"]


def _env():
    return {**os.environ, "MPLBACKEND": "Agg",
            "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


def test_case_seeds_depend_on_the_seed_and_the_case_only():
    a = case_seed(1, {"x": 3.0, "y": "a"})
    assert a == case_seed(1, {"y": "a", "x": 3})                 # order and 3 == 3.0
    assert a != case_seed(2, {"x": 3.0, "y": "a"}) != case_seed(1, {"x": 5.0, "y": "a"})
    assert 0 <= a < 2 ** 63 and case_seed(None, {"x": 1}) == case_seed(0, {"x": 1})


@pytest.mark.slow
def test_sigterm_keeps_the_first_case_and_resume_completes_it(tmp_path):
    t0 = time.monotonic()
    ref_dir = tmp_path / "ref"
    ref_rows = run_sweep(LAB, GRID, workers=1, out_dir=ref_dir, **SETTINGS)
    reference = values(ref_dir / "results.csv")
    assert len(reference) == 3
    seeds = [r["seed"] for r in ref_rows]
    assert seeds == [case_seed(1, {"support.frequency_hz": float(f)}) for f in (3, 5, 8)]
    assert len(set(seeds)) == 3                                    # one seed per case
    out = tmp_path / "s"
    proc = subprocess.Popen([sys.executable, "-m", "vlab", "sweep", *CLI, "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env(),
                            cwd=tmp_path)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "results.csv").exists() and len(table(out / "results.csv")[1]) >= 1:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the sweep ended before its SIGTERM"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143, err.decode()
    assert b"--resume" in err and b"Traceback" not in err
    kept = values(out / "results.csv")
    assert 1 <= len(kept) < 3
    assert all(reference[c] == v for c, v in kept.items())        # finished rows whole, equal
    meta = json.loads((out / "sweep.json").read_text())
    assert meta["status"] == "interrupted"
    from vlab.cli import main
    assert main(["sweep", *CLI, "--out", str(out), "--resume"]) == 0
    assert values(out / "results.csv") == reference               # none lost, none doubled
    meta = json.loads((out / "sweep.json").read_text())
    assert (meta["resumed"], meta["ran"]) == (len(kept), 3 - len(kept))
    print(f"SIGTERM after {len(kept)} of 3 cases; resumed {meta['ran']}; "
          f"{time.monotonic() - t0:.1f} s in all")


# ---------------------------------------------------------------------------
# A case whose local worker process dies
# ---------------------------------------------------------------------------
def _dies_on_two(case):
    """Case 2 kills its own process, each time it runs (a tally file counts its runs)."""
    x, tally = case
    if x == 2:
        with open(tally, "a") as fh:
            fh.write("run\n")
        os.kill(os.getpid(), signal.SIGKILL)
    return x * 10


def _dies_once(case):
    """Case 2 kills its process on its first run only."""
    x, tally = case
    if x == 2 and not os.path.exists(tally):
        open(tally, "w").close()
        os.kill(os.getpid(), signal.SIGKILL)
    return x * 10


def test_a_case_whose_process_dies_twice_is_an_error_and_loses_no_other(tmp_path):
    tally = tmp_path / "tally"
    out = run_cases(_dies_on_two, [(x, str(tally)) for x in (1, 2, 3, 4)], workers=2)
    assert [o.value for o in out] == [10, None, 30, 40]
    assert out[1].error.startswith("WorkerDied: the process running this case died "
                                   "(killed by SIGKILL), and again"), out[1].error
    assert tally.read_text().count("run") == 2                     # tried, then retried once


def test_a_case_whose_process_dies_once_runs_again(tmp_path):
    out = run_cases(_dies_once, [(x, str(tmp_path / "t")) for x in (1, 2, 3)], workers=2)
    assert [o.value for o in out] == [10, 20, 30] and all(o.ok for o in out)


# ---------------------------------------------------------------------------
# The same seed and row on every path
# ---------------------------------------------------------------------------
@pytest.mark.slow
def test_a_case_has_the_same_seed_and_row_on_every_path(tmp_path):
    """This process, two local processes, a Dask worker: every row equal, the seed included;
    and a case's row is what ``rehearse`` gives with that case's values and seed."""
    t0 = time.monotonic()
    paths = {"this process": dict(workers=1), "local processes": dict(workers=2)}
    got = {}
    for name, how in paths.items():
        run_sweep(LAB, GRID, out_dir=tmp_path / name.replace(" ", "-"), **how, **SETTINGS)
        got[name] = values(tmp_path / name.replace(" ", "-") / "results.csv")
    try:
        import distributed  # noqa: F401
    except ImportError:
        pass
    else:
        from vlab.cluster import LoopbackCluster
        with LoopbackCluster(n_workers=1, directory=tmp_path / "dask") as cluster:
            run_sweep(LAB, GRID, out_dir=tmp_path / "on-dask", scheduler=cluster.address,
                      **SETTINGS)
        got["a Dask worker"] = values(tmp_path / "on-dask" / "results.csv")
    ref = got["this process"]
    for name, v in got.items():
        assert v == ref, name
    seeds = {c: int(v["seed"]) for (c,), v in ref.items()}
    assert seeds == {f: case_seed(1, {"support.frequency_hz": float(f)}) for f in ("3", "5", "8")}
    # the middle case, rehearsed alone with its seed: the same figures as its row
    from vlab.rehearsal import rehearse
    from vlab.sweep import flatten_report
    r = rehearse(LAB, motion=MOTION, duration=SETTINGS["duration"], compensator="none",
                 overrides={"support.frequency_hz": 5.0}, seed=seeds["5"])
    flat = flatten_report(r.report)
    row = ref[("5",)]
    shared = [k for k in flat if k in row and k not in TIMING_COLUMNS
              and k not in ("status", "abort_reason")]
    assert len(shared) >= 5
    assert {k: float(row[k]) for k in shared} == pytest.approx(
        {k: float(flat[k]) for k in shared}, rel=1e-9, abs=1e-12)
    print(f"{len(got)} paths, {len(ref)} cases, {len(shared)} figures of case 5 equal to "
          f"its rehearsal; {time.monotonic() - t0:.1f} s")


@pytest.mark.slow
def test_on_a_loopback_cluster_a_case_that_kills_its_worker_twice_is_an_error(tmp_path):
    """Dask: the case is run once more on another worker, then it is an error (KilledWorker);
    the other cases complete on the worker left. (``eval`` of a text: a case function every
    worker can unpickle, the test module being unknown to them.)"""
    pytest.importorskip("distributed")
    from vlab.cluster import LoopbackCluster
    kill = "__import__('os').kill(__import__('os').getpid(), 9)"
    deadline = time.monotonic() + 300

    def in_time(p):                 # called about every second: a hang fails, it does not hang
        assert time.monotonic() < deadline, f"still {p.total - p.done} cases after 300 s"
    with LoopbackCluster(n_workers=3, directory=tmp_path / "dask") as cluster:
        out = run_cases(eval, ["1 + 1", kill, "2 + 2"], scheduler=cluster.address,
                        progress=in_time)
        alive = cluster.alive_workers()
    assert [o.value for o in out] == [2, None, 4]
    assert out[1].error.startswith("KilledWorker"), out[1].error
    assert len(alive) == 1                      # it took two workers with it, no more
