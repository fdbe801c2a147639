"""Return maps from samples (pure numpy): the finite-difference Jacobian, its eigenvalues, restricted coordinates.

A return (Poincaré) map P takes the state at a section to the state at the next crossing of it. Around a point
x* with P(x*) = x'* (the fixed point when x'* = x*), forward differences give the Jacobian column by column:
J e_i = (P(x* + delta e_i) - P(x*)) / delta. Its eigenvalues decide the stability of a periodic orbit through x*
(all inside the unit circle: asymptotically stable).

A map restricted to a few coordinates r = h(x) (Razavi et al.'s (alpha, gamma, theta_y_dot, v), Definition 21)
follows from the same samples (forward or central differences; central ones cancel the second-order term):
with dR the changes of r at the section and dR' those at the next crossing, the
least-squares J_r = dR' dR^+ is the restricted map's Jacobian when the next r depends on the present r alone
(the invariance of M_P, Corollary 19); its residual says how far that holds.
"""

from __future__ import annotations

import numpy as np


def forward_difference_jacobian(base_next: np.ndarray, perturbed_next: np.ndarray, delta: float) -> np.ndarray:
    """(n, m) Jacobian from P(x*) (n,) and the m rows P(x* + delta e_i) (m, n): column i is their difference / delta."""
    perturbed_next = np.atleast_2d(np.asarray(perturbed_next, dtype=float))
    return (perturbed_next - np.asarray(base_next, dtype=float)[None, :]).T / float(delta)


def central_difference_jacobian(plus_next: np.ndarray, minus_next: np.ndarray, delta: float) -> np.ndarray:
    """(n, m) Jacobian from the rows P(x* + delta e_i) and P(x* - delta e_i) (m, n): (plus - minus) / (2 delta)."""
    plus_next, minus_next = np.atleast_2d(plus_next), np.atleast_2d(minus_next)
    return (np.asarray(plus_next, dtype=float) - np.asarray(minus_next, dtype=float)).T / (2.0 * float(delta))


def eigen_summary(jacobian: np.ndarray) -> list:
    """The eigenvalues of a square Jacobian, largest magnitude first: dicts of real, imag, magnitude, angle_rad."""
    values = np.linalg.eigvals(np.asarray(jacobian, dtype=float))
    magnitudes = _magnitudes(values)
    order = np.argsort(-magnitudes, kind="stable")
    return [
        {
            "real": float(values[i].real),
            "imag": float(values[i].imag),
            "magnitude": float(magnitudes[i]),
            "angle_rad": float(np.angle(values[i])),
        }
        for i in order
    ]


def restricted_jacobian(r_now: np.ndarray, r_next: np.ndarray, r_base_now: np.ndarray, r_base_next: np.ndarray):
    """(J_r, relative residual): the least-squares Jacobian of r_next against r_now over the perturbed samples.

    ``r_now`` (m, k) are the restricted coordinates of the m perturbed section states, ``r_next`` (m, k) at their
    next crossings, ``r_base_*`` (k,) the unperturbed ones. The residual is ||dR' - J_r dR|| / ||dR'||.
    """
    d_now = np.asarray(r_now, dtype=float) - np.asarray(r_base_now, dtype=float)[None, :]
    d_next = np.asarray(r_next, dtype=float) - np.asarray(r_base_next, dtype=float)[None, :]
    solution, *_ = np.linalg.lstsq(d_now, d_next, rcond=None)
    jacobian = solution.T
    fit = d_now @ jacobian.T
    scale = float(np.linalg.norm(d_next))
    return jacobian, float(np.linalg.norm(d_next - fit) / scale) if scale > 0.0 else 0.0


def dominant_magnitude(jacobian: np.ndarray) -> float:
    """The spectral radius: the largest eigenvalue magnitude."""
    return float(np.max(_magnitudes(np.linalg.eigvals(np.asarray(jacobian, dtype=float)))))


def _magnitudes(values) -> np.ndarray:
    """|lambda| of each eigenvalue, computed one way for every caller.

    numpy's and Python's complex abs can differ in the last bit, and the summary's order and the dominant
    magnitude must agree exactly.
    """
    return np.array([abs(complex(v)) for v in np.atleast_1d(values)], dtype=float)


def null_space_basis(matrix: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """(n, n - rank) orthonormal basis of the null space of ``matrix`` (m, n), from its SVD."""
    matrix = np.atleast_2d(np.asarray(matrix, dtype=float))
    _, s, vt = np.linalg.svd(matrix)
    rank = int(np.sum(s > tol * max(1.0, float(s[0]) if len(s) else 1.0)))
    return vt[rank:].T.copy()
