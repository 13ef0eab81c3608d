"""Numba kernels of the frame renderer: project, shade and z-buffer triangles into a grey frame.

Pixel centres sit at integer (u, v) (see camera.py); a pixel belongs to a triangle when its
centre is inside it. The z-buffer holds inverse depth 1/z (1/m, 0 = nothing drawn), which is
exactly linear across a projected triangle, so the depth test is perspective-correct.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

NEAR_M = 0.01  # triangles with a vertex nearer than this to the camera plane are skipped

# Triangle drawing modes.
OPAQUE = 0  # depth test and depth write
DECAL = 1  # depth test against what is drawn, no depth write (dots printed on the paper)


@numba.njit(cache=True, boundscheck=False)
def fill_triangle(img, zbuf, spans, bbox, u0, v0, w0, u1, v1, w1, u2, v2, w2, level, mode):
    """Fill the pixels whose centres lie inside the triangle (u_i, v_i) with `level`.

    w_i: inverse depths (1/m) of the vertices; a pixel is drawn where the interpolated w is
    nearer than zbuf (OPAQUE, which also writes zbuf) or at least as near (DECAL).
    spans: (H, 2) int64 per row [first, last] column touched, grown here (the next frame
    clears only those); bbox: (4,) int64 [x0, y0, x1, y1] inclusive, grown likewise.
    """
    height, width = img.shape
    area = (u1 - u0) * (v2 - v0) - (u2 - u0) * (v1 - v0)
    if not abs(area) > 1e-12:  # also rejects NaN
        return
    # Clamp in floating point first: a vertex near the camera plane projects far outside.
    minx = int(math.ceil(max(min(u0, min(u1, u2)), 0.0)))
    maxx = int(math.floor(min(max(u0, max(u1, u2)), width - 1.0)))
    miny = int(math.ceil(max(min(v0, min(v1, v2)), 0.0)))
    maxy = int(math.floor(min(max(v0, max(v1, v2)), height - 1.0)))
    if minx > maxx or miny > maxy:
        return
    inv = 1.0 / area
    # Barycentric coordinates b_i(x, y) = a_i·x + b_i·y + c_i (each zero on the opposite edge).
    a0 = -(v2 - v1) * inv
    b0 = (u2 - u1) * inv
    c0 = ((v2 - v1) * u1 - (u2 - u1) * v1) * inv
    a1 = -(v0 - v2) * inv
    b1 = (u0 - u2) * inv
    c1 = ((v0 - v2) * u2 - (u0 - u2) * v2) * inv
    a2 = -(v1 - v0) * inv
    b2 = (u1 - u0) * inv
    c2 = ((v1 - v0) * u0 - (u1 - u0) * v0) * inv
    aw = a0 * w0 + a1 * w1 + a2 * w2
    bw = b0 * w0 + b1 * w1 + b2 * w2
    cw = c0 * w0 + c1 * w1 + c2 * w2
    step = np.float32(aw)
    for y in range(miny, maxy + 1):
        # The span of x on this row where all three barycentrics are >= 0.
        lo = float(minx)
        hi = float(maxx)
        r0 = b0 * y + c0
        r1 = b1 * y + c1
        r2 = b2 * y + c2
        if a0 > 0.0:
            lo = max(lo, -r0 / a0)
        elif a0 < 0.0:
            hi = min(hi, -r0 / a0)
        elif r0 < 0.0:
            continue
        if a1 > 0.0:
            lo = max(lo, -r1 / a1)
        elif a1 < 0.0:
            hi = min(hi, -r1 / a1)
        elif r1 < 0.0:
            continue
        if a2 > 0.0:
            lo = max(lo, -r2 / a2)
        elif a2 < 0.0:
            hi = min(hi, -r2 / a2)
        elif r2 < 0.0:
            continue
        if lo > hi:
            continue
        xs = int(math.ceil(lo))
        xe = int(math.floor(hi))
        if xs > xe:
            continue
        if xs < spans[y, 0]:
            spans[y, 0] = xs
        if xe > spans[y, 1]:
            spans[y, 1] = xe
        # Contiguous row slices and float32 steps let LLVM vectorise the depth test.
        zr = zbuf[y, xs:xe + 1]
        ir = img[y, xs:xe + 1]
        start = np.float32(bw * y + cw + aw * xs)
        n = xe - xs + 1
        if mode == OPAQUE:
            for i in range(n):
                wv = start + step * np.float32(i)
                zo = zr[i]
                nearer = wv > zo
                zr[i] = wv if nearer else zo
                ir[i] = level if nearer else ir[i]
        else:
            for i in range(n):
                wv = start + step * np.float32(i)
                ir[i] = level if wv >= zr[i] else ir[i]
        bbox[0] = min(bbox[0], xs)
        bbox[2] = max(bbox[2], xe)
        bbox[1] = min(bbox[1], y)
        bbox[3] = max(bbox[3], y)


SPAN_LANES = 16  # pixels one vector step of a span covers


@intrinsic
def _span_chunk(typingctx, zbuf, img, y, x0, valid, i0, start, step, level, decal):
    """SPAN_LANES pixels of a span from (x0, y) as one vector step of fill_triangle's pixel
    loop: lane k is pixel i0 + k of the span, w = start + step·float32(i0 + k), and only the
    `valid` first lanes may change (the others write back what they read), so the caller
    keeps x0 + SPAN_LANES within the row. A span of a triangle is ~10 pixels: the scalar
    loop (LLVM's vector loop needs 32) spent most of a frame there."""
    sig = types.void(zbuf, img, y, x0, valid, i0, start, step, level, decal)

    def codegen(context, builder, signature, args):
        zty, ity = signature.args[0], signature.args[1]
        zarr = context.make_array(zty)(context, builder, args[0])
        iarr = context.make_array(ity)(context, builder, args[1])
        y_, x0_, valid_, i0_, start_, step_, level_, decal_ = args[2:]
        vf = ir.VectorType(ir.FloatType(), SPAN_LANES)
        vi8 = ir.VectorType(ir.IntType(8), SPAN_LANES)
        vi64 = ir.VectorType(ir.IntType(64), SPAN_LANES)
        zero32 = ir.Constant(ir.IntType(32), 0)
        broadcast = ir.Constant(ir.VectorType(ir.IntType(32), SPAN_LANES), [0] * SPAN_LANES)

        def splat(value, vty):
            undef = ir.Constant(vty, ir.Undefined)
            return builder.shuffle_vector(builder.insert_element(undef, value, zero32), undef, broadcast)

        iota = ir.Constant(vi64, list(range(SPAN_LANES)))
        mask = builder.icmp_signed("<", iota, splat(valid_, vi64))
        # The same two roundings as the scalar start + step * np.float32(i).
        w = builder.fadd(splat(start_, vf), builder.fmul(splat(step_, vf), builder.sitofp(builder.add(iota, splat(i0_, vi64)), vf)))
        zptr = builder.bitcast(cgutils.get_item_pointer(context, builder, zty, zarr, [y_, x0_], wraparound=False), ir.PointerType(vf))
        iptr = builder.bitcast(cgutils.get_item_pointer(context, builder, ity, iarr, [y_, x0_], wraparound=False), ir.PointerType(vi8))
        z = builder.load(zptr, align=4)
        px = builder.load(iptr, align=1)
        lvl = splat(level_, vi8)
        with builder.if_else(builder.icmp_unsigned("!=", decal_, ir.Constant(decal_.type, 0))) as (as_decal, as_opaque):
            with as_decal:  # depth test only
                near = builder.and_(builder.fcmp_ordered(">=", w, z), mask)
                builder.store(builder.select(near, lvl, px), iptr, align=1)
            with as_opaque:  # depth test and depth write
                near = builder.and_(builder.fcmp_ordered(">", w, z), mask)
                builder.store(builder.select(near, w, z), zptr, align=4)
                builder.store(builder.select(near, lvl, px), iptr, align=1)
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(cache=True, boundscheck=False, error_model="numpy", inline="always")
def fill_triangle_rows(img, zbuf, spans, bbox, u0, v0, w0, u1, v1, w1, u2, v2, w2, level, mode, row_lo, row_hi):
    """fill_triangle, pixel for pixel the same (the same arithmetic, the same results in img,
    zbuf, spans and bbox), faster: the span of every row first, in a loop LLVM vectorises,
    then the pixels SPAN_LANES at a time. row_lo, row_hi: (H,) int64 scratch."""
    height, width = img.shape
    area = (u1 - u0) * (v2 - v0) - (u2 - u0) * (v1 - v0)
    if not abs(area) > 1e-12:  # also rejects NaN
        return
    minx = int(math.ceil(max(min(u0, min(u1, u2)), 0.0)))
    maxx = int(math.floor(min(max(u0, max(u1, u2)), width - 1.0)))
    miny = int(math.ceil(max(min(v0, min(v1, v2)), 0.0)))
    maxy = int(math.floor(min(max(v0, max(v1, v2)), height - 1.0)))
    if minx > maxx or miny > maxy:
        return
    inv = 1.0 / area
    a0 = -(v2 - v1) * inv
    b0 = (u2 - u1) * inv
    c0 = ((v2 - v1) * u1 - (u2 - u1) * v1) * inv
    a1 = -(v0 - v2) * inv
    b1 = (u0 - u2) * inv
    c1 = ((v0 - v2) * u2 - (u0 - u2) * v2) * inv
    a2 = -(v1 - v0) * inv
    b2 = (u1 - u0) * inv
    c2 = ((v1 - v0) * u0 - (u1 - u0) * v0) * inv
    aw = a0 * w0 + a1 * w1 + a2 * w2
    bw = b0 * w0 + b1 * w1 + b2 * w2
    cw = c0 * w0 + c1 * w1 + c2 * w2
    step = np.float32(aw)
    flo = float(minx)
    fhi = float(maxx)
    rows = maxy - miny + 1
    # Pass 1: each row's [first, last] column where all three barycentrics are >= 0 (an
    # empty row gets first > last); fill_triangle's branches as selects.
    for k in range(rows):
        y = miny + k
        r0 = b0 * y + c0
        r1 = b1 * y + c1
        r2 = b2 * y + c2
        t0 = -r0 / a0
        t1 = -r1 / a1
        t2 = -r2 / a2
        lo = flo
        hi = fhi
        lo = max(lo, t0) if a0 > 0.0 else lo
        hi = min(hi, t0) if a0 < 0.0 else hi
        lo = max(lo, t1) if a1 > 0.0 else lo
        hi = min(hi, t1) if a1 < 0.0 else hi
        lo = max(lo, t2) if a2 > 0.0 else lo
        hi = min(hi, t2) if a2 < 0.0 else hi
        off = (a0 == 0.0 and r0 < 0.0) or (a1 == 0.0 and r1 < 0.0) or (a2 == 0.0 and r2 < 0.0) or lo > hi
        row_lo[k] = int(math.ceil(lo)) if not off else 1
        row_hi[k] = int(math.floor(hi)) if not off else 0
    # Pass 2: the pixels.
    bx0, by0, bx1, by1 = bbox[0], bbox[1], bbox[2], bbox[3]
    for k in range(rows):
        xs = row_lo[k]
        xe = row_hi[k]
        if xs > xe:
            continue
        y = miny + k
        if xs < spans[y, 0]:
            spans[y, 0] = xs
        if xe > spans[y, 1]:
            spans[y, 1] = xe
        start = np.float32(bw * y + cw + aw * xs)
        n = xe - xs + 1
        if xs + (n + SPAN_LANES - 1) // SPAN_LANES * SPAN_LANES <= width:
            for c in range(0, n, SPAN_LANES):
                _span_chunk(zbuf, img, y, xs + c, n - c, c, start, step, level, mode != OPAQUE)
        else:  # the last lanes would leave the row: one pixel at a time, as fill_triangle
            zr = zbuf[y, xs:xe + 1]
            ir_ = img[y, xs:xe + 1]
            if mode == OPAQUE:
                for i in range(n):
                    wv = start + step * np.float32(i)
                    zo = zr[i]
                    nearer = wv > zo
                    zr[i] = wv if nearer else zo
                    ir_[i] = level if nearer else ir_[i]
            else:
                for i in range(n):
                    wv = start + step * np.float32(i)
                    ir_[i] = level if wv >= zr[i] else ir_[i]
        bx0 = min(bx0, xs)
        bx1 = max(bx1, xe)
        by0 = min(by0, y)
        by1 = max(by1, y)
    bbox[0], bbox[1], bbox[2], bbox[3] = bx0, by0, bx1, by1


@numba.njit(cache=True, boundscheck=False)
def _to_pixels(p, rot, eye, fx, fy, cx, cy, bias):
    # World point → (u, v, 1/(z − bias)); w = −1 marks a point too near or behind the camera.
    dx = p[0] - eye[0]
    dy = p[1] - eye[1]
    dz = p[2] - eye[2]
    xc = rot[0, 0] * dx + rot[0, 1] * dy + rot[0, 2] * dz
    yc = rot[1, 0] * dx + rot[1, 1] * dy + rot[1, 2] * dz
    zc = rot[2, 0] * dx + rot[2, 1] * dy + rot[2, 2] * dz
    if zc < NEAR_M:
        return 0.0, 0.0, -1.0
    return fx * xc / zc + cx, fy * yc / zc + cy, 1.0 / max(zc - bias, 0.5 * NEAR_M)


@numba.njit(cache=True, boundscheck=False)
def clear_region(img, zbuf, spans, bbox, background):
    """Reset what the last frame drew (spans (H, 2), bbox (4,)) to the background and empty it."""
    width = img.shape[1]
    if bbox[1] <= bbox[3]:
        for y in range(bbox[1], bbox[3] + 1):
            xs = spans[y, 0]
            xe = spans[y, 1]
            if xs <= xe:
                img[y, xs:xe + 1] = background
                zbuf[y, xs:xe + 1] = 0.0
            spans[y, 0] = width
            spans[y, 1] = -1
    bbox[0] = width
    bbox[1] = img.shape[0]
    bbox[2] = -1
    bbox[3] = -1


@numba.njit(cache=True, boundscheck=False)
def render_scene(
    img, zbuf, spans, bbox, background,
    q, tris, rot, eye, fx, fy, cx, cy,
    light, albedo, ambient, back_factor,
    dot_ids, dot_w, dot_du, dot_dv, dot_segments, marker_level, dot_bias_m,
    occ_verts, occ_starts, occ_levels,
    uvw,
):
    """Draw one frame into img (H, W) uint8 and zbuf (H, W) float32, in place.

    Clears what the previous frame drew (spans, bbox), then draws the sheet (q: (N, 3) m, tris:
    (T, 3) int32) Lambert-shaded per triangle with |n·l| (both sides lit, the back side
    darker by back_factor), the printed dots as decals, and the occluders (convex polygons,
    fan-triangulated) with depth.
    dot_ids, dot_w: (D·(S+1), 4) bilinear maps of each dot's centre then its S boundary
    points; dot_du, dot_dv: (D, 4) derivative weights at the centres (top-side normal).
    occ_verts: (M, 3) m, occ_starts: (O+1,) int64, occ_levels: (O,) uint8.
    uvw: (N, 3) scratch for projected particles.
    """
    clear_region(img, zbuf, spans, bbox, background)
    row_lo = np.empty(img.shape[0], dtype=np.int64)
    row_hi = np.empty(img.shape[0], dtype=np.int64)
    n = q.shape[0]
    for i in range(n):
        u, v, w = _to_pixels(q[i], rot, eye, fx, fy, cx, cy, 0.0)
        uvw[i, 0] = u
        uvw[i, 1] = v
        uvw[i, 2] = w
    # The sheet.
    for t in range(tris.shape[0]):
        i0 = tris[t, 0]
        i1 = tris[t, 1]
        i2 = tris[t, 2]
        if uvw[i0, 2] <= 0.0 or uvw[i1, 2] <= 0.0 or uvw[i2, 2] <= 0.0:
            continue
        ex = q[i1, 0] - q[i0, 0]
        ey = q[i1, 1] - q[i0, 1]
        ez = q[i1, 2] - q[i0, 2]
        fx_ = q[i2, 0] - q[i0, 0]
        fy_ = q[i2, 1] - q[i0, 1]
        fz_ = q[i2, 2] - q[i0, 2]
        nx = ey * fz_ - ez * fy_
        ny = ez * fx_ - ex * fz_
        nz = ex * fy_ - ey * fx_
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        if nn < 1e-30:
            continue
        lam = abs(nx * light[0] + ny * light[1] + nz * light[2]) / nn
        shade = albedo * (ambient + (1.0 - ambient) * lam)
        # Top side (the flat sheet's +z) faces away from the camera: we see the back.
        if nx * (eye[0] - q[i0, 0]) + ny * (eye[1] - q[i0, 1]) + nz * (eye[2] - q[i0, 2]) < 0.0:
            shade *= back_factor
        level = np.uint8(min(max(shade + 0.5, 0.0), 255.0))
        fill_triangle_rows(
            img, zbuf, spans, bbox,
            uvw[i0, 0], uvw[i0, 1], uvw[i0, 2],
            uvw[i1, 0], uvw[i1, 1], uvw[i1, 2],
            uvw[i2, 0], uvw[i2, 1], uvw[i2, 2],
            level, OPAQUE, row_lo, row_hi,
        )
    # The dots, printed on the top side.
    stride = dot_segments + 1
    n_dots = dot_du.shape[0]
    pts = np.empty((stride, 3))
    pix = np.empty((stride, 3))
    mlevel = np.uint8(marker_level)
    for d in range(n_dots):
        base = d * stride
        for k in range(stride):
            for c in range(3):
                acc = 0.0
                for j in range(4):
                    acc += dot_w[base + k, j] * q[dot_ids[base + k, j], c]
                pts[k, c] = acc
        tu0 = 0.0
        tu1 = 0.0
        tu2 = 0.0
        tv0 = 0.0
        tv1 = 0.0
        tv2 = 0.0
        for j in range(4):
            p = dot_ids[base, j]
            tu0 += dot_du[d, j] * q[p, 0]
            tu1 += dot_du[d, j] * q[p, 1]
            tu2 += dot_du[d, j] * q[p, 2]
            tv0 += dot_dv[d, j] * q[p, 0]
            tv1 += dot_dv[d, j] * q[p, 1]
            tv2 += dot_dv[d, j] * q[p, 2]
        nx = tu1 * tv2 - tu2 * tv1
        ny = tu2 * tv0 - tu0 * tv2
        nz = tu0 * tv1 - tu1 * tv0
        vx = eye[0] - pts[0, 0]
        vy = eye[1] - pts[0, 1]
        vz = eye[2] - pts[0, 2]
        nn = math.sqrt(nx * nx + ny * ny + nz * nz) * math.sqrt(vx * vx + vy * vy + vz * vz)
        if nn < 1e-30:
            continue
        facing = (nx * vx + ny * vy + nz * vz) / nn
        if facing <= 0.0:
            continue  # the printed side faces away
        # The dot's chords and the sheet's triangles differ by a fraction of a millimetre
        # along the normal; seen obliquely that is more along the ray.
        bias = dot_bias_m / max(facing, 0.1)
        ok = True
        for k in range(stride):
            u, v, w = _to_pixels(pts[k], rot, eye, fx, fy, cx, cy, bias)
            if w <= 0.0:
                ok = False
            pix[k, 0] = u
            pix[k, 1] = v
            pix[k, 2] = w
        if not ok:
            continue
        for k in range(1, stride):
            k2 = k + 1 if k + 1 < stride else 1
            fill_triangle_rows(
                img, zbuf, spans, bbox,
                pix[0, 0], pix[0, 1], pix[0, 2],
                pix[k, 0], pix[k, 1], pix[k, 2],
                pix[k2, 0], pix[k2, 1], pix[k2, 2],
                mlevel, DECAL, row_lo, row_hi,
            )
    # Occluders in front of (or behind) the sheet.
    for o in range(occ_levels.shape[0]):
        s0 = occ_starts[o]
        s1 = occ_starts[o + 1]
        m = s1 - s0
        poly = np.empty((m, 3))
        ok = True
        for k in range(m):
            u, v, w = _to_pixels(occ_verts[s0 + k], rot, eye, fx, fy, cx, cy, 0.0)
            if w <= 0.0:
                ok = False
            poly[k, 0] = u
            poly[k, 1] = v
            poly[k, 2] = w
        if not ok:
            continue
        for k in range(1, m - 1):
            fill_triangle_rows(
                img, zbuf, spans, bbox,
                poly[0, 0], poly[0, 1], poly[0, 2],
                poly[k, 0], poly[k, 1], poly[k, 2],
                poly[k + 1, 0], poly[k + 1, 1], poly[k + 1, 2],
                occ_levels[o], OPAQUE, row_lo, row_hi,
            )


@numba.njit(cache=True, boundscheck=False)
def finish_frame(src, dst, gain, offset, noise, noise_start, use_noise):
    """dst = clip(round(gain·src + offset [+ noise]), 0, 255) as uint8, both (H, W).

    noise: (L,) int16 bank; the frame uses noise[noise_start : noise_start + H·W] row-major.
    """
    height, width = src.shape
    for y in range(height):
        base = noise_start + y * width
        for x in range(width):
            val = gain * src[y, x] + offset
            if use_noise:
                val += noise[base + x]
            if val < 0.0:
                val = 0.0
            elif val > 255.0:
                val = 255.0
            dst[y, x] = np.uint8(int(val + 0.5))
