"""``vlab serve --live web``: the served test in the web viewer, in a real (headless) browser.

As tests/test_web_viewer.py (Debian's chromium through Playwright, software WebGL, every
request not to 127.0.0.1 blocked; "drawn" judged on a screenshot by the recording's plot-line
colours). Our own genericClient drives the served lab for 1 s; the viewer keeps serving the
test after it ends until SIGINT.
"""

from __future__ import annotations

import base64
import io
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tests.test_web_viewer import CHROMIUM, DRAW_TIMEOUT_S, FLAGS, _count  # (skips without it)
from tests.serve.conftest import Client

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def drawn(img: np.ndarray) -> dict:
    """Pixels of a served recording's plot-line colours: the actuator's tracking (measured
    blue, error red), its command (green) and the interface force (purple)."""
    return {"measured": _count(img, (31, 119, 180)), "error": _count(img, (214, 39, 40)),
            "command": _count(img, (44, 160, 44)), "force": _count(img, (148, 103, 189))}


def _served_in_web(counts: dict) -> bool:
    """Those plots are on screen (measured on a drawn view: about 1000, 300, 970, 520)."""
    return (counts["measured"] >= 600 and counts["error"] >= 150 and counts["command"] >= 500
            and counts["force"] >= 300)


def test_serve_live_web_shows_the_served_test_in_chromium(tmp_path):
    from PIL import Image
    from playwright.sync_api import sync_playwright

    from vlab.live import _listening

    proc = subprocess.Popen([sys.executable, "-m", "vlab", "serve", "vrths-benchmark", "--ideal",
                             "--port", "0", "--out", str(tmp_path / "out"), "--live", "web"],
                            stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, cwd=ROOT,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)),
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    lines, found = [], {}
    ready, over = threading.Event(), threading.Event()

    def pump():
        for line in proc.stderr:
            lines.append(line)
            m = re.search(r"listening on [\d.]+:(\d+)", line)
            if m:
                found.setdefault("port", int(m.group(1)))
            m = re.search(r"viewer: (http://127\.0\.0\.1:(\d+)/\S+)", line)
            if m:
                found["url"], found["http"] = m.group(1), int(m.group(2))
            if "port" in found and "url" in found:
                ready.set()
            if "keeps serving" in line:
                over.set()
    threading.Thread(target=pump, daemon=True).start()
    try:
        assert ready.wait(300), "".join(lines)
        c = Client(found["port"])
        for k in range(1, 1001):                    # 1 s at 1 ms
            c.trial([2e-3 * np.sin(2 * np.pi * 2 * k * 1e-3)], k * 1e-3)
            c.get(10)
            c.send(5)
        c.send(99)
        c.close()
        assert over.wait(120), "".join(lines)
        with sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
            ctx = pw.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, args=FLAGS, headless=True,
                viewport={"width": 1280, "height": 800})
            try:
                ctx.route("**/*", lambda r: r.continue_()
                          if r.request.url.startswith("http://127.0.0.1:") else r.abort())
                page = ctx.new_page()
                page.goto(found["url"])
                cdp = ctx.new_cdp_session(page)
                deadline = time.monotonic() + DRAW_TIMEOUT_S
                while True:
                    shot = base64.b64decode(cdp.send("Page.captureScreenshot",
                                                     {"format": "png"})["data"])
                    img = np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"))
                    counts = drawn(img)
                    if _served_in_web(counts) or time.monotonic() > deadline:
                        break
                    time.sleep(3)
                (tmp_path / "served-web.png").write_bytes(shot)
                if os.environ.get("VLAB_SERVE_WEB_SCREENSHOT"):
                    Path(os.environ["VLAB_SERVE_WEB_SCREENSHOT"]).write_bytes(shot)
                assert _served_in_web(counts), counts
            finally:
                ctx.close()
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)         # the viewer stops on Ctrl-C
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    assert proc.returncode == 0, "".join(lines)
    deadline = time.monotonic() + 15                # the rerun server is gone too
    while "http" in found and _listening(found["http"]) and time.monotonic() < deadline:
        time.sleep(0.5)
    assert not _listening(found["http"])
