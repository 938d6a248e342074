"""Render a screenshot of a vlab recording in the real rerun viewer, headless.

Usage::

    python tools/screenshot_recording.py [FILE.rrd] [--out docs/recording.png]
        [--size 1600x1000] [--duration T] [--install-deps]

Without ``FILE.rrd`` the script runs the default rehearsal (jhu-4story, seed 1,
the first ``--duration`` seconds, default 6 s: the strong-motion phase of the
default record) and writes its recording with the time cursor at the end of
the run (``play_state="following"``), so the 3D views show the last frame,
mid-shaking, and the plots the whole run. A given file is
shown as it is (the viewer then starts at the beginning of the run).

How (the route that works on a display-less Linux box without a GPU):

1. a virtual X server, ``Xvfb``, on a free display, larger than the window,
   with the mouse pointer parked in a corner outside the window (through
   libX11) so that no hover tooltip shows;
2. the native viewer bundled in the rerun-sdk wheel with its own screenshot
   switch: ``rerun --new --renderer vulkan --window-size WxH --screenshot-to
   PNG FILE.rrd``; it loads the file, renders one frame, saves it and quits;
3. software Vulkan from Mesa (lavapipe, Debian package ``mesa-vulkan-drivers``).

Routes that failed here, for the record: ``rerun --headless --screenshot-to``
panics with "Failed to get render context"; the native viewer on Mesa's
OpenGL (llvmpipe) refuses to start ("Adapter does not support drawing to
texture format R32Float").

System packages: ``xvfb`` and ``mesa-vulkan-drivers`` (``--install-deps`` runs
``apt-get update && apt-get install -y xvfb mesa-vulkan-drivers`` as root).
The picture is scaled down to ``--size`` pixels with Pillow (a dependency of
rerun-sdk) when the viewer rendered it at a higher pixel density.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PACKAGES = ("xvfb", "mesa-vulkan-drivers")


def install_deps() -> None:
    """Install the system packages of this route with apt-get (needs root)."""
    subprocess.run(["apt-get", "update"], check=True)
    subprocess.run(["apt-get", "install", "-y", *PACKAGES], check=True,
                   env=dict(os.environ, DEBIAN_FRONTEND="noninteractive"))


def missing_deps() -> list[str]:
    """The system pieces of this route that are not installed.

    Returns
    -------
    list of str
        Human-readable names of what is missing (empty when all is there).
    """
    out = []
    if shutil.which("Xvfb") is None:
        out.append("Xvfb (apt-get install xvfb)")
    icd = Path("/usr/share/vulkan/icd.d")
    if not (icd.is_dir() and any(icd.glob("lvp_icd*.json"))):
        out.append("software Vulkan (apt-get install mesa-vulkan-drivers)")
    return out


def start_xvfb(width: int, height: int) -> tuple[subprocess.Popen, str]:
    """Start Xvfb on a free display twice the window size; return it and ``:N``."""
    for n in range(90, 140):
        if Path(f"/tmp/.X11-unix/X{n}").exists() or Path(f"/tmp/.X{n}-lock").exists():
            continue
        proc = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0",
                                 f"{2 * width + 200}x{2 * height + 200}x24", "-nolisten", "tcp",
                                 "-noreset"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(50):
            if Path(f"/tmp/.X11-unix/X{n}").exists():
                return proc, f":{n}"
            if proc.poll() is not None:
                break
            time.sleep(0.1)
        proc.kill()
        proc.wait()
    raise RuntimeError("could not start Xvfb on any display :90..:139")


def park_pointer(display: str, x: int, y: int) -> bool:
    """Move the X pointer to ``(x, y)`` (out of the viewer's window) through libX11.

    Returns
    -------
    bool
        Whether the pointer was moved (False if libX11 is not loadable).
    """
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("X11") or "libX11.so.6"
    try:
        x11 = ctypes.CDLL(name)
    except OSError:
        return False
    x11.XOpenDisplay.restype = ctypes.c_void_p
    x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
    x11.XDefaultRootWindow.restype = ctypes.c_ulong
    x11.XDefaultRootWindow.argtypes = [ctypes.c_void_p]
    x11.XWarpPointer.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_int,
                                 ctypes.c_int, ctypes.c_uint, ctypes.c_uint, ctypes.c_int,
                                 ctypes.c_int]
    x11.XFlush.argtypes = [ctypes.c_void_p]
    x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
    dpy = x11.XOpenDisplay(display.encode())
    if not dpy:
        return False
    x11.XWarpPointer(dpy, 0, x11.XDefaultRootWindow(dpy), 0, 0, 0, 0, x, y)
    x11.XFlush(dpy)
    x11.XCloseDisplay(dpy)
    return True


def make_recording(path: Path, duration) -> Path:
    """Run the default rehearsal and write its recording, cursor at the end of the run."""
    from vlab.recording import write_recording
    from vlab.rehearsal import rehearse

    result = rehearse(duration=duration, seed=1)
    print(f"rehearsal: {result.status}, {result.report['timing']['simulated_s']:.1f} s "
          f"simulated", file=sys.stderr)
    return write_recording(result, path, play_state="following")


def screenshot(rrd: Path, out: Path, width: int, height: int, timeout: float = 300.0) -> Path:
    """Render ``rrd`` in the native rerun viewer under Xvfb and save a PNG.

    Parameters
    ----------
    rrd : Path
        The recording.
    out : Path
        The PNG to write.
    width, height : int
        Window size in logical pixels (and the size of the saved picture).
    timeout : float
        Give up after this many seconds.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    RuntimeError
        If a system piece is missing or the viewer did not write the picture.
    """
    from vlab.recording import rerun_executable

    missing = missing_deps()
    if missing:
        raise RuntimeError("missing: " + "; ".join(missing) + " (or run with --install-deps)")
    exe = rerun_executable()
    if exe is None:
        raise RuntimeError("the rerun binary of the rerun-sdk wheel was not found")
    out.parent.mkdir(parents=True, exist_ok=True)
    xvfb, display = start_xvfb(width, height)
    try:
        park_pointer(display, 2 * width + 199, 2 * height + 199)  # bottom-right screen corner
        with tempfile.TemporaryDirectory() as tmp:
            raw = Path(tmp) / "raw.png"
            runtime = Path(tmp) / "xdg"
            runtime.mkdir(mode=0o700)
            env = dict(os.environ, DISPLAY=display, XDG_RUNTIME_DIR=str(runtime))
            env.pop("WAYLAND_DISPLAY", None)
            cmd = [exe, "--new", "--renderer", "vulkan", "--window-size", f"{width}x{height}",
                   "--screenshot-to", str(raw), str(rrd)]
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
            if not raw.is_file():
                tail = "\n".join((proc.stderr or "").splitlines()[-15:])
                raise RuntimeError(f"the viewer wrote no screenshot (exit {proc.returncode}):\n"
                                   f"{tail}")
            _save_scaled(raw, out, width, height)
    finally:
        xvfb.terminate()
        try:
            xvfb.wait(timeout=10)
        except subprocess.TimeoutExpired:
            xvfb.kill()
    return out


def _save_scaled(raw: Path, out: Path, width: int, height: int) -> None:
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover
        shutil.copyfile(raw, out)
        return
    with Image.open(raw) as im:
        im = im.convert("RGB")
        if im.width > width:
            im = im.resize((width, round(im.height * width / im.width)), Image.LANCZOS)
        im.save(out, optimize=True)


def main(argv=None) -> int:
    """Command-line entry point.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 1 if the screenshot could not be made.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd", nargs="?", help="recording to show (default: record a rehearsal)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "recording.png"))
    ap.add_argument("--size", default="1600x1000", help="window size WxH")
    ap.add_argument("--duration", type=float, default=6.0,
                    help="seconds of the default rehearsal to record (default 6; 0: all)")
    ap.add_argument("--install-deps", action="store_true",
                    help="apt-get install " + " ".join(PACKAGES) + " first (root)")
    a = ap.parse_args(argv)
    width, height = (int(v) for v in a.size.lower().split("x"))
    if a.install_deps:
        install_deps()
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(a.rrd) if a.rrd else make_recording(Path(tmp) / "rehearsal.rrd",
                                                      a.duration or None)
        try:
            out = screenshot(rrd, Path(a.out), width, height)
        except (RuntimeError, subprocess.TimeoutExpired) as err:
            print(f"screenshot_recording: {err}", file=sys.stderr)
            return 1
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
