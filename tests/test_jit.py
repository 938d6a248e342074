"""The compiled kernels against their plain-Python source (vlab.jit).

Each kernel is compiled by numba from a plain-Python function, kept as
``kernel.py_func``; here both run on the same inputs and must agree to
rounding (1e-12 relative: the same operations in the same order; only libm
and the compiler's instruction choice may differ in the last bit). The whole
loop is checked once end to end: a short lehigh-3story rehearsal with
``VLAB_JIT=0`` (every kernel interpreted) in a subprocess against the compiled
run, 1e-9 relative on every metric of the report.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from vlab import jit
from vlab.controllers.mimo_model_based import _step as mimo_step
from vlab.devices.damper_control import _biquad_step, _lqg_step
from vlab.devices.mr_damper import MRDamper, damper_advance, damper_force
from vlab.loading.sensors import read_channels

needs_numba = pytest.mark.skipif(not jit.ENABLED, reason="numba not installed or VLAB_JIT=0")


def close(a, b, rtol=1e-12):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.allclose(a, b, rtol=rtol, atol=rtol * max(1e-300, float(np.max(np.abs(b)))))


@needs_numba
def test_mr_damper_compiled_equals_plain_python_over_a_random_history():
    rng = np.random.default_rng(3)
    compiled, plain = MRDamper(), MRDamper()
    h = 1.0 / 8192
    v = 0.0
    for k in range(4000):
        if k % 400 == 0:                       # a new command: the currents move
            volts = float(rng.uniform(-1.0, 5.0))
            compiled.set_command(volts)
            plain.set_command(volts)
        v1 = v + float(rng.normal(0.0, 2e-3))   # a rough stroke velocity, m/s
        damper_advance(compiled.state, compiled.const, v, v1, h)
        damper_advance.py_func(plain.state, plain.const, v, v1, h)
        v = v1
        f_c = damper_force(compiled.state, compiled.const, 1e-3, v)
        f_p = damper_force.py_func(plain.state, plain.const, 1e-3, v)
        assert close(f_c, f_p), (k, f_c, f_p)
    assert close(compiled.state, plain.state)
    assert abs(compiled.current) > 0.1          # the history did drive the coil


@needs_numba
def test_sensor_channels_compiled_equal_plain_python():
    rng = np.random.default_rng(5)
    sd = rng.normal(size=7)
    idx = np.array([0, 3, 6], dtype=np.int64)
    scale = np.array([1.0, 2.5e4, -1.0])
    res = np.array([0.0, 1e-3, 0.5])
    noise = rng.normal(size=(4, 3))
    out = [np.zeros(3) for _ in range(4)]
    read_channels(sd, idx, scale, res, noise, 2, out[0], out[1])
    read_channels.py_func(sd, idx, scale, res, noise, 2, out[2], out[3])
    assert np.array_equal(out[0], out[2]) and np.array_equal(out[1], out[3])
    assert out[1][2] % 0.5 == 0.0               # quantised to its step


@needs_numba
def test_controller_kernels_compiled_equal_plain_python():
    rng = np.random.default_rng(11)
    nz, ny, nf = 6, 3, 2
    mats = [rng.normal(size=s) * 0.3 for s in
            ((nz, nz), (nz, nf), (ny, nz), (ny, nf), (nz, ny), (nf, nz))]
    runs = []
    for kernel in (_lqg_step, _lqg_step.py_func):
        bufs = [np.zeros(nz), np.zeros(nz), np.zeros(nz), np.zeros(ny), np.zeros(ny),
                np.zeros(nf), np.zeros(nf)]
        started, outs = False, []
        for k in range(50):
            started = kernel(*mats, *bufs, started, np.sin(0.1 * k + np.arange(ny)),
                             np.cos(0.2 * k + np.arange(nf)))
            outs.append(bufs[6].copy())
        runs.append(np.array(outs))
    assert close(runs[0], runs[1])

    coef = np.array([0.02, 0.04, 0.02, -1.56, 0.64])
    res = []
    for kernel in (_biquad_step, _biquad_step.py_func):
        y, s1, s2, outs = np.zeros(3), np.zeros(3), np.zeros(3), []
        for k in range(50):
            kernel(coef, np.sin(0.3 * k + np.arange(3)), y, s1, s2)
            outs.append(y.copy())
        res.append(np.array(outs))
    assert close(res[0], res[1])

    m, nx, order = 3, 5, 4
    shapes = ((m, order * m), (nx, nx), (nx, m), (m, nx), (nx, m), (m, nx + m))
    gains = [rng.normal(size=s) * 0.2 for s in shapes]
    res = []
    for kernel in (mimo_step, mimo_step.py_func):
        hist, out, uff = np.zeros((order, m)), np.zeros(m), np.zeros(m)
        st = [np.zeros(nx), np.zeros(m), np.zeros(nx), np.zeros(m), np.zeros(m), np.zeros(m),
              np.zeros(nx), np.zeros(nx), np.zeros(nx + m), np.zeros(m)]
        outs = []
        for k in range(40):
            kernel(hist, np.sin(0.1 * k + np.arange(m)), np.cos(0.1 * k + np.arange(m)), out,
                   gains[0], uff, gains[1], gains[2], gains[3], gains[4], gains[5], *st,
                   1e-3, True)
            outs.append(out.copy())
        res.append(np.array(outs))
    assert close(res[0], res[1])


_REPORT = """
import json, sys
from vlab.rehearsal import rehearse
from vlab.sweep import TIMING_COLUMNS, flatten_report
r = rehearse("lehigh-3story", seed=4, duration=0.6)
json.dump({k: v for k, v in flatten_report(r.report).items() if k not in TIMING_COLUMNS}, sys.stdout)
"""


@needs_numba
@pytest.mark.slow
def test_lehigh_rehearsal_compiled_equals_the_plain_python_loop():
    """MR dampers, substeps, LQG, prefilter, MIMO controller and sensors: all kernels at once."""
    runs = {}
    for flag in ("1", "0"):
        env = dict(os.environ, VLAB_JIT=flag)
        out = subprocess.run([sys.executable, "-c", _REPORT], env=env, capture_output=True,
                             text=True, timeout=600, check=True)
        runs[flag] = json.loads(out.stdout)
    assert runs["1"].keys() == runs["0"].keys() and len(runs["1"]) > 10
    for key, v in runs["1"].items():
        ref = runs["0"][key]
        if isinstance(ref, str):
            assert v == ref, key
        else:
            assert abs(v - ref) <= 1e-9 * max(abs(ref), 1e-12), (key, v, ref)
