"""A shake table's displacement drive: read, check, write, and put in place of the reference.

A lab that has iterated its drive (``vlab iterate``) plays the compensated
drive instead of the drift-free displacement reference of the motion
(:func:`vlab.loading.table.displacement_reference`): the table servo follows
the drive, its velocity feed-forward the drive's derivative. The target
acceleration (``table.target``) stays the motion's, so ``tracking.table``
still measures the table against the earthquake that was planned.

Where the table follows a computed support (its command is the ground part
plus the computed structure's displacement, computed during the test), the
drive replaces the **ground part** of the command; the computed part is still
added online:

* berkeley-insulator (:class:`~vlab.hybrid.displacement_partition.DisplacementPartition`):
  table command = drive + u_support (the velocity reference likewise);
* ub-3story (:class:`~vlab.hybrid.unified.UnifiedPartition`): table
  reference = ``w``·drive + the computed state, ``w`` the partition's
  ``table_ground_weight`` (``alpha_l + alpha_p·m_carried/m_p``).

A drive file is a CSV with a header ``time,drive``: time in s from 0 at the
loop step, the drive in m, one row per loop sample of the motion (the
motion's ``n_steps + 1`` samples). Its step and duration must match the
motion's to within 0.1 % of a step (it is the same time grid or it is the
wrong file).

The drive replaces the arrays *in place*: the compiled blocks of steps hold
the same arrays as the Python methods, so compiled and plain runs stay equal.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from vlab.errors import InputError

__all__ = ["read_drive", "write_drive", "drive_info", "reference_arrays", "apply_drive",
           "follows_computed_support", "ground_weight"]

#: the relative mismatch of step and duration a drive file may have (a tenth of a per cent of a step)
GRID_TOLERANCE = 1e-3


def read_drive(path, n_samples: int, dt: float) -> np.ndarray:
    """The drive (m) of a ``time,drive`` CSV, checked against the motion's loop grid.

    Parameters
    ----------
    path : str or Path
    n_samples : int
        Samples of the motion at the loop rate (steps + 1).
    dt : float
        Loop step, s.

    Raises
    ------
    InputError
        Unreadable file, wrong header, non-finite values, or a step or
        duration that is not the motion's (one line naming both).
    """
    path = Path(path)
    try:
        with open(path, encoding="utf-8") as fh:
            header = fh.readline().strip().lower().replace(" ", "")
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise InputError(f"--drive {str(path)!r}: cannot read it as a CSV of time (s), drive (m): "
                         f"{exc}") from None
    if header.split(",")[:2] != ["time", "drive"] or data.shape[1] < 2:
        raise InputError(f"--drive {str(path)!r}: expected a header 'time,drive' and two columns "
                         f"(time s, table displacement drive m)")
    t, d = data[:, 0], data[:, 1]
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(d))):
        raise InputError(f"--drive {str(path)!r}: a time or drive value is not a finite number")
    step = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    want = (n_samples - 1) * dt
    got = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    if (len(t) < 2 or abs(step - dt) > GRID_TOLERANCE * dt or abs(got - want) > GRID_TOLERANCE * dt
            or len(t) != n_samples):
        raise InputError(f"--drive {str(path)!r}: {len(t)} samples every {1e3 * step:.4g} ms "
                         f"({got:.4g} s); the motion needs {n_samples} every {1e3 * dt:.4g} ms "
                         f"({want:.4g} s) at the loop rate")
    return d.astype(float)


def write_drive(path, drive: np.ndarray, dt: float) -> Path:
    """Write ``time,drive`` (s, m) at the loop step; return the path."""
    path = Path(path)
    t = dt * np.arange(len(drive))
    np.savetxt(path, np.column_stack([t, drive]), delimiter=",", header="time,drive",
               comments="", fmt="%.9g")
    return path


def drive_info(path, drive: np.ndarray) -> dict:
    """What ``report.json`` says about a drive: its file, SHA-256, RMS and peak (m)."""
    entry = {"rms_m": float(np.sqrt(np.mean(np.square(drive)))),
             "peak_m": float(np.max(np.abs(drive)))}
    if path is not None:
        entry = {"path": str(path), "sha256": hashlib.sha256(Path(path).read_bytes()).hexdigest(),
                 **entry}
    return entry


def follows_computed_support(partition) -> bool:
    """True when the table's command is computed during the test (a ground part + a computed one)."""
    from vlab.hybrid.displacement_partition import DisplacementPartition
    return isinstance(partition, DisplacementPartition) or hasattr(partition, "table_ground_weight")


def ground_weight(partition) -> float:
    """The factor on the drive in the table's command: 1, or ub-3story's ``table_ground_weight``."""
    return float(getattr(partition, "table_ground_weight", 1.0))


def reference_arrays(partition, loading):
    """The table's displacement and velocity reference arrays a drive replaces, or None.

    jhu-4story and the shake-table kind with a force channel: the loading
    system's ``disp_ref``/``vel_ref``; a conventional shake-table test and a
    table under a computed support (berkeley-insulator): the partition's
    ``ground_disp``/``ground_vel`` (the ground part of the command); the
    unified partition (ub-3story): its ``ground_disp``, velocity None (the
    table's feed-forward differentiates the command itself).
    """
    for owner, names in ((loading, ("disp_ref", "vel_ref")), (partition, ("ground_disp", "ground_vel"))):
        if all(isinstance(getattr(owner, k, None), np.ndarray) for k in names):
            return tuple(getattr(owner, k) for k in names)
    if hasattr(partition, "table_ground_weight") and isinstance(
            getattr(partition, "ground_disp", None), np.ndarray):
        return partition.ground_disp, None
    return None


def apply_drive(partition, loading, drive: np.ndarray, dt: float, lab: str) -> None:
    """Put ``drive`` (m, one sample per loop sample) in place of the table's reference.

    The velocity feed-forward gets the drive's derivative (central differences).
    A table under a computed support gets it as the ground part of its command
    (module docstring).

    Raises
    ------
    InputError
        The lab has no table reference to replace.
    """
    arrays = reference_arrays(partition, loading)
    if arrays is None:
        raise InputError(f"--drive: {lab} has no table displacement reference to replace (an ideal "
                         f"table, or no table)")
    disp, vel = arrays
    if len(drive) != len(disp):
        raise InputError(f"--drive: {len(drive)} samples; the motion has {len(disp)} at the loop rate")
    if ground_weight(partition) == 0.0:
        raise InputError(f"--drive: {lab}'s table command has no ground part with these "
                         f"parameters (its weight alpha_l + alpha_p·m_carried/m_p is 0): a drive "
                         f"would not move the table")
    # (ub-3story's loading reads the same ground displacement for its cross-compensation lead)
    also = getattr(loading, "ground_disp", None)
    disp[:] = drive
    if isinstance(also, np.ndarray) and also is not disp and also.shape == disp.shape:
        also[:] = drive
    if vel is not None:
        vel[:] = np.gradient(drive, dt)
