"""Watching a rehearsal while it runs, and serving the rerun web viewer on free ports.

:class:`WebViewer` runs the rerun binary of the rerun-sdk wheel as a web viewer
bound to localhost only: ``rerun --web-viewer --bind 127.0.0.1
--web-viewer-port N --port G [FILE.rrd]``. The HTTP port ``N`` is the user's
(or a free one), the gRPC port ``G`` that carries the data is always a free
one, so several viewers run side by side on one machine. (The Python
``rr.serve_web_viewer`` binds every interface and has no bind address, hence
the binary.)

:class:`LiveStream` streams a rehearsal to a viewer while the loop runs: a
second thread wakes every :data:`PERIOD_S`, reads the rows the loop has
written so far into its preallocated record (the loop only updates a row
counter, ``HybridTest.steps_done``) and sends them in blocks with
:meth:`vlab.recording.RecordingWriter.send_rows`; after the run
:meth:`LiveStream.finish` adds what exists only then (the reference
simulation, the outputs, the final blueprint). With a file the same stream is
also written to an ``.rrd`` (rerun's ``FileSink``), with the same entities on
the same instants as a recording written after the run.
"""

from __future__ import annotations

import atexit
import socket
import subprocess
import threading
import time
from typing import Any, Optional

import numpy as np

#: Seconds between two blocks sent by the streaming thread.
PERIOD_S = 0.1
#: Seconds to wait for a viewer to listen.
START_TIMEOUT_S = 60.0


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on ``host`` right now (the OS picks it).

    Parameters
    ----------
    host : str
        Address to probe.

    Returns
    -------
    int
    """
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _listening(port: int, host: str = "127.0.0.1") -> bool:
    try:
        socket.create_connection((host, port), timeout=0.2).close()
        return True
    except OSError:
        return False


def grpc_url(port: int) -> str:
    """The rerun gRPC address of a viewer's data port on localhost.

    Parameters
    ----------
    port : int
        gRPC port.

    Returns
    -------
    str
    """
    return f"rerun+http://127.0.0.1:{port}/proxy"


def check_port(port: Optional[int]) -> Optional[int]:
    """Validate a user's ``--port``.

    Parameters
    ----------
    port : int or None
        A TCP port, 1–65535 (None: choose a free one).

    Returns
    -------
    int or None

    Raises
    ------
    vlab.errors.InputError
        If the port is out of range or already taken on localhost.
    """
    from vlab.errors import InputError
    if port is None:
        return None
    if not 1 <= int(port) <= 65535:
        raise InputError(f"--port {port}: expected a TCP port number 1–65535")
    if _listening(int(port)):
        raise InputError(f"--port {port}: already in use on localhost; choose another port "
                         f"(or omit --port for a free one)")
    return int(port)


class WebViewer:
    """The rerun web viewer served on localhost by the rerun binary, on free ports.

    Parameters
    ----------
    source : str or path-like, optional
        An ``.rrd`` file to show. Without it the viewer's gRPC server waits for
        a stream (see :class:`LiveStream`).
    port : int, optional
        HTTP port of the web viewer (default: a free one).

    Attributes
    ----------
    port, grpc_port : int
        The HTTP and gRPC ports.
    url : str
        The address to open in a browser.
    proc : subprocess.Popen
        The rerun process.
    """

    def __init__(self, source: Any = None, port: Optional[int] = None):
        from vlab.recording import rerun_executable
        exe = rerun_executable()
        if exe is None:
            raise FileNotFoundError("the rerun viewer binary was not found (pip install rerun-sdk)")
        self.port = int(port) if port is not None else free_port()
        self.grpc_port = free_port()
        while self.grpc_port == self.port:  # pragma: no cover - the OS just gave it out
            self.grpc_port = free_port()
        self.url = (f"http://127.0.0.1:{self.port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A"
                    f"{self.grpc_port}%2Fproxy")
        cmd = [exe, "--web-viewer", "--bind", "127.0.0.1", "--web-viewer-port", str(self.port),
               "--port", str(self.grpc_port)]
        if source is not None:
            cmd.append(str(source))
        from vlab.children import preexec_die_with_parent
        # it dies with this process, even one killed outright (SIGKILL)
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True,
                                     preexec_fn=preexec_die_with_parent())
        deadline = time.monotonic() + START_TIMEOUT_S
        while not (_listening(self.port) and _listening(self.grpc_port)):
            if self.proc.poll() is not None:
                err = (self.proc.stderr.read() or "").strip().splitlines()[-3:]
                raise RuntimeError(f"the rerun web viewer exited ({self.proc.returncode}): "
                                   + " / ".join(err))
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"the rerun web viewer did not listen on ports {self.port} "
                                   f"and {self.grpc_port} within {START_TIMEOUT_S:.0f} s")
            time.sleep(0.1)
        self.proc.stderr.close()  # nothing more is read; do not let the pipe fill
        self.proc.stderr = None
        atexit.register(self.stop)  # never outlive the Python process that started it

    @property
    def grpc_url(self) -> str:
        """The gRPC address a stream connects to (``rerun+http://127.0.0.1:G/proxy``)."""
        return grpc_url(self.grpc_port)

    def wait(self) -> int:
        """Block until the viewer process ends (Ctrl-C stops it); return its exit status."""
        try:
            return self.proc.wait()
        except KeyboardInterrupt:
            self.stop()
            return 0

    def stop(self) -> None:
        """Stop the viewer process (terminate, then kill after 10 s)."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    def __enter__(self) -> "WebViewer":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


class LiveStream:
    """Streams rehearsals to a viewer while they run (``vlab rehearse --live``).

    One object can serve several runs in turn (each :meth:`attach` …
    :meth:`finish` pair is one recording in the same viewer), which is how a
    long-running command (``vlab serve --live``) can reuse it.

    Parameters
    ----------
    viewer : {"native", "web", None}
        ``"native"`` spawns the native rerun viewer (needs a display);
        ``"web"`` serves the web viewer on localhost (:class:`WebViewer`);
        None streams to no viewer (only to the ``record`` file, for tests).
    port : int, optional
        HTTP port of the web viewer (default: a free one).
    period_s : float
        Seconds between two blocks.

    Attributes
    ----------
    url : str or None
        What to open: the web viewer's address, or the gRPC address of the native viewer.
    """

    def __init__(self, viewer: Optional[str] = "native", port: Optional[int] = None,
                 period_s: float = PERIOD_S):
        from vlab.errors import InputError
        from vlab.recording import has_display, rerun_executable
        if viewer not in ("native", "web", None):
            raise InputError(f"--live {viewer!r}: expected 'native' (the default) or 'web'")
        self.viewer, self.period_s = viewer, float(period_s)
        self.web: Optional[WebViewer] = None
        self.url: Optional[str] = None
        self._sink_url: Optional[str] = None
        if viewer == "native":
            if not has_display():
                raise InputError("--live: no display (DISPLAY/WAYLAND_DISPLAY unset) for the "
                                 "native viewer; use '--live web' and open the printed address "
                                 "in a browser")
            import rerun as rr
            gport = free_port()
            rr.spawn(port=gport, connect=False, executable_path=rerun_executable(),
                     hide_welcome_screen=True)
            self._sink_url = self.url = grpc_url(gport)
        elif viewer == "web":
            self.web = WebViewer(port=check_port(port))
            self._sink_url, self.url = self.web.grpc_url, self.web.url
        self._thread: Optional[threading.Thread] = None
        self._stop = threading.Event()
        self.rec = None
        self.writer = None

    # -- one run ---------------------------------------------------------------------------------
    def attach(self, test: Any, preset: Any, record_path: Any = None) -> None:
        """Start streaming a prepared run (before ``test.run()``).

        Parameters
        ----------
        test : vlab.hybrid.loop.HybridTest
            The run: its ``record`` (preallocated), ``qpos``, ``dt`` and the row
            counter ``steps_done`` the loop updates.
        preset : vlab.labs.Preset
            The preset (chooses the plots).
        record_path : str or path-like, optional
            Also write the stream to this ``.rrd`` file.
        """
        import rerun as rr

        from vlab.recording import _APP_ID, RecordingWriter
        self.close_run()
        sinks = []
        if self._sink_url is not None:
            sinks.append(rr.GrpcSink(self._sink_url))
        if record_path is not None:
            from pathlib import Path
            Path(record_path).parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(record_path)))
        rec = rr.RecordingStream(_APP_ID, send_properties=False)
        if sinks:
            rec.set_sinks(*sinks)
        rec.send_recording_name(f"vlab rehearsal of {getattr(preset, 'id', 'vlab')} (live)")
        self.rec, self.test = rec, test
        self.writer = RecordingWriter(rec, test.record.columns, preset, test.loading.specimen.model,
                                      test.dt)
        self.writer.begin(live=True)
        self.sent = 0
        #: blocks sent so far in this run
        self.blocks = 0
        self._data, self._qpos = test.record.data, test.qpos  # the loop's arrays
        self._stop.clear()
        self._thread = threading.Thread(target=self._pump, name="vlab-live", daemon=True)
        self._thread.start()

    def _send_new_rows(self) -> None:
        done = int(self.test.steps_done)
        if done > self.sent:
            a, b = self.sent, done
            t = self.test.dt * np.arange(a + 1, b + 1)
            self.writer.send_rows(self._data, self._qpos, t, a, b)
            self.sent = b
            self.blocks += 1

    def _pump(self) -> None:
        while not self._stop.wait(self.period_s):
            self._send_new_rows()

    def finish(self, result: Any, play_state: Optional[str] = "following") -> None:
        """Send the last rows and what exists only after the run; close the file.

        Parameters
        ----------
        result : vlab.rehearsal.Result
            The finished rehearsal.
        play_state : {None, "playing", "paused", "following"}
            How the viewer continues (default: at the end of the run).
        """
        if self.rec is None:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        self._send_new_rows()
        t = np.asarray(result.record["time"], float)
        self.writer.finish(result, t, play_state)
        self.rec.flush()
        self.close_run()

    def close_run(self) -> None:
        """Stop streaming the current run (if any) and close its recording."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if self.rec is not None:
            self.rec.flush()
            self.rec.disconnect()
            self.rec = None

    def wait(self) -> None:
        """Keep serving the web viewer until Ctrl-C (no-op for the native viewer)."""
        if self.web is not None:
            self.web.wait()

    def close(self) -> None:
        """Stop the current run's stream and the web viewer this object started."""
        self.close_run()
        if self.web is not None:
            self.web.stop()
