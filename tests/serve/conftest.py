"""A served lab (a server object in a thread, or ``vlab serve`` in a subprocess) and a
genericClient of our own."""

import re
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from vlab.serve.protocol import handshake_message
from vlab.serve.server import SiteServer
from vlab.serve.site import ExperimentalSite

DATA_SIZE = 256


class _Logged:
    lines: list

    @property
    def log(self):
        return "".join(self.lines)

    def wait_for(self, text, timeout=30):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if text in self.log:
                return True
            time.sleep(0.02)
        return False


class Threaded(_Logged):
    """A :class:`SiteServer` on a free loopback port, serving in a thread."""

    def __init__(self, tmp_path, overrides=None, ideal=True, idle_timeout=30.0, keep_serving=False,
                 record=None, live=None):
        self.out = tmp_path / "out"
        self.lines = []
        self.code = None
        make = lambda: ExperimentalSite("vrths-benchmark", overrides, None, ideal, None, 5.0)  # noqa: E731
        self.server = SiteServer(make, "127.0.0.1", 0, self.out, record, idle_timeout, keep_serving,
                                 log=lambda line: self.lines.append(line + "\n"), live=live)
        self.port = self.server.bind()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()
        assert self.wait_for("listening on", 60), self.log

    def _run(self):
        self.code = self.server.serve()

    def wait(self, timeout=60):
        self.thread.join(timeout)
        if self.thread.is_alive():
            self.stop()
            raise AssertionError("server still serving: " + self.log)
        return self.code

    def stop(self):
        self.server.shutdown()
        self.thread.join(10)


class Subprocess(_Logged):
    """``vlab serve`` in a subprocess (for signals); always stopped."""

    def __init__(self, args, tmp_path):
        self.out = tmp_path / "out"
        cmd = [sys.executable, "-m", "vlab", "serve", *args, "--port", "0", "--out", str(self.out)]
        self.proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.lines = []
        self.port = None
        self._ready = threading.Event()
        threading.Thread(target=self._pump, daemon=True).start()
        if not self._ready.wait(180):
            self.stop()
            raise RuntimeError("server did not start: " + self.log)

    def _pump(self):
        for line in self.proc.stderr:
            self.lines.append(line)
            m = re.search(r"listening on [\d.]+:(\d+)", line)
            if m and self.port is None:
                self.port = int(m.group(1))
                self._ready.set()

    def wait(self, timeout=60):
        try:
            return self.proc.wait(timeout)
        finally:
            self.stop()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)


class Client:
    """A genericClient speaking the protocol by hand."""

    def __init__(self, port, n=1, data_size=DATA_SIZE, handshake=True):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=30)
        self.n, self.size = n, data_size
        if handshake:
            self.sock.sendall(handshake_message(n, data_size))

    def send(self, action, values=()):
        msg = np.zeros(self.size)
        msg[0] = action
        msg[1:1 + len(values)] = values
        self.sock.sendall(msg.tobytes())

    def trial(self, disp, t):
        vals = np.zeros(3 * self.n + 1)
        vals[: self.n] = disp
        vals[3 * self.n] = t
        self.send(3, vals)

    def get(self, action):
        self.send(action)
        buf = bytearray()
        while len(buf) < 8 * self.size:
            chunk = self.sock.recv(8 * self.size - len(buf))
            if not chunk:
                raise ConnectionError("server closed")
            buf += chunk
        return np.frombuffer(bytes(buf), float)

    def closed_by_server(self, timeout=10):
        self.sock.settimeout(timeout)
        try:
            return self.sock.recv(1) == b""
        except (ConnectionResetError, socket.timeout):
            return False

    def close(self):
        self.sock.close()


@pytest.fixture
def threaded(tmp_path):
    servers = []

    def start(**kw):
        s = Threaded(tmp_path, **kw)
        servers.append(s)
        return s
    yield start
    for s in servers:
        s.stop()


@pytest.fixture
def served(tmp_path):
    servers = []

    def start(*args):
        s = Subprocess(list(args), tmp_path)
        servers.append(s)
        return s
    yield start
    for s in servers:
        s.stop()
