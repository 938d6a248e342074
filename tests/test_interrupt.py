"""Ctrl-C and SIGTERM during a rehearsal keep what was done (PRODUCT.md, "Faults and interruption").

A real ``vlab rehearse lehigh-9story`` runs as a subprocess; its stderr is a
pseudo-terminal so that it prints its progress bar, and the signal is sent once
the bar shows the run past 5 s of simulated time.
"""

from __future__ import annotations

import csv
import json
import os
import pty
import re
import select
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from vlab import atomic
from vlab.interrupt import STOP, stop_on_signals

#: 120 s of the preset's kind of motion (its default is 30 s) at its default's applied PGA,
#: 0.045 g (0.3 g × intensity 0.15; a --motion gets no intensity): after the signal point the
#: run still has 115 s to go, ≈ 8 s of wall time compiled, so a watcher slowed by a loaded
#: machine is not overtaken by the run's end; it completes uninterrupted (peak stroke 11 mm of
#: 250), so nothing but the signal can stop it (at 0.3 g a drift interlock would, at 8.8 s)
DURATION_S = 120.0
MOTION = f"synthetic:clough-penzien?duration={DURATION_S:g}&omega_g=15.6&zeta_g=0.6&seed=1940"
PGA_G = 0.045
SIGNAL_AT_S = 5.0


def _start(out_dir):
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "vlab", "rehearse", "lehigh-9story", "--motion",
                             MOTION, "--pga", str(PGA_G), "--duration", str(DURATION_S), "--seed",
                             "1", "--out", str(out_dir)],
                            stdout=subprocess.PIPE, stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    return proc, master


def _signal_each_when_past(runs, t_sim, timeout_s=900.0):
    """Read every run's progress bar; signal each run as soon as it passes ``t_sim`` s simulated.

    The runs are watched together: a compiled run covers 30 s in about 1.5 s of wall time
    (progress every 0.5 s), so a run left waiting while another is watched could finish its
    loop before its signal (CI saw it: exit 128 + signal, but a "completed" report).

    Parameters
    ----------
    runs : dict
        ``{signum: (out_dir, proc, master)}``.
    """
    waiting = {master: (proc, signum, "") for signum, (_, proc, master) in runs.items()}
    deadline = time.monotonic() + timeout_s
    while waiting and time.monotonic() < deadline:
        for proc, _, buf in waiting.values():
            if proc.poll() is not None:
                raise AssertionError(f"the rehearsal ended before the signal: {buf[-500:]!r}")
        ready, _, _ = select.select(list(waiting), [], [], 1.0)
        for master in ready:
            proc, signum, buf = waiting[master]
            try:
                buf += os.read(master, 4096).decode(errors="replace")
            except OSError:
                pass
            waiting[master] = (proc, signum, buf)
            shown = re.findall(r"(\d+\.\d) %", buf)
            if shown and float(shown[-1]) / 100 * DURATION_S >= t_sim:
                proc.send_signal(signum)
                del waiting[master]
    if waiting:
        raise AssertionError(f"no progress past {t_sim} s within {timeout_s} s: "
                             + "; ".join(repr(b[-300:]) for _, _, b in waiting.values()))


def _drain(proc, master):
    out, _ = proc.communicate(timeout=900)
    try:
        while select.select([master], [], [], 0.1)[0]:
            if not os.read(master, 4096):
                break
    except OSError:
        pass
    os.close(master)
    return out.decode()


@pytest.mark.slow
def test_sigint_and_sigterm_write_the_report_and_every_step_reached(tmp_path):
    runs = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        out = tmp_path / signal.Signals(signum).name
        runs[signum] = (out, *_start(out))
    try:
        _signal_each_when_past(runs, SIGNAL_AT_S)
        for signum, (out, proc, master) in runs.items():
            stdout = _drain(proc, master)
            assert proc.returncode == 128 + signum, stdout
            report = json.loads((out / "report.json").read_text())
            assert report["status"] == "interrupted"
            stop = report["interrupted"]
            assert stop["signal"] == signal.Signals(signum).name
            assert SIGNAL_AT_S <= stop["at_s"] < DURATION_S
            assert report["timing"]["simulated_s"] == pytest.approx(stop["at_s"])
            assert "interrupted by" in report["abort_reason"]
            with open(out / "histories.csv") as fh:
                rows = list(csv.reader(fh))
            t = np.array([float(r[0]) for r in rows[1:]])
            dt = report["timing"]["dt_control_s"]
            # every step up to the stop, none missing, none after it
            assert len(t) == stop["steps"]
            # histories.csv keeps 9 significant digits: every step's time to that precision
            np.testing.assert_allclose(t, dt * np.arange(1, len(t) + 1), rtol=1e-8, atol=0)
            assert t[-1] == pytest.approx(stop["at_s"])
            assert all(len(r) == len(rows[0]) for r in rows)
            assert "INTERRUPTED" in stdout
    finally:
        for _, proc, _ in runs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def test_a_signal_mid_run_stops_at_a_step_and_keeps_every_row(tmp_path):
    """In-process: SIGINT from the progress callback once the run is under way."""
    from vlab.rehearsal import rehearse
    from vlab.report import write_outputs

    def progress(frac):
        if 0 < frac < 1:
            os.kill(os.getpid(), signal.SIGINT)

    with stop_on_signals() as stop:
        r = rehearse("vrths-benchmark", duration=2.0, seed=1, progress=progress)
        write_outputs(r, tmp_path)
    assert stop.exit_status == 130
    assert r.status == "interrupted" and r.report["interrupted"]["signal"] == "SIGINT"
    n = r.report["interrupted"]["steps"]
    dt = r.report["timing"]["dt_control_s"]
    assert 0 < n < round(2.0 / dt) and r.record.n == n
    with open(tmp_path / "histories.csv") as fh:
        rows = list(csv.reader(fh))
    t = np.array([float(x[0]) for x in rows[1:]])
    # histories.csv keeps 9 significant digits: 5e-9 of absolute error from t = 1 s on
    np.testing.assert_allclose(t, dt * np.arange(1, n + 1), rtol=6e-9, atol=1e-12)
    assert json.loads((tmp_path / "report.json").read_text())["status"] == "interrupted"
    STOP.clear()


def test_stop_on_signals_turns_sigint_into_a_request_and_restores_the_handler():
    before = signal.getsignal(signal.SIGINT)
    with stop_on_signals() as stop:
        os.kill(os.getpid(), signal.SIGINT)
        deadline = time.monotonic() + 10          # the handler runs at the next bytecode check
        while not stop.requested and time.monotonic() < deadline:
            time.sleep(0.001)
        assert stop.requested and stop.exit_status == 130 and stop.signal_name == "SIGINT"
    assert signal.getsignal(signal.SIGINT) is before
    STOP.clear()


def test_atomic_write_keeps_the_old_file_when_the_writer_fails(tmp_path):
    target = tmp_path / "report.json"
    atomic.write_text(target, "old")
    with pytest.raises(RuntimeError):
        with atomic.atomic_path(target) as tmp:
            tmp.write_text("half a new fi")
            raise RuntimeError("killed")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["report.json"]
    atomic.append_text(tmp_path / "results.csv", "1,2\n", header="a,b\n")
    atomic.append_text(tmp_path / "results.csv", "3,4\n", header="a,b\n")
    assert (tmp_path / "results.csv").read_text() == "a,b\n1,2\n3,4\n"
