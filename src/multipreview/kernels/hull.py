"""Signed distances from link convex hulls to boxes, spheres, capsules and cylinders.

A hull is its vertices (in its joint frame) and its faces' outward unit normals
(Coal's ``Convex``, built by qhull from a link mesh: :mod:`multipreview.robot`). An
obstacle is its *core* grown by a radius: a box (radius 0), a point (a sphere), a
segment (a capsule) or a solid cylinder (radius 0), centred in the obstacle's frame
as in :mod:`~multipreview.kernels.distance`. Distances are in metres.

- **Apart**: GJK (Gilbert, Johnson and Keerthi 1988) on the Minkowski difference
  hull - core, the closest point of each simplex taken over its sub-simplices
  (Johnson's sub-algorithm, by enumeration), until the upper bound ``|v|`` and the
  lower bound ``v.w / |v|`` agree to :data:`GAP`: the distance to :data:`GAP` (tests
  hold it to Coal's), minus the radius.
- **Intersecting** (the simplex encloses the origin): the largest separation
  ``min_hull n.x - max_core n.x`` over candidate axes n (the hull's face normals,
  the obstacle's axes, the radial axis of a cylinder through the hull's centre),
  minus the radius. The separation of intersecting sets is <= 0 along every axis,
  and its largest over all axes is minus the penetration depth, so this is a lower
  bound of the signed distance, negative exactly when the shapes intersect. Only
  that sign is held to Coal inside, as for the capsule kernels (whose convention
  there is the deepest point's depth). The edge-by-edge axes are not tried, so the
  value is not minus the depth, and it jumps at contact (a cube's edge moved across
  a box's edge, for one: the edge-by-edge axis is the one that separates them): the
  control law's gradient bound is not used for a hull that may touch.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from multipreview.kernels import NO_NRT
from multipreview.kernels import OBS_BOX as _BOX
from multipreview.kernels import OBS_CAPSULE as _CAPSULE
from multipreview.kernels import OBS_SPHERE as _SPHERE


class HullArrays(NamedTuple):
    """The link hulls' geometry, in their joint frames (fields ``hull_*`` of a problem).

    Attributes:
        v: ``(V, 3)`` vertices [m].
        nbr_start, nbr: the vertices' neighbours along the hull's edges (CSR:
            ``nbr[nbr_start[i]:nbr_start[i + 1]]``, indices into v).
        n, c: ``(F, 3)``, ``(F,)`` face normals (outward, unit) and offsets [m].
    """

    v: NDArray[np.float64]
    nbr_start: NDArray[np.int64]
    nbr: NDArray[np.int64]
    n: NDArray[np.float64]
    c: NDArray[np.float64]


#: GJK stops when its upper and lower bounds of the distance agree to this [m].
GAP = 1e-10

#: GJK iterations at most (a polytope settles in a few; a cylinder's curved side in tens).
GJK_ITERATIONS = 64


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _hull_support(H, k, M, t, d0, d1, d2):
    """The hull's farthest vertex along obstacle-frame direction d: ``(x0, x1, x2, index)``.

    ``H`` is a :class:`HullArrays`; a joint-frame vertex v is ``t + M v`` in the
    obstacle frame, so the direction is ``M^T d`` there. Hill climbing over the
    hull's edges from vertex k: a vertex no neighbour beats is the farthest (on a
    convex polytope a linear function has no other local maximum).
    """
    V, start, nbr = H.v, H.nbr_start, H.nbr
    e0 = M[0, 0] * d0 + M[1, 0] * d1 + M[2, 0] * d2
    e1 = M[0, 1] * d0 + M[1, 1] * d1 + M[2, 1] * d2
    e2 = M[0, 2] * d0 + M[1, 2] * d1 + M[2, 2] * d2
    best = V[k, 0] * e0 + V[k, 1] * e1 + V[k, 2] * e2
    moved = True
    while moved:
        moved = False
        for a in range(start[k], start[k + 1]):
            i = nbr[a]
            s = V[i, 0] * e0 + V[i, 1] * e1 + V[i, 2] * e2
            if s > best:
                best, k, moved = s, i, True
    x0 = t[0] + M[0, 0] * V[k, 0] + M[0, 1] * V[k, 1] + M[0, 2] * V[k, 2]
    x1 = t[1] + M[1, 0] * V[k, 0] + M[1, 1] * V[k, 1] + M[1, 2] * V[k, 2]
    x2 = t[2] + M[2, 0] * V[k, 0] + M[2, 1] * V[k, 1] + M[2, 2] * V[k, 2]
    return x0, x1, x2, k


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _core_support(kind, p, d0, d1, d2):
    """The obstacle core's farthest point along d (obstacle frame; ``p`` its parameters)."""
    if kind == _BOX:
        return (
            p[0] if d0 >= 0.0 else -p[0],
            p[1] if d1 >= 0.0 else -p[1],
            p[2] if d2 >= 0.0 else -p[2],
        )
    if kind == _SPHERE:
        return 0.0, 0.0, 0.0
    z = p[1] if d2 >= 0.0 else -p[1]
    if kind == _CAPSULE:
        return 0.0, 0.0, z
    norm = math.sqrt(d0 * d0 + d1 * d1)  # a cylinder: the rim
    if norm == 0.0:
        return 0.0, 0.0, z
    return p[0] * d0 / norm, p[0] * d1 / norm, z


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _core_reach(kind, p, n0, n1, n2):
    """``max_core n.x``: the core's support function at n (obstacle frame)."""
    if kind == _BOX:
        return p[0] * abs(n0) + p[1] * abs(n1) + p[2] * abs(n2)
    if kind == _SPHERE:
        return 0.0
    if kind == _CAPSULE:
        return p[1] * abs(n2)
    return p[0] * math.sqrt(n0 * n0 + n1 * n1) + p[1] * abs(n2)


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _subset_point(S, mask, G):
    """The closest point to the origin of the affine hull of the simplex points in ``mask``.

    Returns ``(valid, x0, x1, x2)``; valid when every barycentric weight is > 0 (the
    point is inside that sub-simplex) and the points are affinely independent. ``G``
    (3, 4) is scratch for the Gram system ``(E^T E) l = -E^T P_0`` of the edges
    ``E_i = P_i - P_0`` (:func:`_gauss`).
    """
    idx0 = idx1 = idx2 = idx3 = 0
    k = 0
    for i in range(4):
        if mask & (1 << i):
            if k == 0:
                idx0 = i
            elif k == 1:
                idx1 = i
            elif k == 2:
                idx2 = i
            else:
                idx3 = i
            k += 1
    if k == 1:
        return True, S[idx0, 0], S[idx0, 1], S[idx0, 2]
    m = k - 1
    for r in range(m):
        ir = idx1 if r == 0 else (idx2 if r == 1 else idx3)
        for c in range(m):
            ic = idx1 if c == 0 else (idx2 if c == 1 else idx3)
            G[r, c] = _edge_dot(S, idx0, ir, ic)
        G[r, m] = -_edge_point_dot(S, idx0, ir)
    if not _gauss(G, m):
        return False, 0.0, 0.0, 0.0
    l0, x0, x1, x2 = 1.0, S[idx0, 0], S[idx0, 1], S[idx0, 2]
    for r in range(m):
        ir = idx1 if r == 0 else (idx2 if r == 1 else idx3)
        lr = G[r, m]
        if lr <= 0.0:
            return False, 0.0, 0.0, 0.0
        l0 -= lr
        x0 += lr * (S[ir, 0] - S[idx0, 0])
        x1 += lr * (S[ir, 1] - S[idx0, 1])
        x2 += lr * (S[ir, 2] - S[idx0, 2])
    return l0 > 0.0, x0, x1, x2


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _edge_dot(S, i0, a, b):
    """``(S_a - S_i0) . (S_b - S_i0)``."""
    acc = 0.0
    for e in range(3):
        acc += (S[a, e] - S[i0, e]) * (S[b, e] - S[i0, e])
    return acc


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _edge_point_dot(S, i0, a):
    """``(S_a - S_i0) . S_i0``."""
    acc = 0.0
    for e in range(3):
        acc += (S[a, e] - S[i0, e]) * S[i0, e]
    return acc


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _gauss(G, m):
    """Solve the m x m Gram system augmented in ``G[:m, :m + 1]`` (Cramer; into column m).

    False when the determinant is below 1e-12 of the diagonal's product (its bound,
    Hadamard's): the points are (nearly) affinely dependent, and a smaller
    sub-simplex carries the closest point.
    """
    if m == 1:
        if G[0, 0] <= 0.0:
            return False
        G[0, 1] /= G[0, 0]
        return True
    if m == 2:
        det = G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]
        if not det > 1e-12 * G[0, 0] * G[1, 1]:
            return False
        x0 = (G[0, 2] * G[1, 1] - G[0, 1] * G[1, 2]) / det
        G[1, 2] = (G[0, 0] * G[1, 2] - G[1, 0] * G[0, 2]) / det
        G[0, 2] = x0
        return True
    det = _det3(G, 0, 1, 2)
    if not det > 1e-12 * G[0, 0] * G[1, 1] * G[2, 2]:
        return False
    x0, x1, x2 = _det3(G, 3, 1, 2) / det, _det3(G, 0, 3, 2) / det, _det3(G, 0, 1, 3) / det
    G[0, 3], G[1, 3], G[2, 3] = x0, x1, x2
    return True


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _det3(G, a, b, c):
    """The determinant of columns a, b, c of ``G[:3]``."""
    return (
        G[0, a] * (G[1, b] * G[2, c] - G[2, b] * G[1, c])
        - G[0, b] * (G[1, a] * G[2, c] - G[2, a] * G[1, c])
        + G[0, c] * (G[1, a] * G[2, b] - G[2, a] * G[1, b])
    )


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _reduce_simplex(S, n, G, v):
    """Closest point ``v`` of the simplex ``S[:n]`` to the origin; ``S`` keeps its support.

    Every sub-simplex holding the newest point ``S[n - 1]`` whose affine closest
    point lies inside it is a candidate, the nearest wins (fewer points on a tie):
    GJK's closest point is never on a face without its newest support point, which
    the previous closest point's direction put beyond every other. Returns the new
    point count, 4 when the tetrahedron encloses the origin.
    """
    best, best_mask, best_k = np.inf, 1 << (n - 1), 5
    for mask in range(1 << (n - 1), 1 << n):
        k = 0
        for i in range(n):
            k += (mask >> i) & 1
        ok, x0, x1, x2 = _subset_point(S, mask, G)
        nn = x0 * x0 + x1 * x1 + x2 * x2
        if ok and (nn < best or (nn == best and k < best_k)):
            best, best_mask, best_k = nn, mask, k
            v[0], v[1], v[2] = x0, x1, x2
    k = 0
    for i in range(n):
        if best_mask & (1 << i):
            for e in range(3):
                S[k, e] = S[i, e]
            k += 1
    return k


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def core_gjk(H, v0, c, M, t, kind, p, S, G, v):
    """Distance [m] from a hull (first vertex ``v0``, centre ``c``) to a core; -1: touching.

    ``M, t`` place the hull in the obstacle frame (:func:`_hull_support`); ``S`` (4, 3),
    ``G`` (3, 4) and ``v`` (3,) are scratch. -1 when the simplex encloses the origin
    or the closest point reaches it. When the bounds have not met in
    :data:`GJK_ITERATIONS`, the upper bound ``|v|`` (never below the distance, so
    the bounding-ball culling stays exact; no test reaches the cap).
    """
    for e in range(3):  # a point of hull - core: the hull's centre minus the core's
        v[e] = t[e] + M[e, 0] * c[0] + M[e, 1] * c[1] + M[e, 2] * c[2]
    n, k = 0, v0
    for _ in range(GJK_ITERATIONS):
        vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
        if vv <= 1e-30:
            return -1.0
        a0, a1, a2, k = _hull_support(H, k, M, t, -v[0], -v[1], -v[2])
        b0, b1, b2 = _core_support(kind, p, v[0], v[1], v[2])
        w0, w1, w2 = a0 - b0, a1 - b1, a2 - b2
        norm = math.sqrt(vv)
        if norm - (v[0] * w0 + v[1] * w1 + v[2] * w2) / norm <= GAP:
            return norm
        for i in range(n):  # no new support point: GJK cannot get closer
            if S[i, 0] == w0 and S[i, 1] == w1 and S[i, 2] == w2:
                return norm
        S[n, 0], S[n, 1], S[n, 2] = w0, w1, w2
        n = _reduce_simplex(S, n + 1, G, v)
        if n == 4:
            return -1.0
    vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    return math.sqrt(vv) if vv > 1e-30 else -1.0


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _hull_low(H, v0, M, t, n0, n1, n2):
    """``min_hull n.x`` over the hull's vertices (obstacle frame)."""
    a0, a1, a2, _ = _hull_support(H, v0, M, t, -n0, -n1, -n2)
    return a0 * n0 + a1 * n1 + a2 * n2


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def core_separation(H, v0, f0, f1, c, M, t, kind, p):
    """The largest separation ``min_hull n.x - max_core n.x`` over the candidate axes [m].

    The axes: minus each hull face normal ``H.n[f0:f1]`` (joint frame; the hull lies
    below ``H.c``, ``n.x <= c``, so ``min_hull (-n).x = -C - n.t'`` in the obstacle
    frame), both directions of the obstacle's three axes, and for a cylinder the
    radial axis through the hull's centre ``c``. A lower bound of the signed distance.
    """
    best, N, C = -np.inf, H.n, H.c
    for f in range(f0, f1):
        m0 = M[0, 0] * N[f, 0] + M[0, 1] * N[f, 1] + M[0, 2] * N[f, 2]
        m1 = M[1, 0] * N[f, 0] + M[1, 1] * N[f, 1] + M[1, 2] * N[f, 2]
        m2 = M[2, 0] * N[f, 0] + M[2, 1] * N[f, 1] + M[2, 2] * N[f, 2]
        top = C[f] + m0 * t[0] + m1 * t[1] + m2 * t[2]  # max_hull m.x
        best = max(best, -top - _core_reach(kind, p, -m0, -m1, -m2))
    for axis in range(3):
        for sign in (1.0, -1.0):
            n0 = sign if axis == 0 else 0.0
            n1 = sign if axis == 1 else 0.0
            n2 = sign if axis == 2 else 0.0
            low = _hull_low(H, v0, M, t, n0, n1, n2)
            best = max(best, low - _core_reach(kind, p, n0, n1, n2))
    if kind > _CAPSULE:
        x0 = t[0] + M[0, 0] * c[0] + M[0, 1] * c[1] + M[0, 2] * c[2]
        x1 = t[1] + M[1, 0] * c[0] + M[1, 1] * c[1] + M[1, 2] * c[2]
        r = math.sqrt(x0 * x0 + x1 * x1)
        if r > 0.0:
            low = _hull_low(H, v0, M, t, x0 / r, x1 / r, 0.0)
            best = max(best, low - _core_reach(kind, p, x0 / r, x1 / r, 0.0))
    return best
