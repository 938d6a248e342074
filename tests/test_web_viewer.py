"""The web viewer in a real browser: two ``vlab view --web`` at once, both drawn.

Debian's ``chromium`` driven by Playwright (no browser download: the system
browser through ``executable_path``), headless with software WebGL
(SwiftShader; ``--disable-gpu`` leaves it on). Every request that is not to
127.0.0.1 is blocked, so nothing leaves the machine. The page is a canvas:
"drawn" is judged on a screenshot, by the colours of the recording's plot
lines (hybrid orange, measured blue, error red), which the empty welcome
screen does not have. Skipped (the reason in the summary) only when /usr/bin/chromium is
absent outside CI; in CI (any value of ``CI`` but 0/false/no) its absence is a failure.
"""

from __future__ import annotations

import base64
import io
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = "/usr/bin/chromium"
#: any CI value but an explicit "no" (GitHub and GitLab set "true", others "1" or "yes")
IN_CI = os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: Software WebGL on a busy 2-core machine needs minutes for the first frames.
DRAW_TIMEOUT_S = 900.0
ROOT = Path(__file__).resolve().parents[1]

MISSING = None if os.access(CHROMIUM, os.X_OK) else f"{CHROMIUM} is absent"
if MISSING and not IN_CI:
    pytest.skip(f"the browser test did not run: {MISSING} (apt-get install chromium)",
                allow_module_level=True)
if not IN_CI:
    pytest.importorskip("playwright", reason="the browser test did not run: playwright is absent "
                        "(pip install '.[web]')")

pytestmark = pytest.mark.slow


def _count(img: np.ndarray, rgb, tol: int = 14) -> int:
    return int((np.abs(img.astype(int) - np.array(rgb)).max(axis=-1) <= tol).sum())


def drawn(img: np.ndarray) -> dict:
    """Pixels of the recording's plot-line colours in a screenshot (RGB array)."""
    return {"hybrid": _count(img, (255, 127, 14)), "measured": _count(img, (31, 119, 180)),
            "error": _count(img, (214, 39, 40))}


def is_drawn(counts: dict) -> bool:
    """Whether the hybrid/reference and tracking plots are on screen."""
    return counts["hybrid"] >= 1500 and counts["measured"] >= 1500 and counts["error"] >= 200


def _start_view(rrd: Path, port: int) -> tuple[subprocess.Popen, str]:
    # SIGINT at its default, as from a terminal (a test run started in the background of a
    # non-interactive shell ignores SIGINT, and its children would inherit that): _stop sends it
    proc = subprocess.Popen([sys.executable, "-m", "vlab", "view", str(rrd), "--web",
                             "--port", str(port)], stdout=subprocess.PIPE, text=True, cwd=ROOT,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)),
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    line = proc.stdout.readline()
    assert "http://127.0.0.1:" in line, line
    return proc, line.strip().rsplit(" ", 1)[-1]


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)  # vlab view stops its rerun server on Ctrl-C
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    from vlab.recording import write_recording
    from vlab.rehearsal import rehearse
    path = tmp_path_factory.mktemp("web") / "short.rrd"
    write_recording(rehearse(duration=0.5, seed=1), path, play_state="following")
    return path


def test_two_web_viewers_at_once_are_drawn_in_chromium(rrd, tmp_path):
    if MISSING:   # in CI: .ci/run installs it and stops when it cannot; absent here is a failure
        pytest.fail(f"{MISSING} in CI (CI={os.environ['CI']!r}); .ci/run installs the Debian "
                    "package chromium", pytrace=False)
    from PIL import Image
    from playwright.sync_api import sync_playwright

    from vlab.live import _listening, free_port

    ports = [free_port(), free_port()]
    procs, urls = [], []
    try:
        for port in ports:
            proc, url = _start_view(rrd, port)
            procs.append(proc)
            urls.append(url)
        assert urls[0] != urls[1] and all(f":{p}/" in u for p, u in zip(ports, urls))
        with sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
            ctx = pw.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, args=FLAGS, headless=True,
                viewport={"width": 1280, "height": 800})
            try:
                ctx.route("**/*", lambda r: r.continue_()
                          if r.request.url.startswith("http://127.0.0.1:") else r.abort())
                pages = [ctx.new_page() for _ in urls]
                for page, url in zip(pages, urls):
                    page.goto(url)
                results = []
                deadline = time.monotonic() + DRAW_TIMEOUT_S
                for k, page in enumerate(pages):
                    cdp = ctx.new_cdp_session(page)
                    while True:
                        shot = base64.b64decode(cdp.send("Page.captureScreenshot",
                                                         {"format": "png"})["data"])
                        img = np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"))
                        counts = drawn(img)
                        if is_drawn(counts) or time.monotonic() > deadline:
                            break
                        time.sleep(3)
                    (tmp_path / f"web{k}.png").write_bytes(shot)
                    results.append(counts)
                    if k == 0 and os.environ.get("VLAB_WEB_SCREENSHOT"):
                        shutil.copyfile(tmp_path / "web0.png", os.environ["VLAB_WEB_SCREENSHOT"])
                assert all(is_drawn(c) for c in results), results
            finally:
                ctx.close()
    finally:
        for proc in procs:
            _stop(proc)
    assert all(p.returncode is not None for p in procs)
    deadline = time.monotonic() + 15                # the rerun servers are gone too
    while any(_listening(p) for p in ports) and time.monotonic() < deadline:
        time.sleep(0.5)
    assert not any(_listening(p) for p in ports)


def test_welcome_screen_is_not_taken_for_a_drawing():
    # the empty viewer (measured on the welcome screen): light background, no plot colours
    img = np.full((800, 1280, 3), 250, np.uint8)
    img[10:20, 90:200] = (255, 127, 14)  # the orange "Software rasterizer" notice
    assert not is_drawn(drawn(img))
