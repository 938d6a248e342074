"""report.html: size, render time in Python, load time in chromium, of output folders.

Run on demand (not a test):  python benchmarks/report_html.py [--repeat N] DIR [DIR ...]

Each DIR is the ``--out`` folder of a rehearsal (or any folder ``vlab report``
reads). The render time is the median over ``--repeat`` renders of the page
from the folder's files (reading report.json and histories.csv, drawing the
figures, writing the page), in a process that has imported vlab already; the
first render, which also imports matplotlib's SVG backend and compiles the
response-spectrum kernel, is stated apart; so is the CPU time of a render (the
wall time it would take on an idle core, when the machine is shared). The load time is Debian's chromium
(headless, every request blocked) from navigation to the ``load`` event.
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from vlab.report_html import PAGE, write_report_html

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rows = []
    for d in args.dirs:
        t0 = time.perf_counter()
        write_report_html(d)
        first = time.perf_counter() - t0
        times, cpu = [], []
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            write_report_html(d)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        csv = d / "histories.csv"
        rows.append([d, (d / PAGE).stat().st_size, csv.stat().st_size if csv.exists() else 0,
                     first, statistics.median(times), statistics.median(cpu)])
    from playwright.sync_api import sync_playwright
    with sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
        ctx = pw.chromium.launch_persistent_context(profile, executable_path=CHROMIUM,
                                                    args=FLAGS, headless=True)
        ctx.route("**/*", lambda r: r.continue_() if r.request.url.startswith("file:")
                  else r.abort())
        for row in rows:
            page = ctx.new_page()
            url = (row[0] / PAGE).resolve().as_uri()
            page.goto(url, wait_until="load")
            ms = page.evaluate("() => { const n = performance.getEntriesByType('navigation')[0];"
                               " return n.loadEventEnd - n.startTime; }")
            row.append(ms / 1e3)
            page.close()
        ctx.close()
    print(f"{'folder':<34} {'page MB':>8} {'csv MB':>8} {'1st s':>7} {'render s':>9} "
          f"{'cpu s':>6} {'load s':>7}")
    for d, size, csv, first, med, cpu, load in rows:
        print(f"{str(d):<34} {size / 1e6:8.2f} {csv / 1e6:8.1f} {first:7.2f} {med:9.2f} "
              f"{cpu:6.2f} {load:7.2f}")


if __name__ == "__main__":
    main()
