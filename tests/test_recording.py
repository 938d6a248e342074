"""The rerun recording of a rehearsal: content, blueprint, time coverage (headless)."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

from vlab import recording  # noqa: E402
from vlab.rehearsal import rehearse  # noqa: E402

DURATION = 3.0


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    """A short realistic rehearsal of the default lab, recorded."""
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    result = rehearse(duration=DURATION, seed=1, record=path)
    assert path.is_file() and path.stat().st_size > 0
    return path, result


def _chunks(reader, store=None):
    stream = reader.stream(store=store) if store is not None else reader.stream()
    return [(str(c.entity_path), c.to_record_batch()) for c in stream.to_chunks()]


def _column(batch, suffix):
    names = [n for n in batch.schema.names if n.endswith(suffix)]
    return batch.column(names[0]).to_pylist() if names else None


def test_entity_tree_has_both_halves_with_3d_content(rrd):
    path, result = rrd
    reader = RrdReader(path)
    entities = set(reader.store().schema().entity_paths())
    assert "/physical" in entities and "/computational" in entities
    physical = {e for e in entities if e.startswith("/physical/")}
    computational = {e for e in entities if e.startswith("/computational/")}
    assert physical and computational
    archetypes: dict[str, set] = {}
    for ent, batch in _chunks(reader):
        for name in batch.schema.names:
            if ":" in name:
                archetypes.setdefault(ent, set()).add(name.split(":")[0])
    shapes = {"Boxes3D", "Cylinders3D", "Capsules3D", "Ellipsoids3D", "Mesh3D"}
    drawn = [e for e in physical if archetypes.get(e, set()) & shapes]
    # every drawable geom of the compiled model is there
    assert len(drawn) == result.model.ngeom
    moving = [e for e in physical if "Transform3D" in archetypes.get(e, set())]
    assert moving
    assert any(archetypes.get(e, set()) & {"Points3D", "LineStrips3D"} for e in computational)
    # the computed floors are the ones of the record (floors 2..4 for jhu-4story)
    assert recording.computed_floors(result.record.columns) == [2, 3, 4]


def test_blueprint_has_two_3d_views_and_time_series(rrd):
    path, _result = rrd
    reader = RrdReader(path)
    blueprints = reader.blueprints()
    assert blueprints, "the recording carries a default blueprint"
    views = []
    for _ent, batch in _chunks(reader, blueprints[0]):
        kind = _column(batch, "ViewBlueprint:class_identifier")
        if kind:
            views.append((kind[0][0] if isinstance(kind[0], list) else kind[0],
                          _column(batch, "ViewBlueprint:space_origin")[0],
                          (_column(batch, "ViewBlueprint:display_name") or [""])[0]))
    flat = [(k, o[0] if isinstance(o, list) else o, n[0] if isinstance(n, list) else n)
            for k, o, n in views]
    spatial = {o: n for k, o, n in flat if k == "3D"}
    assert set(spatial) == {"physical", "computational"}
    assert "exaggerated" in spatial["computational"]
    series = [o for k, o, _n in flat if k == "TimeSeries"]
    assert any("tracking" in o for o in series)
    assert any("hybrid_vs_reference" in o for o in series)
    assert any("interface" in o for o in series)
    assert any(k == "2D" and "force_displacement" in o for k, o, _n in flat)


def test_time_series_cover_the_whole_run(rrd):
    path, result = rrd
    reader = RrdReader(path)
    first, last = np.inf, -np.inf
    seen = 0
    for ent, batch in _chunks(reader):
        if not ent.startswith("/timeseries/") or "sim_time" not in batch.schema.names:
            continue
        if not any(n.endswith("Scalars:scalars") for n in batch.schema.names):
            continue
        t = batch.column("sim_time").to_numpy().astype("timedelta64[ns]").astype(np.int64) / 1e9
        first, last = min(first, t.min()), max(last, t.max())
        seen += 1
    assert seen >= 5
    dt = result.report["timing"]["dt_control_s"]
    assert first == pytest.approx(0.0, abs=2 * dt)
    assert last == pytest.approx(DURATION, abs=2 * dt)


def test_exaggeration_factor_is_round_and_visible():
    f = recording.exaggeration_factor(0.0098, 0.6)
    assert f == 10.0 and 0.1 <= f * 0.0098 / 0.6 <= 0.2
    assert recording.exaggeration_factor(0.0, 0.6) == 1.0
    assert recording.exaggeration_factor(1.0, 0.6) == 1.0


def test_rrd_verify(rrd):
    path, _ = rrd
    exe = recording.rerun_executable()
    if exe is None:
        pytest.skip("no rerun CLI in the wheel")
    out = subprocess.run([exe, "rrd", "verify", str(path)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]


def test_view_reports_missing_file_and_display(tmp_path, monkeypatch, capsys):
    assert recording.view(tmp_path / "nope.rrd") == 2
    f = tmp_path / "x.rrd"
    f.write_bytes(b"")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(recording.sys, "platform", "linux")
    assert recording.view(f) == 1
    assert "no display" in capsys.readouterr().err


def _all_geoms_result():
    """A made-up result whose physical half has one geom of every drawable type."""
    from types import SimpleNamespace

    import mujoco

    from vlab.record import Record

    spec = mujoco.MjSpec()
    spec.add_mesh(name="tet", uservert=[0, 0, 0, 0.1, 0, 0, 0, 0.1, 0, 0, 0, 0.1],
                  userface=[0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3])
    G = mujoco.mjtGeom
    spec.worldbody.add_geom(type=G.mjGEOM_PLANE, size=[1, 1, 0.1])
    body = spec.worldbody.add_body(name="floor1", pos=[0, 0, 0.5])
    body.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    for k, (gt, size) in enumerate([(G.mjGEOM_BOX, [0.1, 0.1, 0.1]), (G.mjGEOM_SPHERE, [0.05]),
                                    (G.mjGEOM_CAPSULE, [0.02, 0.1]),
                                    (G.mjGEOM_CYLINDER, [0.02, 0.1]),
                                    (G.mjGEOM_ELLIPSOID, [0.05, 0.03, 0.02])]):
        body.add_geom(type=gt, size=size + [0] * (3 - len(size)), pos=[0.2 * k, 0, 0], mass=1)
    body.add_geom(type=G.mjGEOM_MESH, meshname="tet", mass=1)
    model = spec.compile()
    n, dt = 500, 1e-3
    t = dt * np.arange(1, n + 1)
    cols = ["time", "comp.floor2.rel_disp", "hybrid.floor1.disp", "reference.floor1.disp",
            "reference.floor2.disp", "act.target", "act.command", "act.measured"]
    rec = Record(cols, n)
    for c in cols:
        rec.data[:, rec.col(c)] = t if c == "time" else 0.01 * np.sin(2 * np.pi * t)
    preset = SimpleNamespace(id="made-up", actuators=("act",), outputs=("floor1.disp",))
    return SimpleNamespace(record=rec, model=model, qpos=0.01 * np.sin(t)[:, None],
                           preset=preset, report={"timing": {"dt_control_s": dt}}), model


def test_every_geom_type_is_drawn(tmp_path):
    result, model = _all_geoms_result()
    path = recording.write_recording(result, tmp_path / "geoms.rrd")
    found = set()
    for ent, batch in _chunks(RrdReader(path)):
        if ent.startswith("/physical/"):
            found |= {n.split(":")[0] for n in batch.schema.names if ":" in n}
    assert {"Boxes3D", "Ellipsoids3D", "Capsules3D", "Cylinders3D", "Mesh3D",
            "Transform3D"} <= found
