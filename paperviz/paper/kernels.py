"""Numba kernels: the hot loop of the sheet solver (XPBD, Gauss–Seidel in colour order).

Same algorithm as paperviz.paper.reference, one constraint at a time.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, fastmath=False, boundscheck=False)
def _solve_distances(q, w, ids, rest, compliance, lam, h2):
    # XPBD distance: C = |xa − xb| − L, Δλ = (−C − α̃λ)/(wa + wb + α̃), α̃ = α/h².
    for k in range(ids.shape[0]):
        a = ids[k, 0]
        b = ids[k, 1]
        dx = q[a, 0] - q[b, 0]
        dy = q[a, 1] - q[b, 1]
        dz = q[a, 2] - q[b, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        alpha = compliance[k] / h2
        denom = w[a] + w[b] + alpha
        if denom <= 0.0 or length < 1e-12:
            continue
        dl = (-(length - rest[k]) - alpha * lam[k]) / denom
        lam[k] += dl
        s = dl / length
        q[a, 0] += w[a] * s * dx
        q[a, 1] += w[a] * s * dy
        q[a, 2] += w[a] * s * dz
        q[b, 0] -= w[b] * s * dx
        q[b, 1] -= w[b] * s * dy
        q[b, 2] -= w[b] * s * dz


@numba.njit(cache=True, fastmath=True, boundscheck=False)
def _solve_rigid_distances(q, w, ids, rest):
    # PBD distance with zero compliance (the seed paper's model): Δλ = −C/(wa + wb).
    for k in range(ids.shape[0]):
        a = ids[k, 0]
        b = ids[k, 1]
        dx = q[a, 0] - q[b, 0]
        dy = q[a, 1] - q[b, 1]
        dz = q[a, 2] - q[b, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        wa = w[a]
        wb = w[b]
        denom = (wa + wb) * length
        if denom <= 0.0:
            continue
        s = (rest[k] - length) / denom
        q[a, 0] += wa * s * dx
        q[a, 1] += wa * s * dy
        q[a, 2] += wa * s * dz
        q[b, 0] -= wb * s * dx
        q[b, 1] -= wb * s * dy
        q[b, 2] -= wb * s * dz


@numba.njit(cache=True, fastmath=False, boundscheck=False)
def _solve_hinges(q, w, ids, rest, stiffness, lam, h2):
    # XPBD dihedral: C = θ − θ0, gradients after Bridson et al. 2003 (see hinge.py).
    g = np.empty((4, 3))
    for k in range(ids.shape[0]):
        i0 = ids[k, 0]
        i1 = ids[k, 1]
        i2 = ids[k, 2]
        i3 = ids[k, 3]
        ex = q[i1, 0] - q[i0, 0]
        ey = q[i1, 1] - q[i0, 1]
        ez = q[i1, 2] - q[i0, 2]
        e_len = math.sqrt(ex * ex + ey * ey + ez * ez)
        if e_len < 1e-12:
            continue
        ux, uy, uz = ex / e_len, ey / e_len, ez / e_len
        ax = q[i2, 0] - q[i0, 0]
        ay = q[i2, 1] - q[i0, 1]
        az = q[i2, 2] - q[i0, 2]
        bx = q[i3, 0] - q[i0, 0]
        by = q[i3, 1] - q[i0, 1]
        bz = q[i3, 2] - q[i0, 2]
        # nA = e × a, nB = b × e
        nax = ey * az - ez * ay
        nay = ez * ax - ex * az
        naz = ex * ay - ey * ax
        nbx = by * ez - bz * ey
        nby = bz * ex - bx * ez
        nbz = bx * ey - by * ex
        na2 = nax * nax + nay * nay + naz * naz
        nb2 = nbx * nbx + nby * nby + nbz * nbz
        if na2 < 1e-30 or nb2 < 1e-30:
            continue
        inv_na = 1.0 / math.sqrt(na2)
        inv_nb = 1.0 / math.sqrt(nb2)
        cx = nay * nbz - naz * nby
        cy = naz * nbx - nax * nbz
        cz = nax * nby - nay * nbx
        sin_t = (cx * ux + cy * uy + cz * uz) * inv_na * inv_nb
        cos_t = (nax * nbx + nay * nby + naz * nbz) * inv_na * inv_nb
        theta = -math.atan2(sin_t, cos_t)
        c = theta - rest[k]
        c = (c + math.pi) % (2.0 * math.pi) - math.pi
        # Projections of the wings on the edge, measured from each end.
        a_on_e = ax * ux + ay * uy + az * uz
        b_on_e = bx * ux + by * uy + bz * uz
        ga = 1.0 / na2
        gb = 1.0 / nb2
        s0a = (a_on_e - e_len) * ga
        s0b = (b_on_e - e_len) * gb
        s1a = -a_on_e * ga
        s1b = -b_on_e * gb
        g[0, 0] = s0a * nax + s0b * nbx
        g[0, 1] = s0a * nay + s0b * nby
        g[0, 2] = s0a * naz + s0b * nbz
        g[1, 0] = s1a * nax + s1b * nbx
        g[1, 1] = s1a * nay + s1b * nby
        g[1, 2] = s1a * naz + s1b * nbz
        g[2, 0] = e_len * ga * nax
        g[2, 1] = e_len * ga * nay
        g[2, 2] = e_len * ga * naz
        g[3, 0] = e_len * gb * nbx
        g[3, 1] = e_len * gb * nby
        g[3, 2] = e_len * gb * nbz
        w0, w1, w2, w3 = w[i0], w[i1], w[i2], w[i3]
        denom = (
            w0 * (g[0, 0] ** 2 + g[0, 1] ** 2 + g[0, 2] ** 2)
            + w1 * (g[1, 0] ** 2 + g[1, 1] ** 2 + g[1, 2] ** 2)
            + w2 * (g[2, 0] ** 2 + g[2, 1] ** 2 + g[2, 2] ** 2)
            + w3 * (g[3, 0] ** 2 + g[3, 1] ** 2 + g[3, 2] ** 2)
        )
        if stiffness[k] <= 0.0:
            continue  # a hinge with no stiffness resists nothing
        alpha = 1.0 / (stiffness[k] * h2)
        denom += alpha
        dl = (-c - alpha * lam[k]) / denom
        lam[k] += dl
        for d in range(3):
            q[i0, d] += w0 * dl * g[0, d]
            q[i1, d] += w1 * dl * g[1, d]
            q[i2, d] += w2 * dl * g[2, d]
            q[i3, d] += w3 * dl * g[3, d]


@numba.njit(cache=True, fastmath=False, boundscheck=False)
def step_kernel(
    q, qd, w, grip_ids, grip_from, grip_to,
    dist_ids, dist_rest, dist_compliance,
    rigid, hinge_ids, hinge_rest, hinge_stiffness, solve_hinges,
    gravity, drag_rate, dt, substeps, iterations,
    prev, lam_d, lam_h,
):
    """One time step dt of `substeps` XPBD substeps, in place on q, qd: (N, 3)."""
    h = dt / substeps
    h2 = h * h
    decay = math.exp(-drag_rate * h)
    n = q.shape[0]
    for s in range(substeps):
        u = (s + 1.0) / substeps
        for i in range(n):
            for d in range(3):
                prev[i, d] = q[i, d]
            if w[i] > 0.0:
                qd[i, 2] -= h * gravity
                for d in range(3):
                    qd[i, d] *= decay
                    q[i, d] += h * qd[i, d]
        for j in range(grip_ids.shape[0]):
            for d in range(3):
                q[grip_ids[j], d] = grip_from[j, d] + u * (grip_to[j, d] - grip_from[j, d])
        lam_d[:] = 0.0
        lam_h[:] = 0.0
        for _ in range(iterations):
            if rigid:
                _solve_rigid_distances(q, w, dist_ids, dist_rest)
            else:
                _solve_distances(q, w, dist_ids, dist_rest, dist_compliance, lam_d, h2)
            if solve_hinges:
                _solve_hinges(q, w, hinge_ids, hinge_rest, hinge_stiffness, lam_h, h2)
        for i in range(n):
            for d in range(3):
                qd[i, d] = (q[i, d] - prev[i, d]) / h
