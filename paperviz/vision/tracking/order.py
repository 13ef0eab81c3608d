"""The order of dots along an edge: one ordering helper, and the order rules every tracker applies after a frame.

The dots are printed in a row along a paper edge, so found markers must keep their order
along the line through the first and last found ones, and no two may share a dot.
"""

from __future__ import annotations

import math

import numpy as np


def order_along_line(uv: np.ndarray, direction: np.ndarray | None = None) -> np.ndarray:
    """Indices sorting (N, 2) points along their principal axis.

    direction: (2,) px, the way the points should run (e.g. from a known first dot to a
    known last one); None: toward +u when the line is within 45° of horizontal, else +v.
    """
    if len(uv) < 2:
        return np.arange(len(uv))
    centred = uv - uv.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    if direction is not None:
        if np.dot(axis, direction) < 0.0:
            axis = -axis
    elif abs(axis[0]) >= abs(axis[1]):
        axis = axis if axis[0] > 0 else -axis
    else:
        axis = axis if axis[1] > 0 else -axis
    return np.argsort(centred @ axis, kind="stable")


def _in_order(u: list[float], v: list[float], found: list[bool], coincide_px: float) -> bool:
    """Fast path of ``_offenders``: True when no found markers coincide and all are in order."""
    idx = range(len(found)) if all(found) else [i for i in range(len(found)) if found[i]]
    n = len(idx)
    c2 = coincide_px * coincide_px
    for a in range(n - 1):
        ua = u[idx[a]]
        va = v[idx[a]]
        for b in range(a + 1, n):
            du = ua - u[idx[b]]
            dv = va - v[idx[b]]
            if du * du + dv * dv < c2:
                return False
    if n < 3:
        return True
    u0 = u[idx[0]]
    v0 = v[idx[0]]
    du = u[idx[-1]] - u0
    dv = v[idx[-1]] - v0
    last = -math.inf
    for i in idx:
        proj = (u[i] - u0) * du + (v[i] - v0) * dv
        if proj <= last:
            return False
        last = proj
    return True


def _offenders(
    u: list[float], v: list[float], found: list[bool], jump: list[float], coincide_px: float
) -> list[int]:
    """Markers to drop so that no two found markers share a dot and order is kept.

    Two found markers closer than ``coincide_px``: the one that jumped farther this frame
    is the offender. Order: the projections of found markers on the line through the
    first and last found ones must increase with the marker index; the largest ordered
    subset is kept (ties: the one whose markers jumped least) and the rest are offenders.
    """
    if _in_order(u, v, found, coincide_px):
        return []
    m = len(u)
    ok = list(found)
    out: list[int] = []
    c2 = coincide_px * coincide_px
    for i in range(m):
        for j in range(i + 1, m):
            if ok[i] and ok[j]:
                du = u[i] - u[j]
                dv = v[i] - v[j]
                if du * du + dv * dv < c2:
                    bad = i if jump[i] > jump[j] else j
                    ok[bad] = False
                    out.append(bad)
    while True:
        idx = [i for i in range(m) if ok[i]]
        if len(idx) < 3:
            return out
        a, b = idx[0], idx[-1]
        du, dv = u[b] - u[a], v[b] - v[a]
        s = [(u[i] - u[a]) * du + (v[i] - v[a]) * dv for i in idx]
        if all(s[k] < s[k + 1] for k in range(len(s) - 1)):
            return out
        # Longest increasing run of projections, ties broken by the smaller total jump.
        best: list[tuple[int, float, int]] = []  # (length, -jump sum, previous position)
        for k in range(len(idx)):
            cand = (1, -jump[idx[k]], -1)
            for p in range(k):
                if s[p] < s[k]:
                    c = (best[p][0] + 1, best[p][1] - jump[idx[k]], p)
                    if c[:2] > cand[:2]:
                        cand = c
            best.append(cand)
        k = max(range(len(idx)), key=lambda q: best[q][:2])
        kept = set()
        while k >= 0:
            kept.add(idx[k])
            k = best[k][2]
        for i in idx:
            if i not in kept:
                ok[i] = False
                out.append(i)
