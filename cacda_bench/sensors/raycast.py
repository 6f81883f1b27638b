"""A compiled LiDAR ring caster that returns what MuJoCo's rangefinders read, fast.

MuJoCo's batched `mj_multiRay` tests every ray against every body and geom of the world (about
100 ns a ray in scene 2, whatever the range), so 6 UAVs x 1025 beams at 40 Hz cost ~60 % of the
whole simulation. The ring is one plane of beams at uniform angles, so this caster works per
scan: it keeps the geoms whose bounding sphere comes within `max_range` of the ring's origin,
finds for each the interval of beam angles whose rays can meet that sphere, and runs the exact
intersection only for those beams. The intersections follow MuJoCo's own (engine_ray.c:
`ray_plane`, `ray_box`, `ray_capsule`, `ray_cylinder`, `ray_sphere`, `ray_ellipsoid`, and
`mj_rayMesh` over the mesh's triangles), and so does the choice of geoms (`ray_eliminate`: the
carrying body excluded, invisible geoms and materials excluded, static geoms and every group
included, as a rangefinder does). Heightfields are not supported (no scene has one): a model
with one is refused. `tests/test_sensing.py` checks the readings equal the rangefinders' in
every scene and at hard poses.

The culling is conservative: a beam outside a geom's interval cannot meet its bounding sphere,
so it cannot meet the geom; any extra beam kept only costs an exact test.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numba import njit

MINVAL = 1e-15  # mjMINVAL
BIG = 0.4  # m: geoms with a larger bounding sphere are culled by their bounding box's corners
PLANE, HFIELD, SPHERE, CAPSULE, ELLIPSOID, CYLINDER, BOX, MESH = (
    int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_HFIELD), int(mujoco.mjtGeom.mjGEOM_SPHERE),
    int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_ELLIPSOID),
    int(mujoco.mjtGeom.mjGEOM_CYLINDER), int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_MESH))


@njit(cache=True, inline="always")
def _quad(a: float, b: float, c: float) -> tuple[float, float, float]:
    """ray_quad: a x^2 + 2 b x + c = 0 -> (first non-negative root or -1, x0, x1)."""
    det = b * b - a * c
    if det < MINVAL:
        return -1.0, -1.0, -1.0
    det = math.sqrt(det)
    x0 = (-b - det) / a
    x1 = (-b + det) / a
    if x0 >= 0:
        return x0, x0, x1
    if x1 >= 0:
        return x1, x0, x1
    return -1.0, x0, x1


# Geoms are read from the (ngeom, ...) arrays by index (no array views in the inner loop: each
# costs a reference count); a ray is (p, v) as six floats.

@njit(cache=True, inline="always")
def _sphere(xpos: np.ndarray, g: int, dist_sqr: float, p0: float, p1: float, p2: float, v0: float,
            v1: float, v2: float) -> float:
    d0, d1, d2 = p0 - xpos[g, 0], p1 - xpos[g, 1], p2 - xpos[g, 2]
    a = v0 * v0 + v1 * v1 + v2 * v2
    b = v0 * d0 + v1 * d1 + v2 * d2
    c = d0 * d0 + d1 * d1 + d2 * d2 - dist_sqr
    return _quad(a, b, c)[0]


@njit(cache=True, inline="always")
def _map(xpos: np.ndarray, xmat: np.ndarray, g: int, p0: float, p1: float, p2: float, v0: float,
         v1: float, v2: float) -> tuple[float, float, float, float, float, float]:
    """ray_map: the ray in the geom's frame (lp, lv)."""
    d0, d1, d2 = p0 - xpos[g, 0], p1 - xpos[g, 1], p2 - xpos[g, 2]
    m = xmat
    return (m[g, 0] * d0 + m[g, 3] * d1 + m[g, 6] * d2,
            m[g, 1] * d0 + m[g, 4] * d1 + m[g, 7] * d2,
            m[g, 2] * d0 + m[g, 5] * d1 + m[g, 8] * d2,
            m[g, 0] * v0 + m[g, 3] * v1 + m[g, 6] * v2,
            m[g, 1] * v0 + m[g, 4] * v1 + m[g, 7] * v2,
            m[g, 2] * v0 + m[g, 5] * v1 + m[g, 8] * v2)


@njit(cache=True, inline="always")
def _plane(xpos: np.ndarray, xmat: np.ndarray, size: np.ndarray, g: int, p0: float, p1: float,
           p2: float, v0: float, v1: float, v2: float) -> float:
    l0, l1, l2, w0, w1, w2 = _map(xpos, xmat, g, p0, p1, p2, v0, v1, v2)
    if w2 > -MINVAL:
        return -1.0
    x = -l2 / w2
    if x < 0:
        return -1.0
    q0 = l0 + x * w0
    q1 = l1 + x * w1
    if (size[g, 0] <= 0 or abs(q0) <= size[g, 0]) and (size[g, 1] <= 0 or abs(q1) <= size[g, 1]):
        return x
    return -1.0


@njit(cache=True, inline="always")
def _capsule(xpos: np.ndarray, xmat: np.ndarray, size: np.ndarray, g: int, p0: float, p1: float,
             p2: float, v0: float, v1: float, v2: float) -> float:
    r, h = size[g, 0], size[g, 1]
    if _sphere(xpos, g, (r + h) * (r + h), p0, p1, p2, v0, v1, v2) < 0:
        return -1.0
    l0, l1, l2, w0, w1, w2 = _map(xpos, xmat, g, p0, p1, p2, v0, v1, v2)
    x = -1.0
    a = w0 * w0 + w1 * w1
    b = w0 * l0 + w1 * l1
    c = l0 * l0 + l1 * l1 - r * r
    sol = _quad(a, b, c)[0]
    if sol >= 0 and abs(l2 + sol * w2) <= h:
        x = sol
    a = w0 * w0 + w1 * w1 + w2 * w2
    for side in (1.0, -1.0):  # top cap (upper half of its sphere), then bottom cap
        lz = l2 - side * h
        b = w0 * l0 + w1 * l1 + w2 * lz
        c = l0 * l0 + l1 * l1 + lz * lz - r * r
        _, x0, x1 = _quad(a, b, c)
        for xx in (x0, x1):
            z = l2 + xx * w2
            if xx >= 0 and ((side > 0 and z >= h) or (side < 0 and z <= -h)) and (x < 0 or xx < x):
                x = xx
    return x


@njit(cache=True, inline="always")
def _ellipsoid(xpos: np.ndarray, xmat: np.ndarray, size: np.ndarray, g: int, p0: float, p1: float,
               p2: float, v0: float, v1: float, v2: float) -> float:
    l0, l1, l2, w0, w1, w2 = _map(xpos, xmat, g, p0, p1, p2, v0, v1, v2)
    s0, s1, s2 = 1 / (size[g, 0] * size[g, 0]), 1 / (size[g, 1] * size[g, 1]), 1 / (size[g, 2] * size[g, 2])
    a = s0 * w0 * w0 + s1 * w1 * w1 + s2 * w2 * w2
    b = s0 * w0 * l0 + s1 * w1 * l1 + s2 * w2 * l2
    c = s0 * l0 * l0 + s1 * l1 * l1 + s2 * l2 * l2 - 1
    return _quad(a, b, c)[0]


@njit(cache=True, inline="always")
def _cylinder(xpos: np.ndarray, xmat: np.ndarray, size: np.ndarray, g: int, p0: float, p1: float,
              p2: float, v0: float, v1: float, v2: float) -> float:
    r, h = size[g, 0], size[g, 1]
    if _sphere(xpos, g, r * r + h * h, p0, p1, p2, v0, v1, v2) < 0:
        return -1.0
    l0, l1, l2, w0, w1, w2 = _map(xpos, xmat, g, p0, p1, p2, v0, v1, v2)
    x = -1.0
    if abs(w2) > MINVAL:
        for side in (-1.0, 1.0):
            sol = (side * h - l2) / w2
            if sol >= 0:
                q0 = l0 + sol * w0
                q1 = l1 + sol * w1
                if q0 * q0 + q1 * q1 <= r * r and (x < 0 or sol < x):
                    x = sol
    a = w0 * w0 + w1 * w1
    b = w0 * l0 + w1 * l1
    c = l0 * l0 + l1 * l1 - r * r
    sol = _quad(a, b, c)[0]
    if sol >= 0 and abs(l2 + sol * w2) <= h and (x < 0 or sol < x):
        x = sol
    return x


@njit(cache=True, inline="always")
def _box(xpos: np.ndarray, xmat: np.ndarray, size: np.ndarray, g: int, p0: float, p1: float,
         p2: float, v0: float, v1: float, v2: float) -> float:
    s0, s1, s2 = size[g, 0], size[g, 1], size[g, 2]
    if _sphere(xpos, g, s0 * s0 + s1 * s1 + s2 * s2, p0, p1, p2, v0, v1, v2) < 0:
        return -1.0
    l0, l1, l2, w0, w1, w2 = _map(xpos, xmat, g, p0, p1, p2, v0, v1, v2)
    x = -1.0
    for i in range(3):
        li, wi, si = (l0, w0, s0) if i == 0 else ((l1, w1, s1) if i == 1 else (l2, w2, s2))
        if abs(wi) > MINVAL:
            # the other two axes of this face pair
            la, wa, sa = (l1, w1, s1) if i == 0 else (l0, w0, s0)
            lb, wb, sb = (l2, w2, s2) if i != 2 else (l1, w1, s1)
            for side in (-1.0, 1.0):
                sol = (side * si - li) / wi
                if sol >= 0 and abs(la + sol * wa) <= sa and abs(lb + sol * wb) <= sb and (x < 0 or sol < x):
                    x = sol
    return x


@njit(cache=True, inline="always")
def _triangle(vert: np.ndarray, i0: int, i1: int, i2: int, l0: float, l1: float, l2: float,
              w0: float, w1: float, w2: float, b00: float, b01: float, b02: float, b10: float,
              b11: float, b12: float) -> float:
    """ray_triangle (MuJoCo): the triangle's projection on the plane normal to the ray."""
    d00, d01, d02 = vert[i0, 0] - l0, vert[i0, 1] - l1, vert[i0, 2] - l2
    d10, d11, d12 = vert[i1, 0] - l0, vert[i1, 1] - l1, vert[i1, 2] - l2
    d20, d21, d22 = vert[i2, 0] - l0, vert[i2, 1] - l1, vert[i2, 2] - l2
    p00 = b00 * d00 + b01 * d01 + b02 * d02
    p10 = b00 * d10 + b01 * d11 + b02 * d12
    p20 = b00 * d20 + b01 * d21 + b02 * d22
    p01 = b10 * d00 + b11 * d01 + b12 * d02
    p11 = b10 * d10 + b11 * d11 + b12 * d12
    p21 = b10 * d20 + b11 * d21 + b12 * d22
    if (p00 > 0 and p10 > 0 and p20 > 0) or (p00 < 0 and p10 < 0 and p20 < 0) or \
            (p01 > 0 and p11 > 0 and p21 > 0) or (p01 < 0 and p11 < 0 and p21 < 0):
        return -1.0
    A0, A1 = p00 - p20, p10 - p20
    A2, A3 = p01 - p21, p11 - p21
    bb0, bb1 = -p20, -p21
    det = A0 * A3 - A1 * A2
    if abs(det) < MINVAL:
        return -1.0
    t0 = (A3 * bb0 - A1 * bb1) / det
    t1 = (-A2 * bb0 + A0 * bb1) / det
    if t0 < 0 or t1 < 0 or t0 + t1 > 1:
        return -1.0
    e00, e01, e02 = vert[i0, 0] - vert[i2, 0], vert[i0, 1] - vert[i2, 1], vert[i0, 2] - vert[i2, 2]
    e10, e11, e12 = vert[i1, 0] - vert[i2, 0], vert[i1, 1] - vert[i2, 1], vert[i1, 2] - vert[i2, 2]
    e20, e21, e22 = l0 - vert[i2, 0], l1 - vert[i2, 1], l2 - vert[i2, 2]
    n0 = e01 * e12 - e02 * e11
    n1 = e02 * e10 - e00 * e12
    n2 = e00 * e11 - e01 * e10
    denom = w0 * n0 + w1 * n1 + w2 * n2
    if abs(denom) < MINVAL:
        return -1.0
    return -(e20 * n0 + e21 * n1 + e22 * n2) / denom


@njit(cache=True, inline="always")
def _mesh(xpos: np.ndarray, xmat: np.ndarray, size: np.ndarray, g: int, p0: float, p1: float,
          p2: float, v0: float, v1: float, v2: float, vert: np.ndarray, face: np.ndarray,
          gmesh: np.ndarray) -> float:
    if _box(xpos, xmat, size, g, p0, p1, p2, v0, v1, v2) < 0:  # its bounding box (geom_size)
        return -1.0
    l0, l1, l2, w0, w1, w2 = _map(xpos, xmat, g, p0, p1, p2, v0, v1, v2)
    b00, b01, b02 = 1.0, 1.0, 1.0
    if abs(w0) >= abs(w1) and abs(w0) >= abs(w2):
        b00 = 0.0
    elif abs(w1) >= abs(w2):
        b01 = 0.0
    else:
        b02 = 0.0
    s = (w0 * b00 + w1 * b01 + w2 * b02) / (w0 * w0 + w1 * w1 + w2 * w2)
    b10, b11, b12 = b00 - s * w0, b01 - s * w1, b02 - s * w2
    n = math.sqrt(b10 * b10 + b11 * b11 + b12 * b12)
    b10, b11, b12 = b10 / n, b11 / n, b12 / n
    c0 = b11 * w2 - b12 * w1
    c1 = b12 * w0 - b10 * w2
    c2 = b10 * w1 - b11 * w0
    n = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    b00, b01, b02 = c0 / n, c1 / n, c2 / n
    x = -1.0
    f0, nf, va = gmesh[g, 0], gmesh[g, 1], gmesh[g, 2]
    for f in range(f0, f0 + nf):
        sol = _triangle(vert, va + face[f, 0], va + face[f, 1], va + face[f, 2], l0, l1, l2, w0, w1, w2,
                        b00, b01, b02, b10, b11, b12)
        if sol >= 0 and (x < 0 or sol < x):
            x = sol
    return x


@njit(cache=True, inline="always")
def _geom(g: int, gtype: np.ndarray, gsize: np.ndarray, xpos: np.ndarray, xmat: np.ndarray,
          p0: float, p1: float, p2: float, v0: float, v1: float, v2: float, vert: np.ndarray,
          face: np.ndarray, gmesh: np.ndarray) -> float:
    t = gtype[g]
    if t == BOX:
        return _box(xpos, xmat, gsize, g, p0, p1, p2, v0, v1, v2)
    if t == CYLINDER:
        return _cylinder(xpos, xmat, gsize, g, p0, p1, p2, v0, v1, v2)
    if t == CAPSULE:
        return _capsule(xpos, xmat, gsize, g, p0, p1, p2, v0, v1, v2)
    if t == MESH:
        return _mesh(xpos, xmat, gsize, g, p0, p1, p2, v0, v1, v2, vert, face, gmesh)
    if t == SPHERE:
        return _sphere(xpos, g, gsize[g, 0] * gsize[g, 0], p0, p1, p2, v0, v1, v2)
    if t == ELLIPSOID:
        return _ellipsoid(xpos, xmat, gsize, g, p0, p1, p2, v0, v1, v2)
    return _plane(xpos, xmat, gsize, g, p0, p1, p2, v0, v1, v2)


@njit(cache=True)
def cast_ring(origin: np.ndarray, R: np.ndarray, dirs_body: np.ndarray, theta0: float, dtheta: float,
              planar: bool, exclude: int, max_range: float, gtype: np.ndarray, gsize: np.ndarray,
              gbody: np.ndarray, gvisible: np.ndarray, grbound: np.ndarray, gaabb: np.ndarray,
              xpos: np.ndarray, xmat: np.ndarray, vert: np.ndarray, face: np.ndarray, gmesh: np.ndarray,
              out: np.ndarray) -> None:
    """Distances (m, −1: no hit within max_range) of the ring's beams into `out` (nbeam,).

    origin (3,) world; R (3, 3) body -> world; dirs_body (nbeam, 3) unit beams in the body frame,
    at angles theta0 + k dtheta in the body xy plane when `planar`."""
    nb = dirs_body.shape[0]
    vec = np.empty((nb, 3))
    for k in range(nb):
        for j in range(3):
            vec[k, j] = R[j, 0] * dirs_body[k, 0] + R[j, 1] * dirs_body[k, 1] + R[j, 2] * dirs_body[k, 2]
    best = np.full(nb, -1.0)
    p0, p1, p2 = origin[0], origin[1], origin[2]
    for g in range(gtype.shape[0]):
        if gbody[g] == exclude or not gvisible[g]:
            continue
        t = gtype[g]
        lo, hi = 0, nb - 1
        lo2, hi2 = 1, 0  # a second interval when the first wraps past ±π (empty by default)
        if t != PLANE:
            c0, c1, c2 = xpos[g, 0] - origin[0], xpos[g, 1] - origin[1], xpos[g, 2] - origin[2]
            if c0 * c0 + c1 * c1 + c2 * c2 > (max_range + grbound[g]) ** 2:
                continue
            if planar:
                # off the ring's plane? (n: the plane's normal, the body z axis) by the support of
                # the geom's bounding box along n, and by its bounding sphere
                n0, n1, n2 = R[0, 2], R[1, 2], R[2, 2]
                a_c = gaabb[g]
                q0 = xpos[g, 0] + xmat[g, 0] * a_c[0] + xmat[g, 1] * a_c[1] + xmat[g, 2] * a_c[2] - p0
                q1 = xpos[g, 1] + xmat[g, 3] * a_c[0] + xmat[g, 4] * a_c[1] + xmat[g, 5] * a_c[2] - p1
                q2 = xpos[g, 2] + xmat[g, 6] * a_c[0] + xmat[g, 7] * a_c[1] + xmat[g, 8] * a_c[2] - p2
                support = (abs(n0 * xmat[g, 0] + n1 * xmat[g, 3] + n2 * xmat[g, 6]) * a_c[3]
                           + abs(n0 * xmat[g, 1] + n1 * xmat[g, 4] + n2 * xmat[g, 7]) * a_c[4]
                           + abs(n0 * xmat[g, 2] + n1 * xmat[g, 5] + n2 * xmat[g, 8]) * a_c[5])
                if abs(n0 * q0 + n1 * q1 + n2 * q2) > support * (1 + 1e-9) + 1e-12:
                    continue
                bz = n0 * c0 + n1 * c1 + n2 * c2
                r2 = grbound[g] * grbound[g] - bz * bz
                if r2 < 0:
                    continue
                if grbound[g] <= BIG:
                    # small geoms: the beams whose rays meet the bounding sphere's slice
                    bx = R[0, 0] * c0 + R[1, 0] * c1 + R[2, 0] * c2
                    by = R[0, 1] * c0 + R[1, 1] * c1 + R[2, 1] * c2
                    rho = math.sqrt(bx * bx + by * by)
                    if rho <= math.sqrt(r2) * (1 + 1e-9) + 1e-9:
                        dmin, dmax, phi = -4.0, 4.0, 0.0  # the origin is inside the sphere: all beams
                    else:
                        phi = math.atan2(by, bx)
                        ratio = math.sqrt(r2) / rho
                        half = math.asin(ratio if ratio < 1.0 else 1.0)
                        dmin, dmax = -half, half
                else:
                    # large geoms: the azimuths of their bounding box's corners, relative to the
                    # box centre's (as mj_multiRay bounds geoms); a box around the origin's
                    # vertical spans more than pi: all beams
                    phi = math.atan2(R[0, 1] * q0 + R[1, 1] * q1 + R[2, 1] * q2,
                                     R[0, 0] * q0 + R[1, 0] * q1 + R[2, 0] * q2)
                    dmin, dmax = 0.0, 0.0
                    for corner in range(8):
                        e0 = a_c[3] if corner & 1 else -a_c[3]
                        e1 = a_c[4] if corner & 2 else -a_c[4]
                        e2 = a_c[5] if corner & 4 else -a_c[5]
                        w0 = q0 + xmat[g, 0] * e0 + xmat[g, 1] * e1 + xmat[g, 2] * e2
                        w1 = q1 + xmat[g, 3] * e0 + xmat[g, 4] * e1 + xmat[g, 5] * e2
                        w2 = q2 + xmat[g, 6] * e0 + xmat[g, 7] * e1 + xmat[g, 8] * e2
                        az = math.atan2(R[0, 1] * w0 + R[1, 1] * w1 + R[2, 1] * w2,
                                        R[0, 0] * w0 + R[1, 0] * w1 + R[2, 0] * w2) - phi
                        if az > math.pi:
                            az -= 2 * math.pi
                        elif az < -math.pi:
                            az += 2 * math.pi
                        if az < dmin:
                            dmin = az
                        if az > dmax:
                            dmax = az
                if dmax - dmin < math.pi - 1e-6:
                    a0 = (phi + dmin - 1e-6 - theta0) / dtheta
                    a1 = (phi + dmax + 1e-6 - theta0) / dtheta
                    full = 2 * math.pi / dtheta
                    lo, hi = math.floor(a0), math.ceil(a1)
                    if lo < 0:  # wrapped below −π: the part near +π
                        lo2, hi2 = math.floor(a0 + full), nb - 1
                    if hi > nb - 1:  # wrapped above +π: the part near −π
                        lo2, hi2 = 0, math.ceil(a1 - full)
                    lo, hi = max(lo, 0), min(hi, nb - 1)
        if t == PLANE:
            # a hit within range needs n.v <= -h / max_range (h: the origin's height above the
            # plane, n its normal): a cheap necessary test before the exact one
            n0, n1, n2 = xmat[g, 2], xmat[g, 5], xmat[g, 8]
            h = n0 * (p0 - xpos[g, 0]) + n1 * (p1 - xpos[g, 1]) + n2 * (p2 - xpos[g, 2])
            if h < 0:
                continue  # below the plane: ray_plane rejects every ray
            lim = -h / max_range * (1 - 1e-9)
            for k in range(nb):
                if n0 * vec[k, 0] + n1 * vec[k, 1] + n2 * vec[k, 2] > lim:
                    continue
                x = _plane(xpos, xmat, gsize, g, p0, p1, p2, vec[k, 0], vec[k, 1], vec[k, 2])
                if x >= 0 and (best[k] < 0 or x < best[k]):
                    best[k] = x
            continue
        for part in range(2):
            k0, k1 = (lo, hi) if part == 0 else (lo2, hi2)
            for k in range(max(k0, 0), min(k1, nb - 1) + 1):
                x = _geom(g, gtype, gsize, xpos, xmat, p0, p1, p2, vec[k, 0], vec[k, 1], vec[k, 2], vert,
                          face, gmesh)
                if x >= 0 and (best[k] < 0 or x < best[k]):
                    best[k] = x
    for k in range(nb):
        out[k] = best[k] if 0 <= best[k] <= max_range else -1.0


@njit(cache=True)
def cast_rings(bodies: np.ndarray, origin_body: np.ndarray, dirs_body: np.ndarray, theta0: float,
               dtheta: float, planar: bool, max_range: float, gtype: np.ndarray, gsize: np.ndarray,
               gbody: np.ndarray, gvisible: np.ndarray, grbound: np.ndarray, gaabb: np.ndarray,
               xpos: np.ndarray, xmat: np.ndarray, body_xpos: np.ndarray, body_xmat: np.ndarray,
               vert: np.ndarray, face: np.ndarray, gmesh: np.ndarray, out: np.ndarray) -> None:
    """`cast_ring` for the ring of every body in `bodies` (its own body excluded), into out
    (len(bodies), nbeam); the ring sits at `origin_body` in each body's frame."""
    R = np.empty((3, 3))
    origin = np.empty(3)
    for i in range(bodies.shape[0]):
        b = bodies[i]
        for r in range(3):
            for c in range(3):
                R[r, c] = body_xmat[b, 3 * r + c]
        for r in range(3):
            origin[r] = body_xpos[b, r] + R[r, 0] * origin_body[0] + R[r, 1] * origin_body[1] + \
                R[r, 2] * origin_body[2]
        cast_ring(origin, R, dirs_body, theta0, dtheta, planar, b, max_range, gtype, gsize, gbody, gvisible,
                  grbound, gaabb, xpos, xmat, vert, face, gmesh, out[i])


class RingCaster:
    """The static part of a compiled model that `cast_ring` needs."""

    def __init__(self, model: mujoco.MjModel):
        m = model
        if np.any(m.geom_type == HFIELD):
            raise ValueError("the compiled LiDAR caster does not support heightfields")
        self.gtype = m.geom_type.astype(np.int64)
        self.gsize = np.ascontiguousarray(m.geom_size, dtype=float)
        self.gbody = m.geom_bodyid.astype(np.int64)
        vis = np.where(m.geom_matid < 0, m.geom_rgba[:, 3] != 0,
                       m.mat_rgba[np.maximum(m.geom_matid, 0), 3] != 0 if m.nmat else True)
        self.gvisible = np.asarray(vis, dtype=np.bool_)
        self.grbound = np.ascontiguousarray(m.geom_rbound, dtype=float)
        self.gaabb = np.ascontiguousarray(m.geom_aabb, dtype=float).reshape(-1, 6)  # centre, half sizes
        self.vert = np.ascontiguousarray(m.mesh_vert, dtype=float).reshape(-1, 3) if m.nmesh else \
            np.zeros((1, 3))
        self.face = np.ascontiguousarray(m.mesh_face, dtype=np.int64).reshape(-1, 3) if m.nmesh else \
            np.zeros((1, 3), np.int64)
        gm = np.zeros((m.ngeom, 3), np.int64)
        for g in range(m.ngeom):
            if self.gtype[g] == MESH:
                k = m.geom_dataid[g]
                gm[g] = (m.mesh_faceadr[k], m.mesh_facenum[k], m.mesh_vertadr[k])
        self.gmesh = gm

    def cast_all(self, data: mujoco.MjData, bodies: np.ndarray, origin_body: np.ndarray,
                 dirs_body: np.ndarray, theta0: float, dtheta: float, planar: bool, max_range: float,
                 out: np.ndarray) -> None:
        cast_rings(bodies, origin_body, dirs_body, theta0, dtheta, planar, max_range, self.gtype, self.gsize,
                   self.gbody, self.gvisible, self.grbound, self.gaabb, data.geom_xpos, data.geom_xmat,
                   data.xpos, data.xmat,
                   self.vert, self.face, self.gmesh, out)
