"""Dihedral angle of a hinge and its gradient, vectorised with numpy.

A hinge is (p0, p1, p2, p3): the shared edge p0→p1, p2 the wing on its left, p3 on its
right (seen from +z at rest). The angle is 0 when flat and positive when the wings fold
toward +z (the sheet's top side becomes concave).
"""

from __future__ import annotations

import numpy as np


def hinge_angles(q: np.ndarray, hinge_ids: np.ndarray) -> np.ndarray:
    """(H,) signed dihedral angles (rad) of the hinges for positions q: (N, 3)."""
    theta, _ = hinge_angles_and_gradients(q, hinge_ids, with_gradients=False)
    return theta


def hinge_angles_and_gradients(
    q: np.ndarray, hinge_ids: np.ndarray, with_gradients: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """Angles (H,) and gradients (H, 4, 3) of θ with respect to the hinge's four particles.

    θ = −atan2((n̂A × n̂B)·ê, n̂A·n̂B) with nA = e × (p2 − p0), nB = (p3 − p0) × e;
    gradients after Bridson et al. 2003 (they sum to zero, so momentum is kept).
    """
    p0, p1, p2, p3 = (q[hinge_ids[:, k]] for k in range(4))
    e = p1 - p0
    e_len = np.linalg.norm(e, axis=1)
    na = np.cross(e, p2 - p0)
    nb = np.cross(p3 - p0, e)
    na2 = np.maximum(np.sum(na * na, axis=1), 1e-30)
    nb2 = np.maximum(np.sum(nb * nb, axis=1), 1e-30)
    na_hat = na / np.sqrt(na2)[:, None]
    nb_hat = nb / np.sqrt(nb2)[:, None]
    e_hat = e / np.maximum(e_len, 1e-30)[:, None]
    sin_t = np.sum(np.cross(na_hat, nb_hat) * e_hat, axis=1)
    cos_t = np.sum(na_hat * nb_hat, axis=1)
    theta = -np.arctan2(sin_t, cos_t)
    if not with_gradients:
        return theta, None
    ga = na / na2[:, None]
    gb = nb / nb2[:, None]
    g2 = e_len[:, None] * ga
    g3 = e_len[:, None] * gb
    g0 = (np.sum((p2 - p1) * e_hat, axis=1)[:, None] * ga + np.sum((p3 - p1) * e_hat, axis=1)[:, None] * gb)
    g1 = -(np.sum((p2 - p0) * e_hat, axis=1)[:, None] * ga + np.sum((p3 - p0) * e_hat, axis=1)[:, None] * gb)
    return theta, np.stack([g0, g1, g2, g3], axis=1)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles folded into [-π, π)."""
    return (a + np.pi) % (2 * np.pi) - np.pi
