"""A user-written MIMO controller for the three coupled actuators of lehigh-3story.

The three actuators of the Lehigh braced frame push on one specimen, so each
one's force moves the others' pistons. Without compensation their servo-loops
lag by ~13 ms and the test goes unstable within three seconds. This controller
drives all three together (``channels``) with the inverse of the coupled model
that vlab identified on the virtual set-up and hands it in ``reset(plant)``:
``plant.ss`` is a python-control state space from the three commands to the
three LVDTs. With ``G(s) = C (sI − A)⁻¹ B = G₀ + G₁ s + G₂ s² + …``
(``G_k = −C A^{−(k+1)} B``), the inverse series ``G(s)⁻¹ = H₀ + H₁ s + H₂ s² + …``
(``H₀ = G₀⁻¹``, ``H_k = −H₀ Σ_{j=1..k} G_j H_{k−j}``) gives the command

    u = H₀ r + H₁ ṙ + H₂ r̈ + H₃ r⃛

for the target vector ``r``; the off-diagonal terms of the 3 × 3 matrices
``H_k`` remove the coupling. ``r`` and its rates are those of the polynomial
through the last five target vectors, taken half a step back (the command is
held over the step). Plain Python and numpy, no vlab internals.

Run it:  python examples/lehigh_mimo_controller.py
Test it: pytest examples/
"""

import numpy as np

import vlab


def derivative_weights(n_points: int, order: int, at: float) -> np.ndarray:
    """Weights ``W[k, j]``: the k-th derivative, at ``at`` steps, of the polynomial through the
    last ``n_points`` samples (sample j taken j steps back), in units of 1/stepᵏ."""
    times = -np.arange(n_points, dtype=float)
    w = np.zeros((order + 1, n_points))
    for j in range(n_points):
        poly = np.polynomial.Polynomial.fit(times, np.eye(n_points)[j], n_points - 1, domain=[-1, 1],
                                            window=[-1, 1])
        for k in range(order + 1):
            w[k, j] = poly.deriv(k)(at) if k else poly(at)
    return w


class ModelInverseMimo:
    """Third-order inverse of the identified coupled actuator model (feed-forward only).

    Parameters
    ----------
    order : int
        Highest derivative of the target used (1 to 3).
    """

    name = "model-inverse-mimo"
    channels = ("act1", "act2", "act3")

    def __init__(self, order: int = 3):
        self.order = order

    def reset(self, plant):
        """Design from ``plant.ss`` (commands → LVDTs) and the loop step ``plant.dt``."""
        a, b, c = (np.asarray(m, float) for m in (plant.ss.A, plant.ss.B, plant.ss.C))
        a_inv = np.linalg.inv(a)
        g = [-c @ np.linalg.matrix_power(a_inv, k + 1) @ b for k in range(self.order + 1)]
        h = [np.linalg.inv(g[0])]
        for k in range(1, self.order + 1):
            h.append(-h[0] @ sum(g[j] @ h[k - j] for j in range(1, k + 1)))
        steps = derivative_weights(self.order + 2, self.order, -0.5)
        # u = Σ_j M_j r_{k−j}: the model inverse applied to the interpolated derivatives
        self.weights = [sum(h[k] * steps[k, j] / plant.dt ** k for k in range(self.order + 1))
                        for j in range(self.order + 2)]
        self.history = None

    def step(self, t, targets, measured):
        """The three commands, m."""
        if self.history is None:
            self.history = [targets.copy()] * len(self.weights)
        self.history = [targets.copy()] + self.history[:-1]
        return sum(w @ r for w, r in zip(self.weights, self.history))


if __name__ == "__main__":
    lab = vlab.load_lab("lehigh-3story")
    for label, comp in (("none", "none"), ("model-inverse-mimo (this example)", ModelInverseMimo())):
        r = lab.rehearse(compensator=comp, duration=6, seed=1)
        delays = ", ".join(f"{ch} {r.tracking[ch].delay_ms:6.2f} ms" for ch in lab.channels)
        print(f"{label:<36} {r.status:<9} delays: {delays}"
              + (f"  ({r.abort_reason})" if r.abort_reason else ""))
