"""Rerun recordings of a rehearsal: both halves of the test side by side.

This is the only module of vlab that imports :mod:`rerun`. A recording is
written *after* a run (nothing is logged inside the 1 ms loop) into one
``.rrd`` file through an explicit :class:`rerun.RecordingStream` (no global
state), with a default blueprint:

* top left, ``physical/``: every geom of the compiled MuJoCo model of the
  physical half, true scale, posed from the simulated joint positions at
  :data:`FRAME_RATE_HZ`;
* top right, ``computational/``: a lumped-mass stick model of the computed
  floors standing on the interface floor, their displacements relative to the
  interface floor multiplied by an exaggeration factor chosen so that the peak
  motion shows as about :data:`EXAGGERATED_SHARE` of a storey height (the
  factor is in the view title, the labels and ``computational/legend``);
  the reference (whole-structure) simulation is drawn as a grey ghost;
* below, ``timeseries/``: target, measured and tracking error, and the command,
  of every actuator and table; the interface forces; a normalised
  force–displacement loop of the interface floor; hybrid against reference
  for every named output of the preset.

Time is the ``sim_time`` duration timeline (seconds of simulated test time).
:func:`view` opens a recording in the viewer shipped with the rerun wheel.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any, Optional, Sequence

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from vlab.atomic import atomic_path

#: Name of the timeline that carries the simulated time, s.
TIMELINE = "sim_time"
#: Rate of the 3D frames (both halves), Hz. Time series keep every loop step.
FRAME_RATE_HZ = 100.0
#: Share of a storey height that the exaggerated peak computed motion fills.
EXAGGERATED_SHARE = 0.2
#: Entity roots.
PHYSICAL, COMPUTATIONAL, TIMESERIES = "physical", "computational", "timeseries"

_APP_ID = "vlab"
_TARGET = (90, 90, 90, 255)
_MEASURED = (31, 119, 180, 255)
_ERROR = (214, 39, 40, 255)
_COMMAND = (44, 160, 44, 255)
_HYBRID = (255, 127, 14, 255)
_REFERENCE = (31, 119, 180, 255)
_EXTRA = ((148, 103, 189, 255), (140, 86, 75, 255), (227, 119, 194, 255), (23, 190, 207, 255))
_FLOOR_COLOR = (230, 120, 40, 255)
_GHOST = (160, 160, 160, 140)


# ----------------------------------------------------------------------------------------------
# Small helpers (pure numpy, reusable by tests)
# ----------------------------------------------------------------------------------------------

def computed_floors(columns: Sequence[str]) -> list[int]:
    """Floors of the computational half, from the record's ``comp.floor{i}.rel_disp`` columns.

    Parameters
    ----------
    columns : sequence of str
        Column names of a :class:`vlab.record.Record`.

    Returns
    -------
    list of int
        Sorted floor numbers (1 = lowest mass above the ground).
    """
    pat = re.compile(r"^comp\.floor(\d+)\.rel_disp$")
    return sorted(int(m.group(1)) for c in columns if (m := pat.match(c)))


def exaggeration_factor(peak: float, storey_height: float,
                        share: float = EXAGGERATED_SHARE) -> float:
    """A round factor that shows a peak displacement as about ``share`` of a storey.

    Parameters
    ----------
    peak : float
        Largest absolute displacement to show, m.
    storey_height : float
        Height of a storey in the drawing, m.
    share : float
        Wanted ratio of the shown peak to the storey height.

    Returns
    -------
    float
        1, 1.5, 2, 3, 5 or 7.5 times a power of ten, the largest one at most
        ``share·storey_height/peak`` (so the peak shows as 2/3 of ``share`` to
        ``share`` of a storey), and never below 1 (a motion that is already
        visible is not shrunk).
    """
    if not (peak > 0 and math.isfinite(peak)):
        return 1.0
    raw = share * storey_height / peak
    if raw <= 1.0:
        return 1.0
    exp = math.floor(math.log10(raw))
    for mant in (7.5, 5.0, 3.0, 2.0, 1.5, 1.0):
        if mant * 10.0 ** exp <= raw * (1 + 1e-9):
            return mant * 10.0 ** exp
    return 10.0 ** exp  # pragma: no cover


def _fmt_factor(factor: float) -> str:
    return f"{factor:g}"


def _name(text: Optional[str], fallback: str) -> str:
    """An entity-path-safe name."""
    if not text:
        return fallback
    return re.sub(r"[^A-Za-z0-9_\-]", "_", text)


def _rgba(color) -> np.ndarray:
    return np.clip(np.round(np.asarray(color, float) * 255.0), 0, 255).astype(np.uint8)


def _xyzw(wxyz) -> np.ndarray:
    q = np.asarray(wxyz, float)
    return q[..., [1, 2, 3, 0]]


def _output_title(out: str) -> str:
    """A readable title for a named output such as ``floor2.abs_acc``."""
    m = re.match(r"^floor(\d+)\.(disp|abs_acc)$", out)
    if m:
        what = "displacement (m)" if m.group(2) == "disp" else "absolute acceleration (m/s²)"
        return f"floor {m.group(1)} {what}"
    unit = "m" if out.endswith("disp") else "m/s²" if out.endswith("acc") else "SI units"
    return f"{out} ({unit})"


def _unit(channel: str, quantity: str) -> str:
    """Unit hint for a loading channel's target/measured (``quantity='target'``) or command."""
    if "force" in channel:
        return "N"
    if channel.startswith("table"):
        return "m/s²" if quantity == "target" else "m"
    return "SI units"


# ----------------------------------------------------------------------------------------------
# Physical half
# ----------------------------------------------------------------------------------------------

def _geom_archetype(model: Any, g: int):
    """The rerun archetype drawing MuJoCo geom ``g`` in its own frame, or None."""
    T = mujoco.mjtGeom
    gtype = int(model.geom_type[g])
    size = np.asarray(model.geom_size[g], float)
    rgba = np.asarray(model.geom_rgba[g], float)
    matid = int(model.geom_matid[g])
    if matid >= 0:
        rgba = np.asarray(model.mat_rgba[matid], float)
    color = _rgba(rgba)
    if gtype == T.mjGEOM_PLANE:
        hx = size[0] if size[0] > 0 else 5.0
        hy = size[1] if size[1] > 0 else 5.0
        return rr.Boxes3D(half_sizes=[[hx, hy, 1e-3]], centers=[[0, 0, -1e-3]], colors=[color],
                          fill_mode="solid")
    if gtype == T.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode="solid")
    if gtype == T.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode="solid")
    if gtype == T.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=[color], fill_mode="solid")
    if gtype == T.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color],
                              fill_mode="solid")
    if gtype == T.mjGEOM_CAPSULE:  # rerun's capsule runs from z=0 to z=length
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]],
                             translations=[[0, 0, -size[1]]], colors=[color], fill_mode="solid")
    if gtype == T.mjGEOM_MESH:
        mid = int(model.geom_dataid[g])
        if mid < 0:
            return None
        v0, nv = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
        f0, nf = int(model.mesh_faceadr[mid]), int(model.mesh_facenum[mid])
        return rr.Mesh3D(vertex_positions=np.asarray(model.mesh_vert[v0:v0 + nv], np.float32),
                         triangle_indices=np.asarray(model.mesh_face[f0:f0 + nf], np.uint32),
                         albedo_factor=color)
    return None  # height fields and SDFs are not drawn


def _body_paths(model: Any) -> list[str]:
    names = []
    for b in range(model.nbody):
        nm = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
        names.append(f"{PHYSICAL}/{_name(nm, f'body{b}')}")
    return names


def _moving_bodies(model: Any) -> np.ndarray:
    moving = np.zeros(model.nbody, bool)
    for b in range(1, model.nbody):  # parents come before their children
        moving[b] = model.body_jntnum[b] > 0 or moving[model.body_parentid[b]]
    return moving


def _scene_bounds(model: Any, data: Any) -> tuple[np.ndarray, float]:
    """Centre and half-diagonal of the world bounding box of the non-plane geoms."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for g in range(model.ngeom):
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        rot = np.asarray(data.geom_xmat[g]).reshape(3, 3)
        aabb = np.asarray(model.geom_aabb[g], float)
        c = data.geom_xpos[g] + rot @ aabb[:3]
        half = np.abs(rot) @ aabb[3:]
        lo, hi = np.minimum(lo, c - half), np.maximum(hi, c + half)
    if not np.all(np.isfinite(lo)):
        return np.zeros(3), 1.0
    return 0.5 * (lo + hi), max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)


def _log_physical_static(rec: rr.RecordingStream, model: Any) -> tuple[list, np.ndarray, tuple]:
    """Log the geoms and fixed bodies of the physical half; return body paths, moving bodies, bounds."""
    rec.log(PHYSICAL, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    paths = _body_paths(model)
    for g in range(model.ngeom):
        arch = _geom_archetype(model, g)
        if arch is None:
            continue
        nm = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
        path = f"{paths[int(model.geom_bodyid[g])]}/{_name(nm, f'geom{g}')}"
        rec.log(path, rr.Transform3D(translation=model.geom_pos[g],
                                     quaternion=rr.Quaternion(xyzw=_xyzw(model.geom_quat[g]))),
                arch, static=True)
    data = mujoco.MjData(model)
    moving = _moving_bodies(model)
    mujoco.mj_kinematics(model, data)
    bounds = _scene_bounds(model, data)
    for b in np.flatnonzero(~moving)[1:]:  # fixed bodies: one static pose
        rec.log(paths[b], rr.Transform3D(translation=data.xpos[b],
                                         quaternion=rr.Quaternion(xyzw=_xyzw(data.xquat[b]))),
                static=True)
    return paths, np.flatnonzero(moving), bounds


def _send_physical_frames(rec: rr.RecordingStream, model: Any, data: Any, paths: list,
                          mov: np.ndarray, qpos: np.ndarray, frames: np.ndarray,
                          t_frames: np.ndarray) -> None:
    """Send the poses of the moving bodies at the given frames (rows of ``qpos``)."""
    if len(mov) == 0 or len(frames) == 0:
        return
    pos = np.empty((len(frames), len(mov), 3))
    quat = np.empty((len(frames), len(mov), 4))
    for j, n in enumerate(frames):
        data.qpos[:] = qpos[n]
        mujoco.mj_kinematics(model, data)
        pos[j] = data.xpos[mov]
        quat[j] = data.xquat[mov]
    index = [rr.TimeColumn(TIMELINE, duration=t_frames)]
    for k, b in enumerate(mov):
        rec.send_columns(paths[b], indexes=index,
                         columns=rr.Transform3D.columns(translation=pos[:, k],
                                                        quaternion=_xyzw(quat[:, k])))


# ----------------------------------------------------------------------------------------------
# Computational half
# ----------------------------------------------------------------------------------------------

def storey_height(model: Any, floor: int, default: float = 1.0) -> float:
    """Height of storey ``floor`` in the physical model (body ``floor{floor}`` above its parent).

    Parameters
    ----------
    model : mujoco.MjModel or None
        The compiled physical half.
    floor : int
        Floor number.
    default : float
        Returned when the model has no such body (or a non-positive offset).

    Returns
    -------
    float
        Height, m.
    """
    if model is None or floor < 1:
        return default
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"floor{floor}")
    if b < 0:
        return default
    h = float(model.body_pos[b][2])
    return h if h > 0 else default


def _stick_points(x: np.ndarray, factor: float, z: np.ndarray) -> np.ndarray:
    """Points of a stick model: exaggerated displacements ``x`` (frames × floors) at heights ``z``."""
    pts = np.zeros((len(x), len(z), 3))
    pts[:, :, 0] = factor * x
    pts[:, :, 2] = z
    return pts


def _log_stick_style(rec: rr.RecordingStream, path: str, color, radius: float, h: float,
                     labels=None) -> None:
    rec.log(path, rr.Points3D.from_fields(radii=[radius], colors=[color], labels=labels,
                                          show_labels=labels is not None), static=True)
    rec.log(f"{path}/storeys", rr.LineStrips3D.from_fields(colors=[color], radii=[0.012 * h]),
            static=True)


def _send_stick(rec: rr.RecordingStream, path: str, pts: np.ndarray,
                t_frames: np.ndarray) -> None:
    nf, k = pts.shape[:2]
    if nf == 0:
        return
    index = [rr.TimeColumn(TIMELINE, duration=t_frames)]
    rec.send_columns(path, indexes=index,
                     columns=rr.Points3D.columns(positions=pts.reshape(-1, 3)).partition(
                         np.full(nf, k)))
    strips = np.concatenate([np.zeros((nf, 1, 3)), pts], axis=1)
    rec.send_columns(f"{path}/storeys", indexes=index,
                     columns=rr.LineStrips3D.columns(strips=strips))


# ----------------------------------------------------------------------------------------------
# Time series
# ----------------------------------------------------------------------------------------------

def _send_series(rec: rr.RecordingStream, path: str, t: np.ndarray, series: Sequence[np.ndarray],
                 names: Sequence[str], colors: Sequence,
                 widths: Optional[Sequence[float]] = None) -> None:
    rec.log(path, rr.SeriesLines(names=list(names), colors=list(colors),
                                 widths=list(widths) if widths else [1.5] * len(names)),
            static=True)
    rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                     columns=rr.Scalars.columns(scalars=np.column_stack(series)))


def _force_channels(channels: Sequence[str]) -> list[str]:
    return [ch for ch in channels if "force" in ch]


# ----------------------------------------------------------------------------------------------
# The writer: before the run, rows as they come, after the run
# ----------------------------------------------------------------------------------------------

class RecordingWriter:
    """Logs a rehearsal into a :class:`rerun.RecordingStream` in three parts.

    :meth:`begin` logs what is known before the run (the geoms of the physical
    half, the styles of the time series, a first blueprint); :meth:`send_rows`
    sends the loop's rows ``a..b`` as blocks (time series of every row, 3D frames
    at the frame rate); :meth:`finish` adds what exists only after the run (the
    reference simulation, the hybrid outputs, the force–displacement loop, the
    exaggeration legend) and the final blueprint. :func:`write_recording` does
    the three at once after a run; :class:`vlab.live.LiveStream` calls
    :meth:`send_rows` from a second thread during the run. Either way the
    recording has the same entities on the same ``sim_time`` instants.

    Parameters
    ----------
    rec : rerun.RecordingStream
        Where to log (its sinks: a file, a viewer, or both).
    columns : sequence of str
        Columns of the rehearsal's :class:`vlab.record.Record` as the loop writes them.
    preset : vlab.labs.Preset or None
        Its ``actuators`` and ``outputs`` choose the plots.
    model : mujoco.MjModel or None
        The compiled physical half (None: no physical view).
    dt : float
        Control step, s (row ``n`` is at ``(n + 1)·dt``).
    frame_rate_hz : float
        Rate of the 3D frames, Hz (capped at the loop rate).
    """

    def __init__(self, rec: rr.RecordingStream, columns: Sequence[str], preset: Any, model: Any,
                 dt: float, frame_rate_hz: float = FRAME_RATE_HZ):
        self.rec, self.preset, self.model, self.dt = rec, preset, model, float(dt)
        self.columns = list(columns)
        self.stride = max(1, int(round(1.0 / (frame_rate_hz * self.dt))))
        col = {c: i for i, c in enumerate(self.columns)}
        # time series known before the run: (path, [(i, j)], names, colors, widths); a term
        # (i, j) is column i minus column j (j < 0: nothing subtracted)
        channels = [ch for ch in (getattr(preset, "actuators", None) or ())
                    if f"{ch}.target" in col]
        if not channels:
            channels = [c[: -len(".target")] for c in self.columns if c.endswith(".target")]
        self.channels = channels
        self.series: list[tuple] = []
        self.views: dict[str, Any] = {"tracking": [], "interface": [], "loop": None,
                                      "outputs": []}
        for ch in channels:
            it, im = col[f"{ch}.target"], col[f"{ch}.measured"]
            path = f"{TIMESERIES}/tracking/{_name(ch, 'channel')}"
            self.series.append((path, [(it, -1), (im, -1), (im, it)],
                                ["target", "measured", "error (measured − target)"],
                                [_TARGET, _MEASURED, _ERROR], [3.0, 1.5, 1.0]))
            self.views["tracking"].append((path, f"{ch} tracking ({_unit(ch, 'target')})"))
            if f"{ch}.command" in col:
                path = f"{TIMESERIES}/command/{_name(ch, 'channel')}"
                self.series.append((path, [(col[f"{ch}.command"], -1)], ["command"],
                                    [_COMMAND], [1.5]))
                self.views["tracking"].append((path, f"{ch} command ({_unit(ch, 'command')})"))
        # interface forces: what the computed storeys demand of the force-controlled channels
        # and what their load cells measure, and those actuators' oil-column forces; a lab
        # without a force-controlled channel shows the oil-column forces of all its actuators
        self.fch = _force_channels(channels)
        terms, names, colors, widths = [], [], [], []
        for ch in self.fch:
            terms += [(col[f"{ch}.target"], -1), (col[f"{ch}.measured"], -1)]
            names += [f"{ch} demand (computed storeys)", f"{ch} load cell"]
            colors += [_TARGET, _MEASURED]
            widths += [3.0, 1.5]
        owners = self.fch or channels
        extra = [c for c in self.columns if c.endswith(".force") and c[: -len(".force")] in owners]
        for j, c in enumerate(extra):
            terms.append((col[c], -1))
            names.append(f"{c[: -len('.force')]} oil column")
            colors.append(_EXTRA[j % len(_EXTRA)])
            widths.append(1.0)
        if terms:
            path = f"{TIMESERIES}/interface/forces"
            self.series.append((path, terms, names, colors, widths))
            self.views["interface"].append((path, "Interface forces between the halves (N)"))
        # computational half: the computed floors standing on the interface floor
        self.floors = computed_floors(self.columns)
        self.base = self.floors[0] - 1 if self.floors else 0
        self.h = storey_height(model, self.base if self.base >= 1 else 1)
        self.rel_idx = [col[f"comp.floor{i}.rel_disp"] for i in self.floors]
        self.z = np.array([(i - self.base) * self.h for i in self.floors])
        self.peak = 0.0
        self.factor: Optional[float] = None
        self._factors_used: set = set()
        self._phys = None
        self._phys_bounds = None
        self._comp_bounds = None
        self._frames: list[np.ndarray] = []

    # -- before the run ------------------------------------------------------------------------
    def begin(self, live: bool = False) -> None:
        """Log the static content; with ``live``, also a first blueprint of what streams live.

        Parameters
        ----------
        live : bool
            Send a blueprint of the views that fill during the run (the final one
            comes with :meth:`finish`).
        """
        rec = self.rec
        if self.model is not None:
            paths, mov, self._phys_bounds = _log_physical_static(rec, self.model)
            self._phys = (paths, mov, mujoco.MjData(self.model))
        for path, _terms, names, colors, widths in self.series:
            rec.log(path, rr.SeriesLines(names=list(names), colors=list(colors),
                                         widths=list(widths)), static=True)
        if self.floors:
            h, z = self.h, self.z
            base_name = f"floor {self.base}" if self.base >= 1 else "ground"
            rec.log(COMPUTATIONAL, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            rec.log(f"{COMPUTATIONAL}/interface_floor",
                    rr.Boxes3D(half_sizes=[[0.5 * h, 0.5 * h, 0.03 * h]],
                               colors=[(120, 150, 200, 255)], fill_mode="solid",
                               labels=[f"interface: {base_name} (physical, fixed base of this "
                                       f"view)"], show_labels=True),
                    static=True)
            rec.log(f"{COMPUTATIONAL}/undeformed",
                    rr.LineStrips3D([[[0, 0, 0], [0, 0, z[-1]]]], colors=[(200, 200, 200, 255)],
                                    radii=[0.004 * h]),
                    static=True)
            self._comp_bounds = (np.array([0.0, 0.0, 0.5 * z[-1]]), 0.6 * z[-1] + 0.5 * h)
        if live:
            rec.send_blueprint(self._blueprint(None, None), make_active=True, make_default=False)

    # -- rows of the run -----------------------------------------------------------------------
    def send_rows(self, data: np.ndarray, qpos: Optional[np.ndarray], t: np.ndarray, a: int,
                  b: int) -> None:
        """Send rows ``a..b-1`` of the loop's record: every row of the time series, 3D frames.

        Parameters
        ----------
        data : ndarray, shape (rows, columns)
            The record's table (``Record.data``; the loop's columns first).
        qpos : ndarray or None
            Joint positions of the physical half after every step.
        t : ndarray
            Simulated time of rows ``a..b-1``, s.
        a, b : int
            First row and one past the last row to send.
        """
        if b <= a:
            return
        rec = self.rec
        block = data[a:b]
        index = [rr.TimeColumn(TIMELINE, duration=t)]
        for path, terms, *_ in self.series:
            values = np.column_stack([block[:, i] - block[:, j] if j >= 0 else block[:, i]
                                      for i, j in terms])
            rec.send_columns(path, indexes=index, columns=rr.Scalars.columns(scalars=values))
        if self.rel_idx:
            self.peak = max(self.peak, float(np.max(np.abs(block[:, self.rel_idx]))))
        first = -(-a // self.stride) * self.stride
        frames = np.arange(first, b, self.stride)
        self._send_frames(data, qpos, frames, t[frames - a] if len(frames) else t[:0])

    def _set_factor(self) -> float:
        factor = exaggeration_factor(self.peak, self.h)
        if factor != self.factor:
            self.factor = factor
            _log_stick_style(self.rec, f"{COMPUTATIONAL}/hybrid", _FLOOR_COLOR, 0.08 * self.h,
                             self.h, labels=[f"floor {i} (×{_fmt_factor(factor)})"
                                             for i in self.floors])
        return factor

    def _send_frames(self, data, qpos, frames: np.ndarray, t_frames: np.ndarray) -> None:
        if len(frames) == 0:
            return
        self._frames.append(frames)
        if self._phys is not None and qpos is not None:
            ok = frames < len(qpos)
            paths, mov, mjdata = self._phys
            _send_physical_frames(self.rec, self.model, mjdata, paths, mov, np.asarray(qpos),
                                  frames[ok], t_frames[ok])
        if self.floors:
            factor = self._set_factor()
            self._factors_used.add(factor)
            _send_stick(self.rec, f"{COMPUTATIONAL}/hybrid",
                        _stick_points(data[frames][:, self.rel_idx], factor, self.z), t_frames)

    # -- after the run -------------------------------------------------------------------------
    def finish(self, result: Any, t: np.ndarray, play_state: Optional[str] = None) -> None:
        """Add what exists only after the run and the final blueprint.

        Parameters
        ----------
        result : vlab.rehearsal.Result
            The finished rehearsal (its record now has the outputs and the reference).
        t : ndarray
            Simulated time of every row, s.
        play_state : {None, "playing", "paused", "following"}
            How the viewer starts (None: the viewer's choice).
        """
        rec, record = self.rec, result.record
        n = len(t)
        sent = np.concatenate(self._frames) if self._frames else np.zeros(0, int)
        if self.rel_idx and n:
            self.peak = float(np.max(np.abs(record.data[:n][:, self.rel_idx])))
        if n and (len(sent) == 0 or sent[-1] != n - 1):  # the last row is always a frame
            last = np.array([n - 1])
            self._send_frames(record.data, result.qpos, last, t[last])
            sent = np.append(sent, n - 1)
        frames, t_frames = sent, t[sent] if n else np.zeros(0)
        factor = self._set_factor() if self.floors else 1.0
        if self.floors:
            h, z, floors, base = self.h, self.z, self.floors, self.base
            rel = record.data[:n][:, self.rel_idx]
            if len(self._factors_used - {factor}):
                # frames sent live with an earlier (larger) factor: send them again with the final
                # one (at equal times the viewer shows the later data)
                _send_stick(rec, f"{COMPUTATIONAL}/hybrid", _stick_points(rel[frames], factor, z),
                            t_frames)
            fac = _fmt_factor(factor)
            base_name = f"floor {base}" if base >= 1 else "ground"
            peak = self.peak
            legend = (f"# Computational half\n\nLumped-mass stick model of the computed floors "
                      f"{', '.join(str(i) for i in floors)} standing on the interface "
                      f"{base_name}.\n\nHorizontal displacements relative to the interface floor "
                      f"are drawn **×{fac} exaggerated**: the peak, {1e3 * peak:.3g} mm, shows as "
                      f"{100 * factor * peak / h:.0f} % of the storey height {h:g} m. Orange: "
                      f"hybrid test; grey: reference simulation of the whole structure; thin "
                      f"vertical line: undeformed.")
            rec.log(f"{COMPUTATIONAL}/legend", rr.TextDocument(legend, media_type="text/markdown"),
                    static=True)
            ref_cols = [f"reference.floor{i}.disp" for i in floors]
            if all(c in record for c in ref_cols) and len(frames):
                ref = np.column_stack([record[c] for c in ref_cols])
                bcol = f"reference.floor{base}.disp"
                if base >= 1 and bcol in record:
                    ref = ref - record[bcol][:, None]
                _log_stick_style(rec, f"{COMPUTATIONAL}/reference", _GHOST, 0.06 * h, h)
                _send_stick(rec, f"{COMPUTATIONAL}/reference",
                            _stick_points(ref[frames], factor, z), t_frames)
        self._log_loop(record, t, frames, t_frames)
        for out in list(getattr(result.preset, "outputs", None) or ()):
            hc, rc = f"hybrid.{out}", f"reference.{out}"
            if hc not in record or rc not in record:
                continue
            path = f"{TIMESERIES}/hybrid_vs_reference/{_name(out, 'output')}"
            _send_series(rec, path, t, [record[hc], record[rc]],
                         ["hybrid", "reference"], [_HYBRID, _REFERENCE], [3.0, 1.5])
            self.views["outputs"].append((path, _output_title(out)))
        rec.send_blueprint(self._blueprint(factor, play_state), make_active=True,
                           make_default=True)

    def _log_loop(self, record, t, frames, t_frames) -> None:
        """The force–displacement loop of the interface floor (normalised axes)."""
        rec, fch, base = self.rec, self.fch, self.base
        dcol = f"hybrid.floor{base}.disp"
        if not (fch and dcol in record and len(t) > 1):
            return
        force, disp = record[f"{fch[0]}.measured"], record[dcol]
        fmax = float(np.max(np.abs(force))) or 1.0
        dmax = float(np.max(np.abs(disp))) or 1.0
        xy = np.column_stack([disp / dmax, -force / fmax])  # 2D views have y downwards
        root = f"{TIMESERIES}/force_displacement"
        rec.log(f"{root}/axes", rr.LineStrips2D(
            [[[-1.1, 0], [1.1, 0]], [[0, -1.1], [0, 1.1]],
             [[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]],
            colors=[(150, 150, 150, 255), (150, 150, 150, 255), (210, 210, 210, 255)],
            radii=[0.004, 0.004, 0.002]), static=True)
        rec.log(f"{root}/ticks", rr.Points2D(
            [[0.0, 1.2], [0.0, -1.2]], radii=[0.001],
            labels=[f"→ floor {base} displacement (box edge = ±{1e3 * dmax:.3g} mm)",
                    f"↑ {fch[0]} load cell (box edge = ±{fmax:.4g} N)"],
            show_labels=True, colors=[(200, 200, 200, 255)]), static=True)
        rec.log(f"{root}/loop", rr.LineStrips2D([xy], colors=[(31, 119, 180, 255)],
                                                radii=[0.004]), static=True)
        if len(frames):
            rec.log(f"{root}/now", rr.Points2D.from_fields(radii=[0.03], colors=[_ERROR],
                                                          draw_order=[10.0]), static=True)
            rec.send_columns(f"{root}/now", indexes=[rr.TimeColumn(TIMELINE, duration=t_frames)],
                             columns=rr.Points2D.columns(positions=xy[frames]))
        self.views["loop"] = (root, f"{fch[0]} load cell against floor {base} displacement "
                                    f"(normalised; red dot = now)")

    def _blueprint(self, factor: Optional[float], play_state: Optional[str]) -> rrb.Blueprint:
        return _blueprint(factor, self.views, self._phys_bounds, self._comp_bounds, play_state)


# ----------------------------------------------------------------------------------------------
# Blueprint and entry points
# ----------------------------------------------------------------------------------------------

def _ts(path: str, title: str) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(origin=path, name=title,
                              plot_legend=rrb.PlotLegend(corner="LeftTop", visible=True))


def _eye(center, radius: float, distance: float = 2.6,
         toward=(0.35, -1.0, 0.35)) -> rrb.EyeControls3D:
    """An orbit camera looking at ``center`` from the front (−y), slightly above."""
    d = np.asarray(toward, float)
    d /= np.linalg.norm(d)
    c = np.asarray(center, float)
    return rrb.EyeControls3D(position=c + distance * radius * d, look_target=c, eye_up=[0, 0, 1])


def _blueprint(factor: Optional[float], views: dict, physical_bounds, computational_bounds,
               play_state: Optional[str]) -> rrb.Blueprint:
    phys = {"eye_controls": _eye(*physical_bounds)} if physical_bounds is not None else {}
    comp = {"eye_controls": _eye(*computational_bounds, distance=1.7)} \
        if computational_bounds else {}
    top = rrb.Horizontal(
        rrb.Spatial3DView(origin=PHYSICAL, name="Physical half (MuJoCo, true scale)", **phys),
        rrb.Spatial3DView(origin=COMPUTATIONAL,
                          name=f"Computational half (×{_fmt_factor(factor)} exaggerated)"
                          if factor is not None else
                          "Computational half (live; exaggeration in the labels)", **comp),
    )
    columns = []
    if views["tracking"]:
        columns.append(rrb.Grid(*[_ts(p, n) for p, n in views["tracking"]], grid_columns=2,
                                name="Loading system: tracking"))
    mid = [_ts(p, n) for p, n in views["interface"]]
    if views["loop"] is not None:
        root, title = views["loop"]
        mid.append(rrb.Spatial2DView(origin=root, name=title,
                                     visual_bounds=rrb.VisualBounds2D(x_range=[-1.3, 1.3],
                                                                      y_range=[-1.45, 1.45])))
    if mid:
        columns.append(rrb.Vertical(*mid, name="Interface"))
    if views["outputs"]:
        columns.append(rrb.Grid(*[_ts(p, n) for p, n in views["outputs"]], grid_columns=2,
                                name="Hybrid vs reference"))
    layout = rrb.Vertical(top, rrb.Horizontal(*columns), row_shares=[0.45, 0.55]) if columns \
        else top
    time_panel = {"play_state": play_state} if play_state else {}
    return rrb.Blueprint(layout, rrb.TimePanel(timeline=TIMELINE, state="collapsed", **time_panel),
                         rrb.SelectionPanel(state="collapsed"),
                         rrb.BlueprintPanel(state="collapsed"))


def write_recording(result: Any, path: str | os.PathLike, frame_rate_hz: float = FRAME_RATE_HZ,
                    play_state: Optional[str] = None) -> Path:
    """Write a rerun recording of both halves of a rehearsal to one ``.rrd`` file.

    Parameters
    ----------
    result : vlab.rehearsal.Result
        A finished rehearsal (its ``record``, ``model``, ``qpos`` and ``preset``).
    path : str or path-like
        The ``.rrd`` file to write (overwritten).
    frame_rate_hz : float
        Rate of the 3D frames, Hz (capped at the loop rate). Time series keep
        every loop step.
    play_state : {None, "playing", "paused", "following"}
        How the viewer starts: None lets the viewer choose (it plays from the
        start); ``"following"`` opens at the end of the run.

    Returns
    -------
    pathlib.Path
        The written file.

    Notes
    -----
    Entities: ``physical/<body>/<geom>`` (MuJoCo geoms as Boxes3D, Cylinders3D,
    Capsules3D, Ellipsoids3D or Mesh3D, body poses as Transform3D),
    ``computational/hybrid`` and ``computational/reference`` (stick models,
    Points3D and LineStrips3D), ``computational/legend`` (TextDocument with the
    exaggeration factor), ``timeseries/tracking/<channel>``,
    ``timeseries/command/<channel>``, ``timeseries/interface/forces``,
    ``timeseries/force_displacement/*`` (Spatial2D loop) and
    ``timeseries/hybrid_vs_reference/<output>``. Everything temporal is sent in
    blocks with :func:`rerun.send_columns` on the ``sim_time`` timeline.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    record = result.record
    t = np.asarray(record["time"], float)
    n = len(t)
    dt = (result.report or {}).get("timing", {}).get("dt_control_s") or (
        float(t[1] - t[0]) if n > 1 else 1e-3)
    lab = getattr(result.preset, "id", "vlab")
    rec = rr.RecordingStream(_APP_ID, send_properties=False)
    with atomic_path(path) as tmp:  # a kill mid-write never leaves a truncated .rrd
        rec.save(tmp)
        try:
            rec.send_recording_name(f"vlab rehearsal of {lab}")
            model = result.model if result.qpos is not None else None
            writer = RecordingWriter(rec, record.columns, result.preset, model, float(dt),
                                     frame_rate_hz)
            writer.begin()
            writer.send_rows(record.data, result.qpos, t, 0, n)
            writer.finish(result, t, play_state)
            rec.flush()
        finally:
            rec.disconnect()
    return path


def rerun_executable() -> Optional[str]:
    """Path of the ``rerun`` viewer/CLI binary shipped with the rerun-sdk wheel.

    Returns
    -------
    str or None
        The bundled binary, else a ``rerun`` found on ``PATH``, else None.
    """
    try:
        import rerun_cli  # the wheel's launcher package

        cand = Path(rerun_cli.__file__).with_name("rerun" + (".exe" if os.name == "nt" else ""))
        if cand.exists():
            return str(cand)
    except ImportError:  # pragma: no cover
        pass
    return shutil.which("rerun")


def has_display() -> bool:
    """Whether a native window can be opened (X11/Wayland on Linux; always on macOS/Windows).

    Returns
    -------
    bool
    """
    if sys.platform.startswith("linux") or "bsd" in sys.platform:
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def view(path: str | os.PathLike, web: bool = False, port: Optional[int] = None) -> int:
    """Open a recording in the rerun viewer and wait until it is closed.

    Parameters
    ----------
    path : str or path-like
        The ``.rrd`` file written by :func:`write_recording` (or ``--record``).
    web : bool
        Serve the web viewer on localhost only instead of a native window (see
        :class:`vlab.live.WebViewer`; no internet needed); its address is
        printed on one line; stop it with Ctrl-C.
    port : int, optional
        Web viewer (HTTP) port (default: a free one). The data (gRPC) port is
        always a free one, so several viewers run at once.

    Returns
    -------
    int
        0 on success, 2 if the file does not exist, 1 if no viewer or no
        display is available, otherwise the viewer's exit status.

    Raises
    ------
    vlab.errors.InputError
        If ``port`` is out of range or taken.
    """
    p = Path(path)
    if not p.is_file():
        print(f"vlab view: no such recording {str(p)!r}; expected an .rrd file written by "
              f"'vlab rehearse --record FILE.rrd'", file=sys.stderr)
        return 2
    if not web and not has_display():
        print("vlab view: no display available (DISPLAY/WAYLAND_DISPLAY unset) for the native "
              f"viewer; use 'vlab view {p} --web' and open the printed address in a browser",
              file=sys.stderr)
        return 1
    exe = rerun_executable()
    if exe is None:
        print("vlab view: the rerun viewer binary was not found (pip install rerun-sdk)",
              file=sys.stderr)
        return 1
    if web:
        from vlab.live import WebViewer, check_port
        viewer = WebViewer(p, port=check_port(port))
        print(f"vlab view: web viewer of {p} (data on port {viewer.grpc_port}; Ctrl-C to stop): "
              f"{viewer.url}", flush=True)
        return viewer.wait()
    try:
        return subprocess.call([exe, str(p)])
    except KeyboardInterrupt:
        return 0
