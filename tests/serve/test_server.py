"""``vlab serve`` over a real socket: refused handshakes, dead and silent clients, interlocks,
signals, random bytes."""

import json
import signal
import struct
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from tests.serve.conftest import Client
from vlab.serve.protocol import handshake_message

LAB = ("vrths-benchmark", "--ideal")


def _report(server):
    return json.loads((server.out / "report.json").read_text())


def _steps(client, k0, k1, dt=1e-3, amp=1e-3):
    for k in range(k0, k1):
        client.trial([amp * np.sin(20 * k * dt)], k * dt)
        f = client.get(10)
        client.send(5)
    return f


def test_wrong_handshake_refused_then_the_next_client_served(threaded):
    s = threaded()
    bad = Client(s.port, n=2)                       # two DOFs: the lab has one
    assert bad.closed_by_server()
    bad.close()
    early = Client(s.port, handshake=False)         # gone before a whole handshake
    early.sock.sendall(b"\x01\x00")
    early.close()
    good = Client(s.port)
    k = good.get(12)
    # the stiffness identified at commissioning (ideal lab: the nominal k_e to 1e-6)
    assert k[0] == pytest.approx(1190000.0, rel=1e-6) and not k[1:].any()
    f = _steps(good, 1, 50)
    assert f[0] != 0.0 and not f[1:].any()
    good.send(99)
    good.close()
    assert s.wait() == 0
    assert "refused" in s.log and "no test" in s.log
    rep = _report(s)
    assert rep["status"] == "completed" and rep["intervals"]["count"] == 49
    assert rep["exchange"]["messages"]["getForce"] == 49
    hist = (s.out / "histories.csv").read_text().splitlines()
    assert hist[0].startswith("time,actuator.target") and len(hist) == 1 + round(0.049 * 4096)


@pytest.mark.slow
def test_record_writes_a_rerun_recording(threaded, tmp_path):
    rrd = tmp_path / "served.rrd"
    s = threaded(record=str(rrd))
    c = Client(s.port)
    _steps(c, 1, 30)
    c.send(99)
    c.close()
    assert s.wait() == 0
    assert rrd.stat().st_size > 1000 and _report(s)["recording"] == str(rrd)


@pytest.mark.slow
def test_live_streams_the_served_test_as_it_runs(threaded, tmp_path):
    from tests.test_live import _content
    from vlab.live import LiveStream
    from vlab.recording import write_recording
    from vlab.serve.site import ExperimentalSite
    rrd, post = tmp_path / "live.rrd", tmp_path / "post.rrd"
    stream = LiveStream(None, period_s=0.005)       # no viewer: the file sink only
    s = threaded(record=str(rrd), live=stream)
    c = Client(s.port)
    _steps(c, 1, 100)
    c.send(99)
    c.close()
    assert s.wait() == 0
    assert stream.blocks >= 2                       # rows went out while the test ran
    rep = _report(s)
    assert rep["recording"] == str(rrd)
    # the stream holds what a recording of the finished served test holds
    site = ExperimentalSite("vrths-benchmark", None, None, True, None, 5.0)
    c_dt = 1e-3
    for k in range(1, 100):
        site.trial([1e-3 * np.sin(20 * k * c_dt)], k * c_dt)
        site.force()
        site.commit()
    write_recording(site.finish("completed"), post)
    a, b = _content(rrd), _content(post)
    assert set(a) == set(b) and a == b
    n = rep["intervals"]["loop_steps"]
    assert abs(max(v[-1] for v in a.values() if v) - 1e9 * n * site.dt) <= 1     # ns


def test_client_killed_mid_test_aborts_with_exit_3(threaded):
    s = threaded()
    script = textwrap.dedent(f"""
        import socket, struct, time
        c = socket.create_connection(("127.0.0.1", {s.port}))
        c.sendall(struct.pack("<11i", 1, 1, 1, 0, 1, 0, 0, 0, 1, 0, 256))
        def msg(*v):
            c.sendall(struct.pack("<256d", *(list(v) + [0.0] * (256 - len(v)))))
        for k in range(1, 20):
            msg(3, 1e-4 * k, 0, 0, 1e-3 * k)
            msg(10)
            got = 0
            while got < 2048:
                got += len(c.recv(2048 - got))
            msg(5)
        print("ready", flush=True)
        time.sleep(60)
    """)
    cl = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert cl.stdout.readline().strip() == "ready"
        cl.send_signal(signal.SIGKILL)
    finally:
        cl.kill()
        cl.wait(10)
    assert s.wait() == 3
    rep = _report(s)
    assert rep["status"] == "aborted" and "disconnected" in rep["abort_reason"]
    assert rep["intervals"]["count"] == 19
    assert "disconnected mid-test" in s.log


@pytest.mark.slow
def test_sigint_mid_test_exit_130(served):
    s = served(*LAB)
    c = Client(s.port)
    _steps(c, 1, 5)
    s.proc.send_signal(signal.SIGINT)
    assert s.wait() == 130
    assert _report(s)["status"] == "interrupted"
    assert (s.out / "histories.csv").exists()
    c.close()


def test_silent_client_hits_the_idle_timeout(threaded):
    # 3 s: well above any gap between a working client's messages on a loaded machine (the
    # client and the server share this process), so only the silence after the steps trips it
    s = threaded(idle_timeout=3.0)
    c = Client(s.port)
    _steps(c, 1, 5)
    assert s.wait(60) == 3
    rep = _report(s)
    assert rep["status"] == "aborted" and "idle timeout" in rep["abort_reason"]
    c.close()


def test_interlock_mid_test_answers_until_the_client_ends(threaded):
    s = threaded(overrides={"actuator.stroke": 0.001})
    c = Client(s.port)
    for k in range(1, 40):
        c.trial([1e-4 * k], 1e-3 * k)
        f = c.get(10)
        c.send(5)
    assert s.wait_for("interlock at t=")
    assert (s.out / "report.json").exists()
    again = c.get(10)                     # still answered, the force held at the stop
    assert again[0] == f[0]
    c.send(99)
    c.close()
    assert s.wait() == 3
    rep = _report(s)
    assert rep["status"] == "aborted" and "stroke" in rep["abort_reason"]
    page = (s.out / "report.html").read_text()     # the page to read, drawn from the two files
    assert "vlab serve vrths-benchmark — ABORTED" in page and 'data-kind="tracking"' in page


@pytest.mark.slow
def test_sigterm_while_serving_writes_an_interrupted_report(served):
    s = served(*LAB)
    c = Client(s.port)
    _steps(c, 1, 10)
    c.get(10)                              # all messages processed before the signal
    s.proc.send_signal(signal.SIGTERM)
    assert s.wait() == 143
    rep = _report(s)
    assert rep["status"] == "interrupted" and "SIGTERM" in rep["abort_reason"]
    assert rep["intervals"]["count"] == 9
    c.close()


_payload = st.one_of(
    st.binary(max_size=600),                                        # no valid handshake
    st.binary(max_size=3000).map(lambda b: handshake_message(1) + b),  # garbage after one
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=40).map(
        lambda v: handshake_message(1) + np.asarray([3.0] + v + [0.0] * 256)[:256].tobytes()),
)


@pytest.mark.slow
def test_random_bytes_never_crash_the_server(threaded):
    # every random client closes its socket, so the server sees the end without a timeout; the
    # default idle timeout (30 s) leaves the good client's steps no race on a loaded machine
    s = threaded(keep_serving=True)

    @settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck))
    @given(_payload)
    def hit(data):
        c = Client(s.port, handshake=False)
        try:
            c.sock.sendall(data)
        except OSError:
            pass
        c.close()
        assert s.thread.is_alive(), s.log

    hit()
    good = Client(s.port)
    _steps(good, 1, 5)
    good.send(99)
    good.close()
    assert s.wait_for("ended the test (DIE)")
    assert s.thread.is_alive() and s.code is None
    s.stop()
    assert s.code == 0
