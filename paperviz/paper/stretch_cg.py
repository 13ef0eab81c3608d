"""Every distance of the sheet solved together each substep, by preconditioned conjugate gradients.

The line solver (stretch.py) solves each grid line of edges exactly, then the next: a block
Gauss–Seidel that removes a sheet-wide stretch error only slowly, so a trial's sheet kept
stretching by 1–2 % where the hand whips it or holds it taut (docs/physics.md, "Where the
stretch is left"). bench/direct.py showed that solving the XPBD system of all the distances at
once, each substep,

    (J W Jᵀ + α̃) Δλ = −C,   Δx = W Jᵀ Δλ,

holds the stretch under 0.1 % on both grids. A sparse factorisation costs tens of ms a step;
this module solves the same system by conjugate gradients, with the lines as its
preconditioner (block Jacobi: each line's tridiagonal block solved exactly, the Thomas
algorithm of stretch._chain), until no edge is predicted to stretch more than `tol` (a
strain), at most `max_iterations` times. The system is the one Goldenthal et al. (2007)
factor in their fast projection; conjugate gradients on it are the matrix-free way.

The edges are the grid lines' (`line_table`): rows, columns and both diagonal families, each
line a chain of edges of one rest length, the edges numbered line after line; an edge whose
ends are both held has no direction (nrm 0) and no constraint, so no loop branches on it. The
first Gauss–Newton step of a substep starts from the last substep's multipliers (`warm`: the
sheet's tension changes little in 0.2 ms; the solver zeroes them at each 1 ms step), and a
further step is taken only where the first left an edge stretched past NEWTON_SLACK × tol (the
swing's whip turns an edge too fast for one linearisation); a step that would move a particle
further than MAX_MOVE edges is scaled down.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from paperviz.paper.reference import grid_lines

MAX_MOVE = 0.25  # the most a Gauss–Newton step moves a particle, in shortest edges
NEWTON_STEPS = 4  # at most, per substep: the first is enough unless the grip jumped or the sheet whips
NEWTON_SLACK = 2.0  # a further step only where an edge is still stretched past this × tol


def line_table(nx: int, ny: int, hx: float, hy: float) -> tuple[np.ndarray, np.ndarray]:
    """((L, 3) int64 [first particle, stride, particles], (L,) m the rest length of its edges):
    every line of edges of an nx × ny grid of spacing hx, hy (reference.grid_lines)."""
    lines = [line for line in grid_lines(nx, ny) if len(line) >= 2]
    table = np.array([(line[0], line[1] - line[0], len(line)) for line in lines], dtype=np.int64).reshape(-1, 3)
    rest = np.where(table[:, 1] == 1, hx, np.where(table[:, 1] == nx, hy, math.hypot(hx, hy)))
    return table, rest.astype(np.float64)


# fastmath is left off: with it, the same source gave a different run when freshly compiled and
# when loaded from numba's cache (a trial's outcome with it), and a run must not depend on that.
@numba.njit(cache=True, boundscheck=False)
def _ends(lines, edges):
    """(E,) first and (E,) second particle of every edge, line after line."""
    first = np.empty(edges, dtype=np.int64)
    second = np.empty(edges, dtype=np.int64)
    e = 0
    for line in range(lines.shape[0]):
        i = lines[line, 0]
        stride = lines[line, 1]
        for _ in range(lines[line, 2] - 1):
            first[e] = i
            second[e] = i + stride
            e += 1
            i += stride
    return first, second


@numba.njit(cache=True, boundscheck=False)
def _moves(first, second, w, nrm, lam, y):
    """y = W Jᵀ λ: each particle's move for the edges' multipliers λ (an inactive edge has nrm 0)."""
    y[:] = 0.0
    for e in range(first.shape[0]):
        i = first[e]
        j = second[e]
        f = lam[e]
        fx = nrm[0, e] * f
        fy = nrm[1, e] * f
        fz = nrm[2, e] * f
        y[i, 0] -= fx
        y[i, 1] -= fy
        y[i, 2] -= fz
        y[j, 0] += fx
        y[j, 1] += fy
        y[j, 2] += fz
    for i in range(y.shape[0]):
        wi = w[i]
        y[i, 0] *= wi
        y[i, 1] *= wi
        y[i, 2] *= wi


@numba.njit(cache=True, boundscheck=False)
def _apply(first, second, w, nrm, p, alpha, y, out):
    """out = (J W Jᵀ + α̃) p; returns p · out (y: (N, 3) scratch, left as W Jᵀ p)."""
    _moves(first, second, w, nrm, p, y)
    pap = 0.0
    for e in range(first.shape[0]):
        i = first[e]
        j = second[e]
        s = (nrm[0, e] * (y[j, 0] - y[i, 0]) + nrm[1, e] * (y[j, 1] - y[i, 1]) + nrm[2, e] * (y[j, 2] - y[i, 2])
             + alpha * p[e])
        out[e] = s
        pap += p[e] * s
    return pap


@numba.njit(cache=True, boundscheck=False)
def _precondition(lines, pivot, lower, r, z):
    """z = P⁻¹ r, P the lines' tridiagonal blocks (factored by _linearise); returns r · z."""
    e0 = 0
    rz = 0.0
    for line in range(lines.shape[0]):
        m = lines[line, 2] - 1
        prev = r[e0]
        z[e0] = prev
        for e in range(e0 + 1, e0 + m):
            prev = r[e] - lower[e - 1] * prev
            z[e] = prev
        last = e0 + m - 1
        nxt = z[last] * pivot[last]
        z[last] = nxt
        rz += r[last] * nxt
        for e in range(last - 1, e0 - 1, -1):
            nxt = z[e] * pivot[e] - lower[e] * nxt
            z[e] = nxt
            rz += r[e] * nxt
        e0 += m
    return rz


@numba.njit(cache=True, boundscheck=False)
def _linearise(q, w, lines, rest, alpha, nrm, c, pivot, lower):
    """Each edge's direction nrm and constraint c = |d| − rest (both 0 where both ends are
    held), the lines' blocks factored (pivot: 1 / the eliminated diagonal; lower: the
    off-diagonal times the pivot above it); returns the largest |c|."""
    e = 0
    worst = 0.0
    for line in range(lines.shape[0]):
        i = lines[line, 0]
        stride = lines[line, 1]
        length_rest = rest[line]
        for k in range(lines[line, 2] - 1):
            j = i + stride
            if w[i] + w[j] > 0.0:
                dx = q[j, 0] - q[i, 0]
                dy = q[j, 1] - q[i, 1]
                dz = q[j, 2] - q[i, 2]
                length = math.sqrt(dx * dx + dy * dy + dz * dz)
                inv = 1.0 / length if length > 0.0 else 0.0
                nrm[0, e] = dx * inv
                nrm[1, e] = dy * inv
                nrm[2, e] = dz * inv
                c[e] = length - length_rest
                worst = max(worst, abs(c[e]))
            else:
                nrm[0, e] = 0.0
                nrm[1, e] = 0.0
                nrm[2, e] = 0.0
                c[e] = 0.0
            d = w[i] + w[j] + alpha
            if k > 0:
                off = -w[i] * (nrm[0, e - 1] * nrm[0, e] + nrm[1, e - 1] * nrm[1, e] + nrm[2, e - 1] * nrm[2, e])
                lower[e - 1] = off * pivot[e - 1]
                d -= off * lower[e - 1]
            pivot[e] = 1.0 / d if d > 0.0 else 0.0
            e += 1
            i = j
        if e > 0:
            lower[e - 1] = 0.0
    return worst


@numba.njit(cache=True, boundscheck=False)
def project_all(q, w, lines, rest, alpha, tol, max_iterations, newton, scratch, y, warm):
    """Up to `newton` Gauss–Newton steps of the XPBD system of every line edge together, in
    place on q (N, 3); w (N,) inverse masses (0 held); alpha the edges' compliance over h²;
    each solved by preconditioned CG until every active edge's predicted strain is below tol
    (at most max_iterations); a further step only while an edge is stretched past
    NEWTON_SLACK × tol, and undone if it left the worst edge worse than it found it. scratch: (11, E) float64, y: (N, 3) float64; warm: (E,) the
    multipliers to start the first step from, left as its result (zeros: start from none).
    The CG iterations of the last step."""
    edges = scratch.shape[1]
    nrm = scratch[0:3]
    c = scratch[3]
    lam = scratch[4]
    r = scratch[5]
    z = scratch[6]
    p = scratch[7]
    ap = scratch[8]
    pivot = scratch[9]
    lower = scratch[10]
    first, second = _ends(lines, edges)
    iterations = 0
    limit = tol * rest.min()
    cap = MAX_MOVE * rest.min()
    before = np.empty_like(q)
    worst_before = 0.0
    for step_index in range(newton + 1):
        worst = _linearise(q, w, lines, rest, alpha, nrm, c, pivot, lower)
        if step_index >= 2 and worst > worst_before:
            q[:] = before  # a further step made it worse (linearised too far away): undo it
            break
        if step_index == newton or worst <= (limit if step_index == 0 else NEWTON_SLACK * limit):
            break
        worst_before = worst
        # The first step starts from the last substep's multipliers (the sheet's tension
        # changes little from one substep to the next), later ones from 0.
        for e in range(edges):
            lam[e] = warm[e] if step_index == 0 and w[first[e]] + w[second[e]] > 0.0 else 0.0
        _apply(first, second, w, nrm, lam, alpha, y, ap)
        worst = 0.0
        for e in range(edges):
            r[e] = -c[e] - ap[e]
            worst = max(worst, abs(r[e]))
        rz = _precondition(lines, pivot, lower, r, z)
        for e in range(edges):
            p[e] = z[e]
        iterations = 0
        while worst > limit and iterations < max_iterations:
            iterations += 1
            pap = _apply(first, second, w, nrm, p, alpha, y, ap)
            if pap <= 0.0:
                break
            step = rz / pap
            worst = 0.0
            for e in range(edges):
                lam[e] += step * p[e]
                r[e] -= step * ap[e]
                worst = max(worst, abs(r[e]))
            if worst <= limit:
                break
            rz_new = _precondition(lines, pivot, lower, r, z)
            beta = rz_new / rz
            rz = rz_new
            for e in range(edges):
                p[e] = z[e] + beta * p[e]
        # Δx = W Jᵀ λ, scaled down if it would move a particle more than MAX_MOVE of the
        # shortest edge: a linearisation far from the solution (a grip jumped) overshoots.
        _moves(first, second, w, nrm, lam, y)
        largest = 0.0
        for i in range(y.shape[0]):
            largest = max(largest, y[i, 0] ** 2 + y[i, 1] ** 2 + y[i, 2] ** 2)
        largest = math.sqrt(largest)
        scale = cap / largest if largest > cap else 1.0
        before[:] = q
        for i in range(y.shape[0]):
            for d in range(3):
                q[i, d] += scale * y[i, d]
        if step_index == 0:
            for e in range(edges):
                warm[e] = lam[e] * scale
    return iterations
