"""Signed distances from link capsules to boxes, spheres, capsules and cylinders.

Obstacles are centred in their own frame: a box of half sizes h, a sphere of
radius r, a capsule or a cylinder of radius r and half length l along z. Link
capsules are segments with a radius. All distances are in metres, negative when
penetrating. Boxes, spheres and capsules have closed forms; a cylinder's distance
is the minimum of its (convex) signed distance function along the segment, found
by golden-section search. Link convex hulls (a mesh's) go through
:mod:`~multipreview.kernels.hull` (:func:`hull_distance`). Tests hold these to brute
force and to Coal.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from multipreview.kernels import (
    NO_NRT,
    OBS_BOX,
    OBS_CAPSULE,
    OBS_CYLINDER,
    OBS_OTHER,
    OBS_SPHERE,
)
from multipreview.kernels.hull import HullArrays, core_gjk, core_separation

__all__ = ["OBS_BOX", "OBS_CAPSULE", "OBS_CYLINDER", "OBS_OTHER", "OBS_SPHERE"]

#: Golden-section steps of :func:`segment_cylinder_sdf`: the bracket shrinks to
#: 0.618^90 ~ 1e-19 of the segment, below double precision.
CYLINDER_STEPS = 90


class DistanceScratch(NamedTuple):
    """Work arrays of the capsule-obstacle distances.

    Attributes:
        wa, wb: ``(3,)`` a link segment's ends in the world [m].
        ta, tb: ``(3,)`` the same in an obstacle's frame [m].
        h: ``(3,)`` a box's half sizes [m].
        z0, z1: ``(3,)`` an obstacle segment's ends [m].
        tsort: ``(8,)`` sorted breakpoints of :func:`segment_box_sdf`.
        hm, ht: ``(3, 3)``, ``(3,)`` a hull's placement in an obstacle's frame.
        hs, hg, hv: ``(4, 3)``, ``(3, 4)``, ``(3,)`` GJK's simplex, Gram system and
            closest point (:func:`~multipreview.kernels.hull.core_gjk`).
        hc: ``(3,)`` a hull's centre in the world [m].
    """

    wa: NDArray[np.float64]
    wb: NDArray[np.float64]
    ta: NDArray[np.float64]
    tb: NDArray[np.float64]
    h: NDArray[np.float64]
    z0: NDArray[np.float64]
    z1: NDArray[np.float64]
    tsort: NDArray[np.float64]
    hm: NDArray[np.float64]
    ht: NDArray[np.float64]
    hs: NDArray[np.float64]
    hg: NDArray[np.float64]
    hv: NDArray[np.float64]
    hc: NDArray[np.float64]


@njit(cache=True, nogil=True, error_model="numpy")
def distance_scratch():
    """A :class:`DistanceScratch` (uninitialised)."""
    return DistanceScratch(
        np.empty(3),
        np.empty(3),
        np.empty(3),
        np.empty(3),
        np.empty(3),
        np.empty(3),
        np.empty(3),
        np.empty(8),
        np.empty((3, 3)),
        np.empty(3),
        np.empty((4, 3)),
        np.empty((3, 4)),
        np.empty(3),
        np.empty(3),
    )


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _clamp01(x: float) -> float:
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def point_box_sdf(x0: float, x1: float, x2: float, h: np.ndarray) -> float:
    """Signed distance of point x to the centred box of half sizes h [m]."""
    q0 = abs(x0) - h[0]
    q1 = abs(x1) - h[1]
    q2 = abs(x2) - h[2]
    o0, o1, o2 = max(q0, 0.0), max(q1, 0.0), max(q2, 0.0)
    outside = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2)
    inside = min(max(q0, max(q1, q2)), 0.0)
    return outside + inside


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _point_box_dist2(x0: float, x1: float, x2: float, h0: float, h1: float, h2: float) -> float:
    e0 = abs(x0) - h0
    e1 = abs(x1) - h1
    e2 = abs(x2) - h2
    s = 0.0
    if e0 > 0.0:
        s += e0 * e0
    if e1 > 0.0:
        s += e1 * e1
    if e2 > 0.0:
        s += e2 * e2
    return s


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _axis_terms(a: float, d: float, h: float, tm: float) -> tuple[float, float]:
    """One axis's part of the squared distance's quadratic on an interval: (d^2, d (a -+ h)).

    ``tm`` is a parameter inside the interval; the axis is active when the segment is
    outside the slab ``|x| <= h`` there.
    """
    x = a + tm * d
    if x > h:
        return d * d, d * (a - h)
    if x < -h:
        return d * d, d * (a + h)
    return 0.0, 0.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _face_breakpoints(a, d0, d1, d2, h, ts):
    """Sorted parameters in (0, 1) where a + t d crosses a face plane, framed by 0 and 1.

    Returns their count (into ``ts``, at most 8).
    """
    ts[0] = 0.0
    nt = 1
    for k in range(3):
        dk = d0 if k == 0 else (d1 if k == 1 else d2)
        if dk != 0.0:
            for sgn in (-1.0, 1.0):
                t = (sgn * h[k] - a[k]) / dk
                if 0.0 < t < 1.0:  # insertion sort into ts[:nt]
                    i = nt
                    while i > 0 and ts[i - 1] > t:
                        ts[i] = ts[i - 1]
                        i -= 1
                    ts[i] = t
                    nt += 1
    ts[nt] = 1.0
    return nt + 1


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _outside_distance2(a, d0, d1, d2, h, ts, nt):
    """Minimum squared distance of the segment to the box (0 if it enters it).

    On each interval between breakpoints the squared distance is one quadratic in t.
    """
    a0, a1, a2 = a[0], a[1], a[2]
    h0, h1, h2 = h[0], h[1], h[2]
    best = np.inf
    for iv in range(nt - 1):
        ta, tb = ts[iv], ts[iv + 1]
        tm = 0.5 * (ta + tb)
        qa0, qb0 = _axis_terms(a0, d0, h0, tm)
        qa1, qb1 = _axis_terms(a1, d1, h1, tm)
        qa2, qb2 = _axis_terms(a2, d2, h2, tm)
        qa, qb = qa0 + qa1 + qa2, qb0 + qb1 + qb2
        if qa == 0.0:  # the midpoint is inside all three slabs: the segment enters the box
            return 0.0
        t = min(max(-qb / qa, ta), tb)
        # on [ta, tb] the squared distance is exactly this quadratic: t is its minimiser
        f = _point_box_dist2(a0 + t * d0, a1 + t * d1, a2 + t * d2, h0, h1, h2)
        if f > best and t == ta:
            break  # convex: increasing from here on
        best = min(best, f)
    return best


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _inside_sdf(a, b, d0, d1, d2, h):
    """Minimum over the segment of the box's SDF where the segment touches or enters the box.

    There ``sdf(t) = max_k (s |a_k + t d_k| - h_k)``, a maximum of six lines in t; its
    minimum is at an end or where two lines cross.
    """
    best = min(point_box_sdf(a[0], a[1], a[2], h), point_box_sdf(b[0], b[1], b[2], h))
    for p in range(6):
        kp = p // 2
        sp = 1.0 if p % 2 == 0 else -1.0
        dp = d0 if kp == 0 else (d1 if kp == 1 else d2)
        for qq in range(p + 1, 6):
            kq = qq // 2
            sq = 1.0 if qq % 2 == 0 else -1.0
            dq = d0 if kq == 0 else (d1 if kq == 1 else d2)
            slope = sp * dp - sq * dq
            if slope == 0.0:
                continue
            t = ((sq * a[kq] - h[kq]) - (sp * a[kp] - h[kp])) / slope
            if 0.0 < t < 1.0:
                best = min(best, point_box_sdf(a[0] + t * d0, a[1] + t * d1, a[2] + t * d2, h))
    return best


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def segment_box_sdf(a: np.ndarray, b: np.ndarray, h: np.ndarray, ts: np.ndarray) -> float:
    """Signed distance from segment [a, b] to a centred axis-aligned box of half sizes h.

    Outside: exact, by minimising the piecewise-quadratic squared distance over the
    segment parameter between the breakpoints where a coordinate crosses a face
    plane. Touching or inside: the exact minimum over the segment of the box's
    signed distance function (convex and piecewise linear there). ``ts`` is
    scratch (8,).
    """
    d0, d1, d2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    nt = _face_breakpoints(a, d0, d1, d2, h, ts)
    best = _outside_distance2(a, d0, d1, d2, h, ts, nt)
    if best > 0.0:
        return math.sqrt(best)
    return _inside_sdf(a, b, d0, d1, d2, h)


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _point_segment2(
    x0: float, x1: float, x2: float, p: np.ndarray, d0: float, d1: float, d2: float, dd: float
) -> float:
    """Squared distance from point x to the segment p + t d, t in [0, 1] (dd = d.d)."""
    r0, r1, r2 = x0 - p[0], x1 - p[1], x2 - p[2]
    t = _clamp01((r0 * d0 + r1 * d1 + r2 * d2) / dd) if dd > 0.0 else 0.0
    e0, e1, e2 = r0 - t * d0, r1 - t * d1, r2 - t * d2
    return e0 * e0 + e1 * e1 + e2 * e2


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _closest_parameters(a, e, f, c, bb, denom):
    """Ericson's closest-point parameters (s, t) of two segments from their dot products.

    ``denom`` is ``|d1 x d2|^2``, written ``a e - bb^2`` by Ericson.
    """
    eps = 1e-300
    if a <= eps and e <= eps:
        return 0.0, 0.0
    if a <= eps:
        return 0.0, _clamp01(f / e)
    if e <= eps:
        return _clamp01(-c / a), 0.0
    s = _clamp01((bb * f - c * e) / denom) if denom > 0.0 else 0.0
    t = (bb * s + f) / e
    if t < 0.0:
        return _clamp01(-c / a), 0.0
    if t > 1.0:
        return _clamp01((bb - c) / a), 1.0
    return s, t


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _pair_distance2(r0, r1, r2, d10, d11, d12, d20, d21, d22, a, e, f, c, bb, denom):
    """Squared distance of the two segment points :func:`_closest_parameters` gives."""
    s, t = _closest_parameters(a, e, f, c, bb, denom)
    x0 = r0 + s * d10 - t * d20
    x1 = r1 + s * d11 - t * d21
    x2 = r2 + s * d12 - t * d22
    return x0 * x0 + x1 * x1 + x2 * x2


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def segment_segment(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> float:
    """Distance between segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision Detection)."""
    d10, d11, d12 = q1[0] - p1[0], q1[1] - p1[1], q1[2] - p1[2]
    d20, d21, d22 = q2[0] - p2[0], q2[1] - p2[1], q2[2] - p2[2]
    r0, r1, r2 = p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * r0 + d21 * r1 + d22 * r2
    c = d10 * r0 + d11 * r1 + d12 * r2
    bb = d10 * d20 + d11 * d21 + d12 * d22
    denom = a * e - bb * bb
    best = _pair_distance2(r0, r1, r2, d10, d11, d12, d20, d21, d22, a, e, f, c, bb, denom)
    if denom < 1e-6 * a * e:
        # nearly parallel: a e - bb^2 cancels; the cross product's square does not
        # (crossing segments at 6e-8 rad were 1e-9 m off, 2026-12-22)
        x0, x1, x2 = d11 * d22 - d12 * d21, d12 * d20 - d10 * d22, d10 * d21 - d11 * d20
        cross = x0 * x0 + x1 * x1 + x2 * x2
        pair = _pair_distance2(r0, r1, r2, d10, d11, d12, d20, d21, d22, a, e, f, c, bb, cross)
        best = min(best, pair)
    # nearly parallel segments make (s, t) ill-conditioned; an endpoint is then closest
    best = min(best, _point_segment2(p1[0], p1[1], p1[2], p2, d20, d21, d22, e))
    best = min(best, _point_segment2(q1[0], q1[1], q1[2], p2, d20, d21, d22, e))
    best = min(best, _point_segment2(p2[0], p2[1], p2[2], p1, d10, d11, d12, a))
    best = min(best, _point_segment2(q2[0], q2[1], q2[2], p1, d10, d11, d12, a))
    return math.sqrt(best)


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def point_cylinder_sdf(x0: float, x1: float, x2: float, r: float, hl: float) -> float:
    """Signed distance [m] from a point to the solid cylinder of radius r, half length hl on z."""
    dr = math.sqrt(x0 * x0 + x1 * x1) - r
    dz = abs(x2) - hl
    if dr <= 0.0 and dz <= 0.0:
        return max(dr, dz)
    dr, dz = max(dr, 0.0), max(dz, 0.0)
    return math.sqrt(dr * dr + dz * dz)


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _cylinder_sdf_at(a, b, t, r, hl):
    """:func:`point_cylinder_sdf` at the point ``a + t (b - a)`` of the segment."""
    return point_cylinder_sdf(
        a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]), r, hl
    )


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def segment_cylinder_sdf(a: np.ndarray, b: np.ndarray, r: float, hl: float) -> float:
    """Minimum over segment [a, b] of the centred z-cylinder's signed distance [m].

    The signed distance function of a convex set is convex, so along the segment it
    has one minimum (or a flat bottom), which golden-section search brackets to
    :data:`CYLINDER_STEPS` ratios; the ends are checked too. Outside, this is the
    exact segment-cylinder distance; inside, the deepest point's depth (the
    convention of :func:`segment_box_sdf`).
    """
    g = 0.5 * (math.sqrt(5.0) - 1.0)
    lo, hi = 0.0, 1.0
    u, v = hi - g, g
    fu, fv = _cylinder_sdf_at(a, b, u, r, hl), _cylinder_sdf_at(a, b, v, r, hl)
    for _ in range(CYLINDER_STEPS):
        if fu <= fv:
            hi, v, fv = v, u, fu
            u = hi - g * (hi - lo)
            fu = _cylinder_sdf_at(a, b, u, r, hl)
        else:
            lo, u, fu = u, v, fv
            v = lo + g * (hi - lo)
            fv = _cylinder_sdf_at(a, b, v, r, hl)
    ends = min(_cylinder_sdf_at(a, b, 0.0, r, hl), _cylinder_sdf_at(a, b, 1.0, r, hl))
    return min(fu, fv, ends)


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _place(Rw, pw, j, local, cc, out):
    """``out = p_j + R_j local[cc]``: a point fixed in joint frame j, in the world [m]."""
    for r in range(3):
        out[r] = (
            pw[j, r]
            + Rw[j, r, 0] * local[cc, 0]
            + Rw[j, r, 1] * local[cc, 1]
            + Rw[j, r, 2] * local[cc, 2]
        )


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def capsule_distance(prob, Rw, pw, ds, cc):
    """Signed distance [m] of link capsule ``cc`` to the analytic obstacles (+inf: none).

    ``prob`` carries the link capsules ``cap_joint, cap_a, cap_b, cap_r, cap_link`` and
    the obstacles ``obs_*``; ``Rw, pw`` are the joint frames, ``ds`` a
    :class:`DistanceScratch`. The capsule's segment is taken into each obstacle's
    frame, ``R_o^T (x - p_o)``, where the obstacle is centred (one loop: helper calls
    with many arrays cost more than the maths here).
    """
    cap_joint, cap_a, cap_b, cap_r = prob.cap_joint, prob.cap_a, prob.cap_b, prob.cap_r
    obs_kind, obs_R, obs_p, obs_param = prob.obs_kind, prob.obs_R, prob.obs_p, prob.obs_param
    wa, wb, ta, tb, h, z0, z1 = ds.wa, ds.wb, ds.ta, ds.tb, ds.h, ds.z0, ds.z1
    j = cap_joint[cc] - 1
    _place(Rw, pw, j, cap_a, cc, wa)
    _place(Rw, pw, j, cap_b, cc, wb)
    best = np.inf
    for o in range(obs_kind.shape[0]):
        kind = obs_kind[o]
        if kind == OBS_OTHER:
            continue
        for r in range(3):
            ta[r] = 0.0
            tb[r] = 0.0
            for e in range(3):
                ta[r] += obs_R[o, e, r] * (wa[e] - obs_p[o, e])
                tb[r] += obs_R[o, e, r] * (wb[e] - obs_p[o, e])
        if kind == OBS_BOX:
            h[0], h[1], h[2] = obs_param[o, 0], obs_param[o, 1], obs_param[o, 2]
            dd = segment_box_sdf(ta, tb, h, ds.tsort)
        elif kind == OBS_SPHERE:
            z0[0] = z0[1] = z0[2] = 0.0
            dd = segment_segment(ta, tb, z0, z0) - obs_param[o, 0]
        else:  # OBS_CAPSULE, OBS_CYLINDER (the model arrays hold no other kind)
            z0[0] = z0[1] = 0.0
            z1[0] = z1[1] = 0.0
            z0[2] = -obs_param[o, 1]
            z1[2] = obs_param[o, 1]
            dd = segment_segment(ta, tb, z0, z1) - obs_param[o, 0]
            if kind == OBS_CYLINDER and dd - cap_r[cc] < best:
                # the capsule of the cylinder's axis contains it: dd is a lower bound
                dd = segment_cylinder_sdf(ta, tb, obs_param[o, 0], obs_param[o, 1])
        best = min(best, dd - cap_r[cc])
    return best


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _hull_pair(prob, Rw, pw, ds, hh, o):
    """Signed distance [m] of link hull ``hh`` to obstacle ``o`` (an analytic one).

    GJK to the obstacle's core, or the largest separation when they touch
    (:mod:`~multipreview.kernels.hull`), minus the obstacle's radius.
    """
    obs_R, obs_p, kind, p = prob.obs_R, prob.obs_p, prob.obs_kind[o], prob.obs_param[o]
    M, t, j = ds.hm, ds.ht, prob.hull_joint[hh] - 1
    for r in range(3):  # M = R_o^T R_j, t = R_o^T (p_j - p_o)
        t[r] = 0.0
        for e in range(3):
            t[r] += obs_R[o, e, r] * (pw[j, e] - obs_p[o, e])
            M[r, e] = 0.0
            for k in range(3):
                M[r, e] += obs_R[o, k, r] * Rw[j, k, e]
    H = HullArrays(prob.hull_v, prob.hull_nbr_start, prob.hull_nbr, prob.hull_n, prob.hull_c)
    c, v0 = prob.hull_centre[hh], prob.hull_vstart[hh]
    dd = core_gjk(H, v0, c, M, t, kind, p, ds.hs, ds.hg, ds.hv)
    if dd < 0.0:
        f0, f1 = prob.hull_fstart[hh], prob.hull_fstart[hh + 1]
        dd = core_separation(H, v0, f0, f1, c, M, t, kind, p)
    return dd - (p[0] if kind in (OBS_SPHERE, OBS_CAPSULE) else 0.0)


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _hull_bound(prob, cw, hh, o):
    """A lower bound [m] of hull ``hh``'s distance to obstacle ``o``, from its bounding ball.

    ``cw`` is the hull's centre in the world; the ball of radius ``hull_radius``
    about it holds the hull. When the bound is > 0 the two are apart.
    """
    R, q, kind, p = prob.obs_R, prob.obs_p, prob.obs_kind[o], prob.obs_param[o]
    x0 = (
        R[o, 0, 0] * (cw[0] - q[o, 0])
        + R[o, 1, 0] * (cw[1] - q[o, 1])
        + R[o, 2, 0] * (cw[2] - q[o, 2])
    )
    x1 = (
        R[o, 0, 1] * (cw[0] - q[o, 0])
        + R[o, 1, 1] * (cw[1] - q[o, 1])
        + R[o, 2, 1] * (cw[2] - q[o, 2])
    )
    x2 = (
        R[o, 0, 2] * (cw[0] - q[o, 0])
        + R[o, 1, 2] * (cw[1] - q[o, 1])
        + R[o, 2, 2] * (cw[2] - q[o, 2])
    )
    if kind == OBS_BOX:
        core = point_box_sdf(x0, x1, x2, p)
    elif kind == OBS_CYLINDER:
        core = point_cylinder_sdf(x0, x1, x2, p[0], p[1])
    else:  # a sphere's point, a capsule's segment (half length p[1]; 0 for a sphere)
        z = 0.0 if kind == OBS_SPHERE else max(-p[1], min(p[1], x2))
        core = math.sqrt(x0 * x0 + x1 * x1 + (x2 - z) * (x2 - z)) - p[0]
    return core - prob.hull_radius[hh]


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def hull_distance(prob, Rw, pw, ds, hh, cutoff):
    """``min(cutoff, d)``, d the signed distance [m] of link hull ``hh`` to the analytic obstacles.

    ``prob`` carries the hulls ``hull_*`` (:class:`~multipreview.kernels.amsip.AmsipProblem`)
    and the obstacles ``obs_*``. The obstacle with the smallest :func:`_hull_bound`
    goes first; an obstacle whose bound is > 0 and >= the smallest distance so far
    is skipped (it cannot be nearer), so the minimum is the one every pair gives.
    """
    cw, c, j = ds.hc, prob.hull_centre[hh], prob.hull_joint[hh] - 1
    for r in range(3):
        cw[r] = pw[j, r] + Rw[j, r, 0] * c[0] + Rw[j, r, 1] * c[1] + Rw[j, r, 2] * c[2]
    first, low = -1, np.inf
    for o in range(prob.obs_kind.shape[0]):
        if prob.obs_kind[o] != OBS_OTHER:
            lb = _hull_bound(prob, cw, hh, o)
            if lb < low:
                first, low = o, lb
    if first < 0:
        return cutoff
    best = min(cutoff, _hull_pair(prob, Rw, pw, ds, hh, first))
    for o in range(prob.obs_kind.shape[0]):
        if o == first or prob.obs_kind[o] == OBS_OTHER:
            continue
        lb = _hull_bound(prob, cw, hh, o)
        if lb > 0.0 and lb >= best:
            continue
        best = min(best, _hull_pair(prob, Rw, pw, ds, hh, o))
    return best


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def hull_distances(hull_joint, prob, Rw, pw, ds, links, dist_out):
    """Lower ``dist_out`` to each link hull's :func:`hull_distance` (the links in ``links``).

    ``hull_joint`` is ``prob.hull_joint``, None for a robot without hulls: numba then
    prunes this body, and no kernel of such a robot compiles the hull code (it made
    a cold compile of a MultiPreview run 33 % longer). ``links`` None: every link.
    """
    if hull_joint is None:
        return
    for hh in range(hull_joint.shape[0]):
        li = prob.hull_link[hh]
        if links is None or links[li]:
            dist_out[li] = hull_distance(prob, Rw, pw, ds, hh, dist_out[li])


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def link_distances(prob, Rw, pw, ds, dist_out):
    """Each intermediate link's signed distance to the analytic obstacles into ``dist_out``.

    The minimum of :func:`capsule_distance` over the link's capsules and of
    :func:`hull_distance` over its hulls; a link with neither gets +inf.
    """
    for i in range(dist_out.shape[0]):
        dist_out[i] = np.inf
    for cc in range(prob.cap_joint.shape[0]):
        li = prob.cap_link[cc]
        dist_out[li] = min(dist_out[li], capsule_distance(prob, Rw, pw, ds, cc))
    hull_distances(prob.hull_joint, prob, Rw, pw, ds, None, dist_out)


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def some_link_distances(prob, Rw, pw, ds, links, dist_out):
    """:func:`link_distances` of the links where ``links`` is True; the others untouched."""
    for i in range(dist_out.shape[0]):
        if links[i]:
            dist_out[i] = np.inf
    for cc in range(prob.cap_joint.shape[0]):
        li = prob.cap_link[cc]
        if links[li]:
            dist_out[li] = min(dist_out[li], capsule_distance(prob, Rw, pw, ds, cc))
    hull_distances(prob.hull_joint, prob, Rw, pw, ds, links, dist_out)
