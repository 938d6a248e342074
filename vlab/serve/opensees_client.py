"""An OpenSees (openseespy) model of a lab's numerical substructure, driving ``vlab serve``.

Built from ``vlab describe LAB --json`` alone (what a user's own model would
hold): a 1-D model, one node per substructure DOF with its lumped mass; the
stiffness and damping matrices as ``zeroLength`` elements with ``Elastic``
materials (stiffness ``E``, damping ``eta``) between every pair of DOFs
(``−K_ij``, ``−C_ij``) and from every DOF to the ground (row sums); one
``genericClient`` element on the interface nodes (``-dof 1`` each) served by
vlab. The ground motion loads the substructure's masses
(``UniformExcitation``) and, as a nodal load, the specimen's masses
(``−m ι ü_g``: the specimen does not feel the ground, its inertia share is
the client's to apply).

Requires the ``opensees`` extra (``pip install 'vlab[opensees]'``; Debian
needs ``libgfortran5 liblapack3 libblas3``). Run as a script it writes the
nodal displacements to a ``.npy`` file (what the tests do in a subprocess)::

    python -m vlab.serve.opensees_client describe.json ground.npy DT PORT out.npy
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

__all__ = ["build_model", "run_analysis", "INTEGRATORS", "ALGORITHMS"]


#: the integrators this builder sets up (OpenSees arguments)
INTEGRATORS = {"NewmarkExplicit": ("NewmarkExplicit", 0.5), "AlphaOS": ("AlphaOS", 1.0),
               "Newmark": ("Newmark", 0.5, 0.25), "HHT": ("HHT", 0.9),
               "GeneralizedAlpha": ("GeneralizedAlpha", 1.0, 0.8),
               "CentralDifference": ("CentralDifference",)}
#: the solution algorithms (implicit integrators only; explicit ones always use Linear)
ALGORITHMS = ("Linear", "Newton", "KrylovNewton")


def build_model(desc: dict, ground_acc: np.ndarray, dt: float, port: int, host: str = "127.0.0.1",
                integrator: str = "NewmarkExplicit", algorithm: str = "Linear",
                iterations: int = 3):
    """Build the numerical substructure in OpenSees (after ``ops.wipe()``).

    Parameters
    ----------
    desc : dict
        ``vlab describe LAB --json`` (``substructure``, ``specimen``, ``interface``).
    ground_acc : ndarray
        Ground acceleration at every client step, m/s² (``ground_acc[k]`` at ``t = k·dt``).
    dt : float
        Client time step, s.
    port : int
        The port ``vlab serve`` listens on.
    host : str
        Its address.
    integrator : str
        One of :data:`INTEGRATORS`: ``NewmarkExplicit`` (γ = 0.5), ``AlphaOS``
        (α = 1), ``CentralDifference``, ``Newmark`` (average acceleration), ``HHT``
        (α = 0.9) or ``GeneralizedAlpha`` (α_m = 1, α_f = 0.8).
    algorithm : str
        One of :data:`ALGORITHMS`; ``Newton`` and ``KrylovNewton`` run
        ``test FixedNumIter iterations``.
    iterations : int
        Iterations per step of the Newton algorithms (0: ``test NormDispIncr 1e-12 25``,
        to convergence).

    Returns
    -------
    module
        ``openseespy.opensees``, ready to ``analyze``.
    """
    import openseespy.opensees as ops
    sub, spec = desc["substructure"], desc["specimen"]
    M, C, K = (np.asarray(sub[k], float) for k in ("mass", "damping", "stiffness"))
    iota = np.asarray(sub["ground_influence"], float)
    iface = list(sub["interface_index"])
    m_spec = np.asarray(spec["mass"], float)
    n = M.shape[0]
    if np.any(np.abs(M - np.diag(np.diag(M))) > 0):
        raise ValueError("this builder takes a lumped (diagonal) mass matrix")
    ops.wipe()
    ops.model("basic", "-ndm", 1, "-ndf", 1)
    ops.node(0, 0.0)
    ops.fix(0, 1)
    for i in range(n):
        ops.node(i + 1, 0.0)
        ops.mass(i + 1, float(M[i, i]))
    tag = 0

    def link(i: int, j: int, k: float, c: float) -> None:
        nonlocal tag
        if k == 0.0 and c == 0.0:
            return
        tag += 1
        ops.uniaxialMaterial("Elastic", tag, float(k), float(c))
        ops.element("zeroLength", tag, j, i, "-mat", tag, "-dir", 1)

    for i in range(n):
        link(i + 1, 0, float(K[i].sum()), float(C[i].sum()))
        for j in range(i + 1, n):
            link(i + 1, j + 1, -float(K[i, j]), -float(C[i, j]))
    nodes = [i + 1 for i in iface]
    args = ["-node", *nodes]
    for _ in nodes:
        args += ["-dof", 1]
    ops.element("genericClient", tag + 1, *args, "-server", int(port), host)
    ag = [float(a) for a in ground_acc]
    ops.timeSeries("Path", 1, "-dt", float(dt), "-values", *ag)
    ops.pattern("UniformExcitation", 1, 1, "-accel", 1)
    ops.timeSeries("Path", 2, "-dt", float(dt), "-values", *ag)
    ops.pattern("Plain", 2, 2)
    for a, node in enumerate(nodes):
        ops.load(node, -float(m_spec[a] @ np.ones(len(nodes))) * float(iota[iface[a]]))
    ops.constraints("Plain")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator {integrator!r}: one of {', '.join(INTEGRATORS)}")
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm {algorithm!r}: one of {', '.join(ALGORITHMS)}")
    ops.integrator(*INTEGRATORS[integrator])
    if algorithm == "Linear":
        ops.algorithm("Linear")
    elif iterations > 0:
        ops.test("FixedNumIter", int(iterations))
        ops.algorithm(algorithm)
    else:                       # iterations ≤ 0: to convergence (displacement increment norm)
        ops.test("NormDispIncr", 1e-12, 25)
        ops.algorithm(algorithm)
    ops.analysis("Transient")
    return ops


def run_analysis(desc: dict, ground_acc: np.ndarray, dt: float, port: int,
                 host: str = "127.0.0.1", integrator: str = "NewmarkExplicit",
                 algorithm: str = "Linear", iterations: int = 3) -> dict:
    """Run the whole motion against a served lab; end the test (``DIE``).

    Parameters
    ----------
    desc : dict
        ``vlab describe LAB --json``.
    ground_acc : ndarray
        Ground acceleration at every client step, m/s².
    dt : float
        Client step, s.
    port : int
        The server's port.
    host : str
        The server's address.
    integrator, algorithm, iterations
        As :func:`build_model`.

    Returns
    -------
    dict
        ``disp`` (steps, n_dof) relative displacements after every step, m;
        ``wall_s`` and ``cpu_s`` (this process) of the analysis; ``steps``.
    """
    ops = build_model(desc, ground_acc, dt, port, host, integrator, algorithm, iterations)
    n = np.asarray(desc["substructure"]["mass"]).shape[0]
    steps = len(ground_acc) - 1
    disp = np.zeros((steps, n))
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(steps):
        if ops.analyze(1, float(dt)) != 0:
            raise RuntimeError(f"OpenSees analysis failed at step {k + 1}")
        for i in range(n):
            disp[k, i] = ops.nodeDisp(i + 1, 1)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    ops.wipe()          # the genericClient's destructor sends DIE
    return {"disp": disp, "wall_s": wall, "cpu_s": cpu, "steps": steps}


def main(argv=None) -> int:
    """Script entry: describe.json ground.npy DT PORT out.npy [--integrator I] [--algorithm A]."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("describe")
    ap.add_argument("ground")
    ap.add_argument("dt", type=float)
    ap.add_argument("port", type=int)
    ap.add_argument("out")
    ap.add_argument("--integrator", default="NewmarkExplicit", choices=list(INTEGRATORS))
    ap.add_argument("--algorithm", default="Linear", choices=list(ALGORITHMS))
    ap.add_argument("--iterations", type=int, default=3)
    a = ap.parse_args(argv)
    with open(a.describe) as fh:
        desc = json.load(fh)
    res = run_analysis(desc, np.load(a.ground), a.dt, a.port, integrator=a.integrator,
                       algorithm=a.algorithm, iterations=a.iterations)
    np.save(a.out, res["disp"])
    print(json.dumps({"wall_s": res["wall_s"], "steps": res["steps"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
