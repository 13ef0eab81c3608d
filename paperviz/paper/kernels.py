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


@numba.njit(cache=True, inline="always")
def _hinge_frame(q, i0, i1, i2, i3):
    """Edge e = p1 − p0, wings a = p2 − p0 and b = p3 − p0, and the normals nA = e × a,
    nB = b × e of the hinge (p0, p1, p2, p3), as 15 scalars (see hinge.py)."""
    ex = q[i1, 0] - q[i0, 0]
    ey = q[i1, 1] - q[i0, 1]
    ez = q[i1, 2] - q[i0, 2]
    ax = q[i2, 0] - q[i0, 0]
    ay = q[i2, 1] - q[i0, 1]
    az = q[i2, 2] - q[i0, 2]
    bx = q[i3, 0] - q[i0, 0]
    by = q[i3, 1] - q[i0, 1]
    bz = q[i3, 2] - q[i0, 2]
    return (
        ex, ey, ez, ax, ay, az, bx, by, bz,
        ey * az - ez * ay, ez * ax - ex * az, ex * ay - ey * ax,
        by * ez - bz * ey, bz * ex - bx * ez, bx * ey - by * ex,
    )


@numba.njit(cache=True, fastmath=False, boundscheck=False)
def _solve_hinges(q, w, ids, rest, stiffness, lam, h2):
    # XPBD dihedral: C = θ − θ0, gradients after Bridson et al. 2003 (see hinge.py).
    g = np.empty((4, 3))
    for k in range(ids.shape[0]):
        i0 = ids[k, 0]
        i1 = ids[k, 1]
        i2 = ids[k, 2]
        i3 = ids[k, 3]
        ex, ey, ez, ax, ay, az, bx, by, bz, nax, nay, naz, nbx, nby, nbz = _hinge_frame(q, i0, i1, i2, i3)
        e_len = math.sqrt(ex * ex + ey * ey + ez * ez)
        if e_len < 1e-12:
            continue
        ux, uy, uz = ex / e_len, ey / e_len, ez / e_len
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


@numba.njit(cache=True, boundscheck=False)
def hinge_angle_kernel(q, ids, out):
    """Signed dihedral angle (rad) of every hinge into out: (H,); see hinge.py."""
    for k in range(ids.shape[0]):
        ex, ey, ez, _ax, _ay, _az, _bx, _by, _bz, nax, nay, naz, nbx, nby, nbz = _hinge_frame(
            q, ids[k, 0], ids[k, 1], ids[k, 2], ids[k, 3]
        )
        e_len = math.sqrt(ex * ex + ey * ey + ez * ez)
        cx = nay * nbz - naz * nby
        cy = naz * nbx - nax * nbz
        cz = nax * nby - nay * nbx
        sin_t = (cx * ex + cy * ey + cz * ez) / max(e_len, 1e-30)
        cos_t = nax * nbx + nay * nby + naz * nbz
        out[k] = -math.atan2(sin_t, cos_t)


@numba.njit(cache=True, boundscheck=False)
def fold_scan_kernel(q, hinge_ids, hinge_rest, fold_hinges, fold_neighbours, creased, min_angle, min_ratio, folds, ratio):
    """Fold angle and concentration of every grid edge; returns the ids past both thresholds.

    folds, ratio: (F,) outputs. An edge counts if not creased, |fold| ≥ min_angle and
    |fold| ≥ min_ratio × the larger |fold| of its parallel neighbours.
    """
    theta = np.empty(hinge_ids.shape[0])
    hinge_angle_kernel(q, hinge_ids, theta)
    for h in range(theta.shape[0]):
        d = theta[h] - hinge_rest[h]
        theta[h] = (d + math.pi) % (2.0 * math.pi) - math.pi
    nf = fold_hinges.shape[0]
    for f in range(nf):
        folds[f] = 0.5 * (theta[fold_hinges[f, 0]] + theta[fold_hinges[f, 1]])
    hits = []
    for f in range(nf):
        m = 0.0
        for j in range(2):
            g = fold_neighbours[f, j]
            if g >= 0:
                m = max(m, abs(folds[g]))
        ratio[f] = abs(folds[f]) / m if m > 1e-9 else np.inf
        if not creased[fold_hinges[f, 0]] and abs(folds[f]) >= min_angle and ratio[f] >= min_ratio:
            hits.append(f)
    return np.array(hits, dtype=np.int64)


@numba.njit(cache=True, boundscheck=False)
def edge_curvature_kernel(q, nx, ny, ix0, iy0, dix, diy, count):
    """Mean signed curvature (1/m) of the grid edge starting at (ix0, iy0), stepping (dix, diy).

    Positive when the sheet's top side is convex along it (see shapes.py); the top normal at
    a node is the cross product of its grid tangents (central differences, one-sided at the
    border), as in shapes.top_normals.
    """
    num = 0.0
    den = 0.0
    for j in range(1, count - 1):
        ix = ix0 + j * dix
        iy = iy0 + j * diy
        i = iy * nx + ix
        ip = (iy - diy) * nx + (ix - dix)
        inx = (iy + diy) * nx + (ix + dix)
        # Grid tangents at node i for the normal.
        xa = ix + 1 if ix + 1 < nx else ix
        xb = ix - 1 if ix > 0 else ix
        ya = iy + 1 if iy + 1 < ny else iy
        yb = iy - 1 if iy > 0 else iy
        tx0 = q[iy * nx + xa, 0] - q[iy * nx + xb, 0]
        tx1 = q[iy * nx + xa, 1] - q[iy * nx + xb, 1]
        tx2 = q[iy * nx + xa, 2] - q[iy * nx + xb, 2]
        ty0 = q[ya * nx + ix, 0] - q[yb * nx + ix, 0]
        ty1 = q[ya * nx + ix, 1] - q[yb * nx + ix, 1]
        ty2 = q[ya * nx + ix, 2] - q[yb * nx + ix, 2]
        n0 = tx1 * ty2 - tx2 * ty1
        n1 = tx2 * ty0 - tx0 * ty2
        n2 = tx0 * ty1 - tx1 * ty0
        nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        if nn < 1e-12:
            continue
        a0 = q[i, 0] - q[ip, 0]
        a1 = q[i, 1] - q[ip, 1]
        a2 = q[i, 2] - q[ip, 2]
        b0 = q[inx, 0] - q[i, 0]
        b1 = q[inx, 1] - q[i, 1]
        b2 = q[inx, 2] - q[i, 2]
        la = max(math.sqrt(a0 * a0 + a1 * a1 + a2 * a2), 1e-12)
        lb = max(math.sqrt(b0 * b0 + b1 * b1 + b2 * b2), 1e-12)
        ell = 0.5 * (la + lb)
        # −(t̂₂ − t̂₁)·n̂ / ℓ, weighted by ℓ
        num += -((b0 / lb - a0 / la) * n0 + (b1 / lb - a1 / la) * n1 + (b2 / lb - a2 / la) * n2) / nn
        den += ell
    return num / den if den > 0.0 else 0.0
