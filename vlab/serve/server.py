"""``vlab serve``: the socket loop of an experimental site.

One test at a time. A connection is a test once its handshake is accepted;
before that, a connection that closes, stays silent past the idle timeout or
announces sizes that do not fit the lab is logged and the server keeps
listening. During a test:

* ``DIE`` ends it: outputs written, status ``completed``;
* a client that disconnects or is silent past the idle timeout aborts it
  (outputs up to the last interval, status ``aborted``);
* an interlock (or an unusable trial) aborts it at once: outputs written,
  then the server keeps answering the client's get-requests with the forces
  held at the stop until it says ``DIE``, disconnects or falls silent — an
  OpenSees client whose server closes the connection spins forever in its
  receive loop, so the site never closes on a client that is waiting;
* a message whose action is not one genericClient sends aborts it (the
  server cannot know whether a reply is awaited) and closes the connection.

Without ``--keep-serving`` the process ends after the first test (exit 0
completed, 3 aborted); with it, each test writes into ``OUT/test-NNN`` and
the server commissions a fresh site for the next client. SIGINT / SIGTERM
write the running test's outputs (status ``interrupted``) and exit 130 / 143.
"""

from __future__ import annotations

import os
import signal
import socket
import sys
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from vlab import strict_json
from vlab.serve import protocol as wire
from vlab.serve.site import ExperimentalSite

__all__ = ["SiteServer", "Interrupted", "install_signal_handlers", "restore_signal_handlers",
           "write_served_outputs"]

EXIT_OK, EXIT_ABORTED = 0, 3


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived (raised by the handler, so blocking calls return)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """130 for SIGINT, 143 for SIGTERM."""
        return 128 + self.signum


def install_signal_handlers() -> Optional[dict]:
    """Make SIGINT and SIGTERM raise :class:`Interrupted` (main thread only).

    Returns
    -------
    dict or None
        The previous handlers (for :func:`restore_signal_handlers`); None off the main thread.
    """
    import threading
    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum, frame):
        raise Interrupted(signum)
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in old:
        signal.signal(s, handler)
    return old


def restore_signal_handlers(old: Optional[dict]) -> None:
    """Put back the handlers :func:`install_signal_handlers` replaced.

    Parameters
    ----------
    old : dict or None
        Its return value.
    """
    for s, h in (old or {}).items():
        signal.signal(s, h)


def _atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


def write_served_outputs(site: ExperimentalSite, result, out_dir, record: Optional[str] = None,
                         exchange: Optional[dict] = None) -> list[Path]:
    """Write report.json, histories.csv (and the recording), then report.html of a served test.

    Each file atomically; the page is rendered from the two files (a failure to
    draw it is a warning, the results stay).

    Parameters
    ----------
    site : ExperimentalSite
    result : vlab.rehearsal.Result
        From :meth:`ExperimentalSite.finish`.
    out_dir : str or Path
    record : str, optional
        ``.rrd`` file of a rerun recording.
    exchange : dict, optional
        The exchange statistics, merged into the report.

    Returns
    -------
    list of Path
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    report = result.report
    if exchange is not None:
        report["exchange"] = exchange
    paths = [out / "histories.csv"]
    cols = site.history_columns()
    _atomic_write(paths[0], lambda p: result.record.write_csv(p, cols))
    if record is not None:
        from vlab.recording import write_recording
        t0 = time.perf_counter()
        rrd = Path(record)
        tmp = rrd.with_name(f".{rrd.stem}.tmp.rrd")
        write_recording(result, tmp)
        os.replace(tmp, rrd)
        report["timing"]["record_s"] = time.perf_counter() - t0
        report["recording"] = str(rrd)
        paths.append(rrd)
    rp = out / "report.json"
    _atomic_write(rp, lambda p: p.write_text(strict_json.dumps(report, indent=2) + "\n"))
    from vlab.report_html import write_page_or_warn
    page = write_page_or_warn(out, "vlab serve")     # after the results: a failure costs only it
    return [rp] + paths + ([page] if page else [])


class _Exchange:
    """Counts and timings of the messages of one test."""

    def __init__(self):
        self.counts = {name: 0 for name in wire.ACTIONS.values()}
        self.latency = []        # s, get-request received → reply sent
        self.step_wall = []      # s, between commitStates
        self._last_commit = None
        self.started = time.perf_counter()
        self.cpu0 = time.process_time()

    def summary(self) -> dict:
        def stats(x):
            if not x:
                return {"count": 0}
            a = 1e3 * np.asarray(x)
            return {"count": int(a.size), "mean": float(a.mean()), "p50": float(np.median(a)),
                    "p99": float(np.percentile(a, 99)), "max": float(a.max())}
        return {"messages": dict(self.counts), "latency_ms": stats(self.latency),
                "step_wall_ms": stats(self.step_wall),
                "connection_wall_s": time.perf_counter() - self.started,
                "connection_cpu_s": time.process_time() - self.cpu0,
                "latency_note": "server side, from a get-request's last byte received to its "
                                "reply sent (includes running the interval for getForce); "
                                "step_wall: between consecutive commitStates"}


class SiteServer:
    """Listen for genericClient elements and serve one lab's physical half to each in turn.

    Parameters
    ----------
    make_site : callable
        Returns a freshly commissioned :class:`ExperimentalSite`.
    host : str
    port : int
        0: any free port (logged).
    out : str or Path
        Output folder.
    record : str, optional
        ``.rrd`` file of each test's recording.
    idle_timeout : float
        Seconds a client may stay silent, s.
    keep_serving : bool
        Serve the next client after a test ends.
    log : callable, optional
        Takes one line (default: stderr).
    live : vlab.live.LiveStream, optional
        Streams each test while it runs (one recording per test in the same viewer).
    """

    def __init__(self, make_site: Callable[[], ExperimentalSite], host: str = "127.0.0.1",
                 port: int = 8090, out="serve-out", record: Optional[str] = None,
                 idle_timeout: float = 30.0, keep_serving: bool = False,
                 log: Optional[Callable[[str], None]] = None, live=None):
        self.make_site = make_site
        self.host, self.port = host, int(port)
        self.out = Path(out)
        self.record = record
        self.idle_timeout = float(idle_timeout)
        self.keep_serving = bool(keep_serving)
        self.log = log or (lambda line: print(f"vlab serve: {line}", file=sys.stderr, flush=True))
        self.live = live
        self.tests = 0
        self.site: Optional[ExperimentalSite] = None
        self._exchange: Optional[_Exchange] = None
        self._sock: Optional[socket.socket] = None
        self._written = False
        self._closing = False

    def shutdown(self) -> None:
        """Stop listening (from another thread); :meth:`serve` returns between tests."""
        self._closing = True
        if self._sock is not None:
            try:
                self._sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            self._sock.close()

    # -------------------------------------------------------------------- outputs
    def _out_dir(self) -> Path:
        return self.out / f"test-{self.tests:03d}" if self.keep_serving else self.out

    def _record_path(self) -> Optional[str]:
        if self.record is None or not self.keep_serving:
            return self.record
        r = Path(self.record)
        return str(r.with_name(f"{r.stem}-{self.tests:03d}{r.suffix}"))

    def _write(self, status: str, reason: Optional[str] = None) -> str:
        site = self.site
        result = site.finish(status, reason)
        record = self._record_path()
        streamed = self.live is not None and self.live.rec is not None
        if streamed:                # the stream wrote the recording (if any) as the test ran
            self.live.finish(result)
            if record is not None:
                result.report["recording"] = record
        ex = self._exchange.summary() if self._exchange is not None else None
        paths = write_served_outputs(site, result, self._out_dir(), None if streamed else record,
                                     ex)
        if streamed and record is not None:
            paths.append(Path(record))
        self._written = True
        r = result.report
        lat = (ex or {}).get("latency_ms", {})
        tail = f", latency {lat['mean']:.3f} ms mean / {lat['max']:.3f} ms max" if lat.get("count") else ""
        self.log(f"test {r['status']} at t={site.time:.4f} s after {r['intervals']['count']} "
                 f"intervals{tail}" + (f": {r['abort_reason']}" if r.get("abort_reason") else ""))
        self.log("wrote " + ", ".join(str(p) for p in paths))
        return r["status"]

    # -------------------------------------------------------------------- serving
    def bind(self) -> int:
        """Open the listening socket; return its port."""
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((self.host, self.port))
        except OSError as exc:
            s.close()
            from vlab.errors import InputError
            raise InputError(f"cannot listen on {self.host}:{self.port}: {exc.strerror}") from None
        s.listen(1)
        self._sock = s
        self.port = s.getsockname()[1]
        return self.port

    def serve(self) -> int:
        """Serve until a test ends (or, with keep_serving, until a signal); return the exit code."""
        if self._sock is None:
            self.bind()
        code = EXIT_OK
        handlers = install_signal_handlers()
        try:
            self._new_site()
            self.log(f"listening on {self.host}:{self.port} for a genericClient element with "
                     f"{self.site.n} DOF(s) ({', '.join(self.site.interface.dofs)}); "
                     f"idle timeout {self.idle_timeout:g} s")
            if not self.host.startswith("127.") and self.host not in ("localhost", "::1"):
                self.log(f"warning: {self.host} is not loopback: whoever reaches this port "
                         f"drives the specimen")
            while True:
                try:
                    conn, addr = self._sock.accept()
                except OSError:
                    if self._closing:
                        return code
                    raise
                status = self._connection(conn, f"{addr[0]}:{addr[1]}")
                if status is None:
                    continue
                code = EXIT_OK if status == "completed" else EXIT_ABORTED
                if not self.keep_serving:
                    return code
                self._new_site()
                self.log(f"listening for the next client on {self.host}:{self.port}")
        except Interrupted as sig:
            name = "SIGINT" if sig.signum == signal.SIGINT else "SIGTERM"
            self.log(f"{name}: stopping")
            if self.site is not None and not self._written:
                t = self.site.time
                self._write("interrupted", f"{name} at t={t:.4f} s")
            return sig.exit_code
        finally:
            restore_signal_handlers(handlers)
            if self._sock is not None:
                self._sock.close()

    def _new_site(self) -> None:
        t0 = time.perf_counter()
        self.site = self.make_site()
        self.tests += 1
        self._written = False
        self._exchange = None
        self.log(f"site commissioned in {time.perf_counter() - t0:.2f} s")

    def _connection(self, conn: socket.socket, who: str) -> Optional[str]:
        """One connection; the test's status, or None when it was no test."""
        with conn:
            conn.settimeout(self.idle_timeout)
            ch = wire.Channel(conn)
            try:
                raw = ch.read_handshake()
            except wire.ConnectionLost:
                self.log(f"{who} closed the connection before a complete handshake: no test")
                return None
            except socket.timeout:
                self.log(f"{who} sent no handshake within {self.idle_timeout:g} s: no test")
                return None
            except OSError as exc:
                self.log(f"{who}: connection failed before a handshake ({exc}): no test")
                return None
            try:
                hs = wire.parse_handshake(raw, self.site.n)
            except wire.HandshakeError as exc:
                self.log(f"refused {who}: {exc}")
                return None
            ch.accept(hs)
            self.log(f"{who}: genericClient of {hs.n} DOF(s), dataSize {hs.data_size}: test started")
            return self._test(ch, hs, who)

    def _test(self, ch: wire.Channel, hs: wire.Handshake, who: str) -> str:
        site = self.site
        if self.live is not None:
            self.live.attach(site.test, site.preset, self._record_path())
        ex = self._exchange = _Exchange()
        n = hs.n
        i_t = 3 * n + 1
        k_col = np.asarray(site.stiffness, float).ravel(order="F")
        reply = ch.reply
        counts, names = ex.counts, wire.ACTIONS
        perf = time.perf_counter
        status = None
        while True:
            try:
                msg = ch.read_message()
            except wire.ConnectionLost as exc:
                reason = f"client {who} disconnected mid-test at t={site.time:.4f} s ({exc})"
                break
            except socket.timeout:
                reason = (f"client {who} silent for {self.idle_timeout:g} s (idle timeout) "
                          f"mid-test at t={site.time:.4f} s")
                break
            except OSError as exc:
                reason = f"connection to {who} failed mid-test at t={site.time:.4f} s ({exc})"
                break
            t_in = perf()
            a = msg[0]
            action = int(a) if a == a and abs(a) < 1e9 and a == int(a) else -1
            name = names.get(action)
            if name is None:
                reason = (f"client {who} sent action {a!r}, not one of genericClient's "
                          f"({', '.join(f'{k} {v}' for k, v in names.items())}); connection closed")
                break
            counts[name] += 1
            try:
                if action == wire.SET_TRIAL:
                    site.trial(msg[1:n + 1], float(msg[i_t]))
                elif action == wire.GET_FORCE:
                    reply[:n] = site.force()
                    reply[n:] = 0.0
                    self._reply(ch, ex, t_in)
                elif action in (wire.GET_TANGENT_STIFF, wire.GET_INITIAL_STIFF):
                    reply[: n * n] = k_col
                    reply[n * n:] = 0.0
                    self._reply(ch, ex, t_in)
                elif action in (wire.GET_DAMP, wire.GET_MASS):
                    reply[:] = 0.0
                    self._reply(ch, ex, t_in)
                elif action == wire.COMMIT:
                    site.commit()
                    if ex._last_commit is not None:
                        ex.step_wall.append(t_in - ex._last_commit)
                    ex._last_commit = t_in
                elif action == wire.DIE:
                    status = "completed"
                    reason = None
                    self.log(f"client {who} ended the test (DIE)")
                    break
            except (wire.ConnectionLost, OSError) as exc:
                reason = f"reply to {who} failed mid-test at t={site.time:.4f} s ({exc})"
                break
            if site.stopped and not self._written:
                self.log(f"interlock at t={site.time:.4f} s: {site.abort_reason}")
                self._write("aborted")
                self.log(f"answering {who} with the forces held at the stop until it ends "
                         f"(DIE), disconnects or is silent for {self.idle_timeout:g} s")
        if self._written:           # an interlock already wrote the outputs
            if status is None:
                self.log(reason)
            return "aborted"
        if status is None:
            self.log(reason)
            return self._write("aborted", reason)
        return self._write(status, reason)

    def _reply(self, ch: wire.Channel, ex: _Exchange, t_in: float) -> None:
        ch.send_reply()
        ex.latency.append(time.perf_counter() - t_in)
