"""``vlab serve``: a lab's physical half as an OpenSees / OpenFresco experimental site.

* :mod:`vlab.serve.protocol` — the genericClient message framing (bounded, validated);
* :mod:`vlab.serve.interface` — what a client needs to model the rest of a lab
  (``vlab describe --json``) and what the site answers for;
* :mod:`vlab.serve.site` — the experimental site: commissioning, the loading
  system at the loop rate across each client interval, interlocks, sensors;
* :mod:`vlab.serve.server` — the socket loop (idle timeout, refused handshakes,
  keep-serving, signals).
"""

from __future__ import annotations

import sys

__all__ = ["serve_lab"]


def serve_lab(lab: str, host: str = "127.0.0.1", port: int = 8090, ideal: bool = False,
              compensator=None, overrides=None, seed=None, out=None, record=None,
              idle_timeout: float = 30.0, keep_serving: bool = False,
              max_duration_s: float | None = None, log=None, stiffness: str = "identified",
              motion=None, pga_g=None, live=None, live_port=None) -> int:
    """Commission a lab's site and serve it (what ``vlab serve`` does); return the exit code.

    Parameters
    ----------
    lab : str
        Preset id.
    host, port : str, int
        Where to listen (loopback by default; port 0: any free port, logged).
    ideal : bool
        Ideal loading system and exact sensors.
    compensator : str, optional
        Compensation of the lab's primary channel (default: the lab's).
    overrides : mapping, optional
        ``{dotted key: value}`` as ``--set``.
    seed : int, optional
        Seed of every random element.
    out : str, optional
        Output folder (default ``serve-LAB``).
    record : str, optional
        Write a rerun recording of each test to this ``.rrd`` file.
    idle_timeout : float
        Seconds a client may stay silent, s.
    keep_serving : bool
        Serve the next client after a test (outputs in ``OUT/test-NNN``).
    max_duration_s : float, optional
        Longest test the site is built for, s.
    log : callable, optional
        Takes each log line (default: stderr).
    stiffness : {"identified", "nominal"}
        The specimen stiffness answered (:mod:`vlab.serve.stiffness`).
    motion : str, optional
        Ground motion the site applies on the client's clock (``--motion``).
    pga_g : float, optional
        Scale it to this peak ground acceleration, g.
    live : {"native", "web"} or vlab.live.LiveStream, optional
        Stream each test to a rerun viewer while it runs (as ``rehearse --live``).
    live_port : int, optional
        HTTP port of the web viewer.

    Returns
    -------
    int
        0 completed, 3 aborted, 130/143 interrupted by SIGINT/SIGTERM.
    """
    from vlab.errors import InputError
    from vlab.serve.server import SiteServer
    from vlab.serve.site import ExperimentalSite
    if not (idle_timeout > 0):
        raise InputError(f"--idle-timeout {idle_timeout!r} s: expected a positive number of seconds")
    if not 0 <= int(port) <= 65535:
        raise InputError(f"--port {port!r}: expected 0..65535")
    maxd = max_duration_s           # None: the default, or the --motion's length
    # commission once up front: a bad lab or parameter fails before anything listens
    def build():
        return ExperimentalSite(lab, overrides, compensator, ideal, seed, maxd, stiffness,
                                motion, pga_g)
    first = [build()]

    def make_site():
        return first.pop() if first else build()
    stream = None
    if live is not None:
        from vlab.live import LiveStream
        stream = live if isinstance(live, LiveStream) else LiveStream(live, port=live_port)
    say = log or (lambda line: print(f"vlab serve: {line}", file=sys.stderr, flush=True))
    try:
        server = SiteServer(make_site, host, port, out or f"serve-{lab}", record, idle_timeout,
                            keep_serving, say, stream)
        server.bind()
        if stream is not None:
            say(f"streaming each test live to the {stream.viewer} viewer: {stream.url}")
        code = server.serve()
        if stream is not None and stream.web is not None and code in (0, 3):
            say(f"the test is over; the web viewer keeps serving it at {stream.url} "
                f"(Ctrl-C to stop)")
            stream.wait()
        return code
    finally:
        if stream is not None and stream is not live:
            stream.close()
