"""The path rule's ideal steps in compiled blocks (:class:`~.path.PathLoading`).

``loading.ideal = "path"`` with several channels
(:class:`~vlab.hybrid.multi_actuator_partition.MultiActuatorPartition`) or one
(:class:`~vlab.hybrid.benchmark_partition.DisplacementInterfacePartition`) on
a matrix integrator: per step the partition's targets, the devices' law
(:func:`~vlab.devices.kernel.devices_command`), the driven joints' path from
the committed interface state, the physics substeps and the holding forces
(:mod:`.path`'s kernels), commit and record — the plain steps' arithmetic in
the same arrays, handed over by name (:class:`PathIO`), so that the plain
steps can take over after a block.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vlab.devices.kernel import devices_command, devices_record, devices_sense
from vlab.devices.mr_damper import CURRENT
from vlab.hybrid.benchmark_partition import interface_commit, interface_propose, interface_record
from vlab.hybrid.loop import STEP_CONTROLLER, STEP_DIVERGED, STEP_OK, end_of_step
from vlab.hybrid.multi_actuator_partition import (multi_partition_commit, multi_partition_propose,
                                                  multi_partition_record)
from vlab.jit import njit

from .compiled import partition_kernels
from .path import path_holding_forces, path_substeps, set_path


class PathIO(NamedTuple):
    """The loading system's arrays (:class:`~.path.PathLoading`) and the integrator's state."""

    targets: np.ndarray
    interface: np.ndarray
    x0: np.ndarray              # scratch: the path's start (the committed interface state)
    v0: np.ndarray
    v1: np.ndarray              # scratch: its end velocity (the predicted one)
    iface: np.ndarray           # int64: each channel's numerical DOF
    x: np.ndarray               # the integrator's committed displacement, velocity …
    v: np.ndarray
    v_pred: np.ndarray          # … and predicted velocity
    columns: np.ndarray         # the loading system's record columns


def block(loading, partition, rows: np.ndarray, qpos: np.ndarray, watchdogs):
    """``run(start, stop) -> (n_done, status)`` for a :class:`~.path.PathLoading`, or None.

    Parameters
    ----------
    loading : PathLoading
    partition : MultiActuatorPartition or DisplacementInterfacePartition
    rows : ndarray
        The record's data.
    qpos : ndarray
        The loop's joint-position history.
    watchdogs : vlab.watchdogs.Watchdogs or None
    """
    run_kernels = partition_kernels(loading, partition, watchdogs)
    if run_kernels is None or loading._integ is None:
        return None
    single, multi, pcols, wd, _monitor = run_kernels
    sp = loading.specimen
    integ = loading._integ
    io = PathIO(loading.targets, loading.interface, loading._x0, loading._v0, loading._v1,
                loading._iface, integ.x, integ.v, integ.v_pred,
                np.asarray(loading._record_columns, dtype=np.int64))
    targets = np.zeros(len(loading.channels))
    dt = float(loading.dt)

    def run(start: int, stop: int) -> tuple[int, int]:
        return steps(start, stop, single, multi, pcols, dt, io, sp.kernel, sp.dev, sp.path,
                     sp.data.qfrc_applied, wd, targets, rows, qpos)
    return run


@njit
def steps(start, stop, single, multi, pcols, dt, io, specimen, dev, path, qfrc, watchdogs,
          targets, rows, qpos):
    """Steps ``start … stop − 1``; ``(n_done, status)`` (:mod:`vlab.hybrid.loop`).

    Parameters
    ----------
    single, multi : tuple or None
        The partition's kernel: one of them (one channel, several).
    pcols : ndarray
        The partition's record columns.
    dt : float
        Control step, s.
    io : PathIO
    specimen : tuple
        :attr:`vlab.specimen.Specimen.kernel`.
    dev : DeviceSet
    path : PathSet
    qfrc : ndarray
        MuJoCo's ``qfrc_applied``.
    """
    n_ch = targets.size
    c = io.columns
    data_qpos = specimen[4]
    for n in range(start, stop):
        t = (n + 1) * dt
        if single is not None:                                      # 1–3 targets
            interface_propose(single, targets)
        if multi is not None:
            multi_partition_propose(multi, targets)
        if not devices_command(dev, n, t):                          # 4 the devices' law
            return n, STEP_CONTROLLER
        for i in range(n_ch):                                       # 5 the path
            k = io.iface[i]
            io.targets[i] = targets[i]
            io.x0[i] = io.x[k]
            io.v0[i] = io.v[k]
            io.v1[i] = io.v_pred[k]
        set_path(path, io.x0, io.v0, io.targets, io.v1)
        if not path_substeps(specimen, dev, path, qfrc):            # 6 physics
            return n, STEP_DIVERGED
        path_holding_forces(specimen, dev, path, qfrc)              # 7 the holding forces
        for j in range(dev.current.size):
            dev.current[j] = dev.states[j][CURRENT]
        devices_sense(dev, n)
        for i in range(n_ch):
            io.interface[i] = path.holding[i]
        row = rows[n]                                               # 8 commit, 9 record
        if single is not None:
            interface_commit(single, n, io.interface[0])
            interface_record(single, n, row)
        if multi is not None:
            multi_partition_commit(multi, n, io.interface)
            multi_partition_record(multi, pcols, n, row)
        for i in range(n_ch):
            j = 4 * i
            row[c[j]], row[c[j + 1]] = io.targets[i], io.targets[i]
            row[c[j + 2]], row[c[j + 3]] = data_qpos[path.qadr[i]], io.interface[i]
        if dev.stroke.size > 0:
            devices_record(dev, row)
        qpos[n, :] = data_qpos
        status = end_of_step(n, True, targets, io.interface, watchdogs)
        if status != STEP_OK:
            return n + 1, status
    return stop, STEP_OK
