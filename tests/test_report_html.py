"""report.html: one self-contained page per ``--out``, and ``vlab report DIR``.

Every preset is rehearsed for 1 s with ``--ideal`` (the page is the same
code whatever the loading system; ideal runs skip the plan and commissioning
and take seconds), and jhu-4story once realistic with a fault that stops it,
so that the limits, the interlock and the time line are drawn too. Each page
must parse as HTML, hold one figure per loading channel and per group of
outputs, and reference nothing outside itself. A real browser (Debian's
chromium through Playwright, every request blocked) must load it without a
failed request or a console error and draw every figure.
"""

from __future__ import annotations

import json
import os
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from vlab.cli import main
from vlab.labs import PRESET_IDS
from vlab.report_figures import BUCKETS, decimate
from vlab.report_html import PAGE, output_group

CHROMIUM = "/usr/bin/chromium"
IN_CI = os.environ.get("CI", "").lower() == "true"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
#: the realistic run: jhu-4story with its oil supply lost half-way (an interlock stops it)
FAULTED = ("jhu-4story-faulted", ["jhu-4story", "--duration", "2", "--fault", "supply-loss@0.8"])
RUNS = [(p, [p, "--duration", "1", "--ideal"]) for p in PRESET_IDS] + [FAULTED]


class _Page(HTMLParser):
    """What a test needs of a page: figures, sections, every src/href, the elements used."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.figures, self.sections, self.links, self.tags = [], [], [], set()
        self.svg_paths = 0
        self._open = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.add(tag)
        if tag not in ("meta", "img", "br", "link", "input", "path", "use", "rect", "circle",
                       "line", "polyline", "polygon", "ellipse", "stop"):
            self._open.append(tag)
        if tag == "figure":
            self.figures.append((a.get("data-kind"), a.get("data-name")))
        if tag == "section":
            self.sections.append(a.get("id"))
        if tag == "path":
            self.svg_paths += 1
        for key in ("src", "href", "xlink:href", "action", "data"):
            if key in a:
                self.links.append(a[key])

    def handle_startendtag(self, tag, attrs):
        self.handle_starttag(tag, attrs)
        if self._open and self._open[-1] == tag:
            self._open.pop()

    def handle_endtag(self, tag):
        if tag in self._open:
            while self._open.pop() != tag:
                pass


def parse(path: Path) -> _Page:
    p = _Page()
    p.feed(path.read_text(encoding="utf-8"))
    p.close()
    return p


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """{run: (out dir, exit status)} of every rehearsal with --out."""
    out = {}
    root = tmp_path_factory.mktemp("reports")
    for name, args in RUNS:
        d = root / name
        out[name] = (d, main(["rehearse", *args, "--out", str(d)]))
    return out


pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", [r[0] for r in RUNS])
def test_rehearse_out_writes_a_self_contained_page(pages, name):
    d, status = pages[name]
    assert status == (3 if name == FAULTED[0] else 0)
    report = json.loads((d / "report.json").read_text())
    page = parse(d / PAGE)
    assert page.sections[:3] == ["verdict", "setup", "tracking"]
    kinds = [k for k, _ in page.figures]
    tracked = [n for k, n in page.figures if k == "tracking"]
    assert tracked == list(report["tracking"]) and tracked
    groups = list(dict.fromkeys(output_group(o) for o in report["accuracy"]))
    assert [n for k, n in page.figures if k == "output"] == groups and groups
    assert kinds.count("motion") == 1
    if report["limits"]:
        assert kinds.count("limits") == 1
    if report.get("faults") or report["status"] != "completed":
        assert kinds.count("events") == 1
    # nothing outside the file: no script, no style sheet or font to fetch, no remote link
    assert not page.tags & {"script", "link", "iframe", "object", "embed"}
    assert all(not (u.startswith(("http:", "https:", "//", "file:")) or "://" in u)
               for u in page.links), page.links
    text = (d / PAGE).read_text()
    assert "http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'" in text
    assert "@import" not in text and "url(" not in text.replace("url(#", "")
    assert page.svg_paths > 20 * len(page.figures)          # every figure has lines in it


def test_faulted_page_puts_the_interlock_first(pages):
    d, _ = pages[FAULTED[0]]
    report = json.loads((d / "report.json").read_text())
    text = (d / PAGE).read_text()
    assert report["status"] == "aborted"
    verdict = text[text.index('<section id="verdict">'):text.index('<section id="setup">')]
    assert "ABORTED" in verdict and "Stopped" in verdict and "Least reserve" in verdict
    assert "supply-loss" in text[text.index('<section id="events">'):]
    assert report["command"].startswith("vlab rehearse jhu-4story --duration 2 --fault")
    assert report["command"] in text and report["versions"]["vlab"]


def test_report_renders_the_same_page_again(pages, capsys):
    for name, (d, _) in pages.items():
        first = (d / PAGE).read_bytes()
        (d / PAGE).unlink()
        assert main(["report", str(d)]) == 0
        assert f"wrote {d / PAGE}" in capsys.readouterr().out
        again = (d / PAGE).read_bytes()
        assert parse(d / PAGE).figures == parse_bytes(first).figures
        assert again == first, name                    # same sections, figures, every byte


def parse_bytes(data: bytes) -> _Page:
    p = _Page()
    p.feed(data.decode("utf-8"))
    return p


def test_a_page_that_cannot_be_drawn_costs_a_warning_not_the_results(tmp_path, monkeypatch,
                                                                      capsys):
    def broken(*_a, **_k):
        raise RuntimeError("no figure today")
    monkeypatch.setattr("vlab.report_html.render_rehearsal", broken)
    status = main(["rehearse", "vrths-benchmark", "--duration", "0.2", "--ideal", "--out",
                   str(tmp_path)])
    err = capsys.readouterr().err
    assert status == 0
    assert (tmp_path / "report.json").is_file() and (tmp_path / "histories.csv").is_file()
    assert not (tmp_path / PAGE).exists()
    warn = [ln for ln in err.splitlines() if "warning" in ln and PAGE in ln]
    assert len(warn) == 1 and "no figure today" in warn[0] and "vlab report" in warn[0]


@pytest.mark.parametrize("setup, message", [
    (lambda d: None, "is not a folder"),
    (lambda d: d.mkdir(), "holds no report.json"),
    (lambda d: (d.mkdir(), (d / "report.json").write_text("{not json")), "not a readable JSON"),
    (lambda d: (d.mkdir(), (d / "report.json").write_text("{}"),
                (d / "histories.csv").write_text("time,ground_acc\n0,zero\n")),
     "not a table of numbers"),
])
def test_report_of_a_bad_folder_is_one_line_and_exit_2(tmp_path, capsys, setup, message):
    d = tmp_path / "out"
    setup(d)
    assert main(["report", str(d)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and message in err[0] and str(d) in err[0], err


def test_decimate_keeps_every_peak_and_the_order():
    rng = np.random.default_rng(3)
    t = np.arange(200_000) / 4096.0
    y = np.cumsum(rng.standard_normal(t.size))
    y[123_457] = 1e4                                  # a spike between two samples of any grid
    td, yd = decimate(t, y)
    assert yd.size <= 2 * BUCKETS + 2 and np.all(np.diff(td) > 0)
    assert yd.max() == y.max() and yd.min() == y.min()
    assert td[0] == t[0] and td[-1] == t[-1]
    # every bucket's extremes: the envelope of the drawn line is the history's
    k = -(-t.size // BUCKETS)
    for b in range(0, t.size, k * 97):
        seg = (td >= t[b]) & (td <= t[min(b + k, t.size) - 1])
        assert yd[seg].max() == y[b:b + k].max() and yd[seg].min() == y[b:b + k].min()
    short = np.arange(10.0)
    assert decimate(short, short)[1] is not None and decimate(short, short)[1].size == 10


@pytest.mark.skipif(not Path(CHROMIUM).exists() and not IN_CI,
                    reason=f"{CHROMIUM} is absent (apt-get install chromium)")
def test_every_page_loads_offline_in_chromium_with_every_figure_drawn(pages, other_pages):
    pytest.importorskip("playwright")
    from playwright.sync_api import sync_playwright
    problems = []
    with sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
        ctx = pw.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, args=FLAGS, headless=True,
            viewport={"width": 1280, "height": 900}, offline=True)
        try:
            requested, allowed = [], set()

            def route(r):                               # the page itself, and nothing else
                if r.request.url in allowed:
                    r.continue_()
                else:
                    requested.append(r.request.url)
                    r.abort()
            ctx.route("**/*", route)
            folders = {**{k: d for k, (d, _) in pages.items()}, **other_pages}
            for name, d in folders.items():
                url = (d / PAGE).resolve().as_uri()
                allowed = {url}
                page = ctx.new_page()
                failed, errors = [], []
                page.on("requestfailed", lambda r: failed.append(r.url))
                page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
                page.on("pageerror", lambda e: errors.append(str(e)))
                page.goto(url, wait_until="load")
                figures = page.evaluate("""() => [...document.querySelectorAll('figure.plot')]
                  .map(f => {
                    const g = f.querySelector('svg, img'); const r = g.getBoundingClientRect();
                    return {name: f.dataset.name, tag: g.tagName.toLowerCase(),
                            w: r.width, h: r.height,
                            drawn: g.tagName.toLowerCase() === 'img'
                              ? g.complete && g.naturalWidth > 0
                              : g.querySelectorAll('path').length > 5 &&
                                [...g.querySelectorAll('path')].some(p => {
                                  const b = p.getBBox(); return b.width > 0 && b.height > 0; })};
                  })""")
                n_html = len(parse(d / PAGE).figures)
                if len(figures) != n_html or not figures:
                    problems.append(f"{name}: {len(figures)} figures in the browser, {n_html} "
                                    "in the file")
                blank = [f for f in figures if not (f["drawn"] and f["w"] > 100 and f["h"] > 50)]
                if blank or failed or errors:
                    problems.append(f"{name}: blank {blank}, failed {failed}, errors {errors}")
                page.close()
            assert not requested, requested            # the pages asked for nothing at all
        finally:
            ctx.close()
    assert not problems, "\n".join(problems)


@pytest.fixture(scope="module")
def other_pages(tmp_path_factory):
    """{command: out dir} of plan, identify and sweep with --out (short, on vrths-benchmark)."""
    root = tmp_path_factory.mktemp("other")
    runs = {"plan": ["plan", "vrths-benchmark", "--duration", "2", "--no-stability"],
            "identify": ["identify", "vrths-benchmark"],
            "sweep": ["sweep", "vrths-benchmark", "--grid", "case=1,2", "--ideal", "--duration",
                      "0.5", "--workers", "1"]}
    for name, args in runs.items():
        assert main([*args, "--out", str(root / name)]) == 0, name
    return {name: root / name for name in runs}


@pytest.mark.parametrize("name, png", [("plan", "plan.png"), ("identify", "bode.png"),
                                       ("sweep", "sweep.png")])
def test_plan_identify_and_sweep_pages_embed_their_figure(other_pages, name, png, capsys):
    d = other_pages[name]
    page = parse(d / PAGE)
    assert page.sections[0] == "verdict" and (("png", png) in page.figures)
    assert all(u.startswith(("#", "data:image/png;base64,")) for u in page.links), page.links
    assert not page.tags & {"script", "link", "iframe", "object", "embed"}
    first = (d / PAGE).read_bytes()
    assert main(["report", str(d)]) == 0 and (d / PAGE).read_bytes() == first


def test_an_interrupted_run_and_an_older_folder_without_histories(pages, tmp_path, capsys):
    src, _ = pages["jhu-4story"]
    report = json.loads((src / "report.json").read_text())
    report.update(status="interrupted", abort_reason="interrupted by SIGINT at t=0.500 s",
                  interrupted={"signal": "SIGINT", "at_s": 0.5, "steps": 500})
    for key in ("command", "versions"):                 # a folder of an older vlab
        report.pop(key)
    d = tmp_path / "old"
    d.mkdir()
    (d / "report.json").write_text(json.dumps(report))
    assert main(["report", str(d)]) == 0
    text = (d / PAGE).read_text()
    assert "INTERRUPTED" in text and "Interrupted</b> by SIGINT at t = 0.5 s" in text
    assert "histories.csv is missing" in text and "rebuilt from report.json" in text
    assert "vlab rehearse jhu-4story" in text and "rendered with" in text
    kinds = [k for k, _ in parse(d / PAGE).figures]
    assert kinds == ["events"]                          # no history to draw, the stop on its line
