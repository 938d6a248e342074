"""Live streaming of a rehearsal (vlab.live): same recording as after the run; CLI errors."""

from __future__ import annotations

import time

import numpy as np
import pytest

pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from vlab import cli, live  # noqa: E402
from vlab.recording import write_recording  # noqa: E402
from vlab.rehearsal import rehearse  # noqa: E402


def _content(path) -> dict:
    """``{entity: sorted distinct sim_time instants (ns)}``; static-only entities map to ()."""
    out: dict = {}
    for chunk in RrdReader(path).stream().to_chunks():
        ent = str(chunk.entity_path)
        if ent.startswith("/__"):  # recording properties
            continue
        batch = chunk.to_record_batch()
        times = out.setdefault(ent, set())
        if "sim_time" in batch.schema.names:
            t = batch.column("sim_time").to_numpy().astype("timedelta64[ns]").astype(np.int64)
            times.update(int(v) for v in t)
    return {e: tuple(sorted(v)) for e, v in out.items()}


@pytest.mark.slow
def test_live_stream_writes_the_same_recording_as_after_the_run(tmp_path):
    live_rrd, post_rrd = tmp_path / "live.rrd", tmp_path / "post.rrd"
    # no viewer: the file sink only. The loop's first progress report (after its first block of
    # steps) waits until the streaming thread has sent those rows: a block goes out while the
    # loop runs whatever the machine's speed, and the rest after it
    stream = live.LiveStream(None, period_s=0.005)
    mid_run = []

    def progress(frac):
        if 0 < frac < 1 and not mid_run:
            deadline = time.monotonic() + 60.0
            while stream.blocks == 0 and time.monotonic() < deadline:
                time.sleep(0.001)
            mid_run.append(stream.blocks)

    result = rehearse(duration=2.0, seed=1, record=live_rrd, live=stream, progress=progress)
    assert result.status == "completed"
    assert mid_run and mid_run[0] >= 1   # rows really went out while the loop ran
    assert stream.blocks >= 2            # and the rest after it, in another block
    write_recording(result, post_rrd)
    a, b = _content(live_rrd), _content(post_rrd)
    assert set(a) == set(b)  # the same entity paths
    assert a == b  # and every entity on the same sim_time instants
    t = [v for v in a.values() if v]
    dt_ns = round(1e9 * result.report["timing"]["dt_control_s"])
    assert min(v[0] for v in t) == dt_ns and max(v[-1] for v in t) == 2000 * dt_ns


def test_bad_live_and_port_input_exit_2(tmp_path, monkeypatch, capsys):
    assert cli.main(["rehearse", "--live", "phone"]) == 2
    assert "--live" in capsys.readouterr().err
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(live.sys if hasattr(live, "sys") else __import__("sys"), "platform",
                        "linux")
    assert cli.main(["rehearse", "--live", "--duration", "0.1"]) == 2
    assert "--live web" in capsys.readouterr().err
    f = tmp_path / "x.rrd"
    f.write_bytes(b"")
    assert cli.main(["view", str(f), "--web", "--port", "70000"]) == 2
    assert "1–65535" in capsys.readouterr().err


def test_free_ports_differ_and_are_free():
    ports = {live.free_port() for _ in range(5)}
    assert len(ports) >= 4 and all(1024 <= p <= 65535 for p in ports)
    assert live.grpc_url(9) == "rerun+http://127.0.0.1:9/proxy"
