"""Numba kernels of the fast backend: one fused pass per configuration.

Forward kinematics, every link-tip Jacobian, the hand's null-space basis
(Householder QR of ``J_n^T``), the singular values of ``J_i N`` (one-sided Jacobi),
and closed-form signed distances from link capsules to boxes, spheres and
capsules. Everything is read from arrays built from the Pinocchio model by
:mod:`multipreview.evaluator.fast`; nothing about a robot is typed here.

Rows that the kernel cannot settle to the reference's precision (a nearly
singular hand Jacobian, a singular value near the rank tolerance) are flagged and
recomputed by the reference backend.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from multipreview.fastkin import forward_kinematics, jacobian_column

#: Obstacle kinds the kernel handles in closed form; others are left to Coal.
OBS_BOX, OBS_SPHERE, OBS_CAPSULE, OBS_OTHER = 0, 1, 2, -1

RANK_RTOL = 1e-9  # as multipreview.kinematics.RANK_RTOL


@njit(cache=True, error_model="numpy", inline="always")
def _clamp01(x: float) -> float:
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@njit(cache=True, error_model="numpy")
def _point_box_sdf(x0: float, x1: float, x2: float, h: np.ndarray) -> float:
    q0 = abs(x0) - h[0]
    q1 = abs(x1) - h[1]
    q2 = abs(x2) - h[2]
    o0, o1, o2 = max(q0, 0.0), max(q1, 0.0), max(q2, 0.0)
    outside = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2)
    inside = min(max(q0, max(q1, q2)), 0.0)
    return outside + inside


@njit(cache=True, error_model="numpy", inline="always")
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


@njit(cache=True, error_model="numpy", inline="always")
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


@njit(cache=True, error_model="numpy")
def _segment_box_sdf(a: np.ndarray, b: np.ndarray, h: np.ndarray, ts: np.ndarray) -> float:
    """Signed distance from segment [a, b] to a centred axis-aligned box of half sizes h.

    Outside: exact, by minimising the piecewise-quadratic squared distance over the
    segment parameter between the breakpoints where a coordinate crosses a face
    plane. Touching or inside: the exact minimum over the segment of the box's
    signed distance function (convex and piecewise linear there). ``ts`` is
    scratch (8,).
    """
    a0, a1, a2 = a[0], a[1], a[2]
    d0, d1, d2 = b[0] - a0, b[1] - a1, b[2] - a2
    h0, h1, h2 = h[0], h[1], h[2]
    ts[0] = 0.0
    nt = 1
    for k in range(3):
        dk = d0 if k == 0 else (d1 if k == 1 else d2)
        ak = a0 if k == 0 else (a1 if k == 1 else a2)
        hk = h0 if k == 0 else (h1 if k == 1 else h2)
        if dk != 0.0:
            for sgn in (-1.0, 1.0):
                t = (sgn * hk - ak) / dk
                if 0.0 < t < 1.0:  # insertion sort into ts[:nt]
                    i = nt
                    while i > 0 and ts[i - 1] > t:
                        ts[i] = ts[i - 1]
                        i -= 1
                    ts[i] = t
                    nt += 1
    ts[nt] = 1.0
    nt += 1
    best = np.inf
    for iv in range(nt - 1):
        ta, tb = ts[iv], ts[iv + 1]
        tm = 0.5 * (ta + tb)
        qa0, qb0 = _axis_terms(a0, d0, h0, tm)
        qa1, qb1 = _axis_terms(a1, d1, h1, tm)
        qa2, qb2 = _axis_terms(a2, d2, h2, tm)
        qa, qb = qa0 + qa1 + qa2, qb0 + qb1 + qb2
        if qa == 0.0:  # the midpoint is inside all three slabs: the segment enters the box
            best = 0.0
            break
        t = min(max(-qb / qa, ta), tb)
        # on [ta, tb] the squared distance is exactly this quadratic: t is its minimiser
        f = _point_box_dist2(a0 + t * d0, a1 + t * d1, a2 + t * d2, h0, h1, h2)
        if f > best and t == ta:
            break  # convex: increasing from here on
        best = min(best, f)
    if best > 0.0:
        return math.sqrt(best)
    # touching or inside: where the segment is inside, sdf(t) = max_k (s |a_k + t d_k| - h_k),
    # a maximum of six lines in t; its minimum is at an end or where two lines cross.
    best = min(_point_box_sdf(a0, a1, a2, h), _point_box_sdf(b[0], b[1], b[2], h))
    for p in range(6):
        kp = p // 2
        sp = 1.0 if p % 2 == 0 else -1.0
        dp = d0 if kp == 0 else (d1 if kp == 1 else d2)
        ap = a0 if kp == 0 else (a1 if kp == 1 else a2)
        hp = h0 if kp == 0 else (h1 if kp == 1 else h2)
        for qq in range(p + 1, 6):
            kq = qq // 2
            sq = 1.0 if qq % 2 == 0 else -1.0
            dq = d0 if kq == 0 else (d1 if kq == 1 else d2)
            aq = a0 if kq == 0 else (a1 if kq == 1 else a2)
            hq = h0 if kq == 0 else (h1 if kq == 1 else h2)
            slope = sp * dp - sq * dq
            if slope == 0.0:
                continue
            t = ((sq * aq - hq) - (sp * ap - hp)) / slope
            if 0.0 < t < 1.0:
                best = min(best, _point_box_sdf(a0 + t * d0, a1 + t * d1, a2 + t * d2, h))
    return best


@njit(cache=True, error_model="numpy", inline="always")
def _point_segment2(
    x0: float, x1: float, x2: float, p: np.ndarray, d0: float, d1: float, d2: float, dd: float
) -> float:
    """Squared distance from point x to the segment p + t d, t in [0, 1] (dd = d.d)."""
    r0, r1, r2 = x0 - p[0], x1 - p[1], x2 - p[2]
    t = _clamp01((r0 * d0 + r1 * d1 + r2 * d2) / dd) if dd > 0.0 else 0.0
    e0, e1, e2 = r0 - t * d0, r1 - t * d1, r2 - t * d2
    return e0 * e0 + e1 * e1 + e2 * e2


@njit(cache=True, error_model="numpy")
def _segment_segment(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> float:
    """Distance between segments [p1, q1] and [p2, q2] (Ericson, Real-Time Collision Detection)."""
    d10, d11, d12 = q1[0] - p1[0], q1[1] - p1[1], q1[2] - p1[2]
    d20, d21, d22 = q2[0] - p2[0], q2[1] - p2[1], q2[2] - p2[2]
    r0, r1, r2 = p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * r0 + d21 * r1 + d22 * r2
    eps = 1e-300
    if a <= eps and e <= eps:
        s = 0.0
        t = 0.0
    elif a <= eps:
        s = 0.0
        t = _clamp01(f / e)
    else:
        c = d10 * r0 + d11 * r1 + d12 * r2
        if e <= eps:
            t = 0.0
            s = _clamp01(-c / a)
        else:
            bb = d10 * d20 + d11 * d21 + d12 * d22
            denom = a * e - bb * bb
            s = _clamp01((bb * f - c * e) / denom) if denom > 0.0 else 0.0
            t = (bb * s + f) / e
            if t < 0.0:
                t = 0.0
                s = _clamp01(-c / a)
            elif t > 1.0:
                t = 1.0
                s = _clamp01((bb - c) / a)
    x0 = r0 + s * d10 - t * d20
    x1 = r1 + s * d11 - t * d21
    x2 = r2 + s * d12 - t * d22
    best = x0 * x0 + x1 * x1 + x2 * x2
    # nearly parallel segments make (s, t) ill-conditioned; an endpoint is then closest
    best = min(best, _point_segment2(p1[0], p1[1], p1[2], p2, d20, d21, d22, e))
    best = min(best, _point_segment2(q1[0], q1[1], q1[2], p2, d20, d21, d22, e))
    best = min(best, _point_segment2(p2[0], p2[1], p2[2], p1, d10, d11, d12, a))
    best = min(best, _point_segment2(q2[0], q2[1], q2[2], p1, d10, d11, d12, a))
    return math.sqrt(best)


@njit(cache=True, error_model="numpy")
def _one(q, model, rows, generic, caps, obs, S, ranks_out, vol_out, dist_out):
    """Evaluate one configuration; return True if the row needs the reference backend.

    ``model``, ``caps`` and ``obs`` are the array groups of :mod:`multipreview.evaluator.fast`;
    ``S`` is the scratch of :func:`_scratch`.
    """
    R_par, p_par, axis, prismatic, tip_local = model
    cap_joint, cap_a, cap_b, cap_r, cap_link = caps
    obs_kind, obs_R, obs_p, obs_param = obs
    Rw, pw, aw, tips, J, A, Qm, v, B, sig, wa, wb, ta, tb, h, z0, z1, R0, rot, tsort, col = S
    n = q.shape[0]
    m = rows.shape[0]
    kd = n - m
    flag = False
    forward_kinematics(q, R_par, p_par, axis, prismatic, tip_local, Rw, pw, aw, tips, R0, rot)
    # task-selected link-tip Jacobians J[i, :, j], zero for j > i (Eq. 5)
    for i in range(n):
        for j in range(n):
            if j > i:
                for r in range(m):
                    J[i, r, j] = 0.0
                continue
            jacobian_column(tips, pw, aw, prismatic, i, j, col)
            for r in range(m):
                J[i, r, j] = col[rows[r]]
    # null-space basis of J_n: Householder QR of A = J_n^T (n x m), N = Q[:, m:]
    for a in range(n):
        for b in range(m):
            A[a, b] = J[n - 1, b, a]
        for b in range(n):
            Qm[a, b] = 1.0 if a == b else 0.0
    dmax = 0.0
    dmin = np.inf
    for kk in range(m):
        nrm = 0.0
        for a in range(kk, n):
            nrm += A[a, kk] * A[a, kk]
        nrm = math.sqrt(nrm)
        alpha = -nrm if A[kk, kk] >= 0.0 else nrm
        dmax = max(dmax, nrm)
        dmin = min(dmin, nrm)
        for a in range(kk, n):
            v[a] = A[a, kk]
        v[kk] -= alpha
        vn2 = 0.0
        for a in range(kk, n):
            vn2 += v[a] * v[a]
        if vn2 <= 0.0:
            continue
        for b in range(kk, m):
            s = 0.0
            for a in range(kk, n):
                s += v[a] * A[a, b]
            f = 2.0 * s / vn2
            for a in range(kk, n):
                A[a, b] -= f * v[a]
        for a in range(n):
            s = 0.0
            for c in range(kk, n):
                s += Qm[a, c] * v[c]
            f = 2.0 * s / vn2
            for c in range(kk, n):
                Qm[a, c] -= f * v[c]
    if dmin <= 1e-6 * max(1.0, dmax):
        flag = True
    # per intermediate link: singular values of B = J_i N (m x kd), one-sided Jacobi
    for i in range(n - 1):
        for r in range(m):
            for c in range(kd):
                s = 0.0
                for j in range(i + 1):
                    s += J[i, r, j] * Qm[j, m + c]
                B[r, c] = s
        for _sweep in range(40):
            off = 0.0
            for p in range(kd - 1):
                for qq in range(p + 1, kd):
                    al = 0.0
                    be = 0.0
                    ga = 0.0
                    for r in range(m):
                        al += B[r, p] * B[r, p]
                        be += B[r, qq] * B[r, qq]
                        ga += B[r, p] * B[r, qq]
                    if ga == 0.0 or al * be == 0.0:
                        continue
                    rel = abs(ga) / math.sqrt(al * be)
                    if rel <= 1e-15:
                        continue
                    off = max(off, rel)
                    zeta = (be - al) / (2.0 * ga)
                    t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                    cs = 1.0 / math.sqrt(1.0 + t * t)
                    sn = cs * t
                    for r in range(m):
                        bp = B[r, p]
                        bq = B[r, qq]
                        B[r, p] = cs * bp - sn * bq
                        B[r, qq] = sn * bp + cs * bq
            if off <= 1e-15:
                break
        smax = 0.0
        for c in range(kd):
            s = 0.0
            for r in range(m):
                s += B[r, c] * B[r, c]
            sig[c] = math.sqrt(s)
            smax = max(smax, sig[c])
        tol = RANK_RTOL * max(1.0, smax)
        rank = 0
        for c in range(kd):
            if sig[c] > tol:
                rank += 1
            # Jacobi and LAPACK's SVD are both accurate to ~1e-15 * sigma_max: a rank
            # decision can differ from the reference's only this close to the tolerance.
            if abs(sig[c] - tol) < 1e-12 * max(1.0, smax):
                flag = True
        for c in range(1, kd):  # sort the singular values, largest first
            x = sig[c]
            e = c
            while e > 0 and sig[e - 1] < x:
                sig[e] = sig[e - 1]
                e -= 1
            sig[e] = x
        vol = 1.0
        for c in range(generic[i]):  # the top g_i values (manipulability.py: the volume)
            vol *= sig[c]
        ranks_out[i] = rank
        vol_out[i] = vol if generic[i] > 0 else 0.0
    # signed distances of link capsules to the analytic obstacles
    for i in range(n - 1):
        dist_out[i] = np.inf
    for cc in range(cap_joint.shape[0]):
        j = cap_joint[cc] - 1
        for r in range(3):
            wa[r] = (
                pw[j, r]
                + Rw[j, r, 0] * cap_a[cc, 0]
                + Rw[j, r, 1] * cap_a[cc, 1]
                + Rw[j, r, 2] * cap_a[cc, 2]
            )
            wb[r] = (
                pw[j, r]
                + Rw[j, r, 0] * cap_b[cc, 0]
                + Rw[j, r, 1] * cap_b[cc, 1]
                + Rw[j, r, 2] * cap_b[cc, 2]
            )
        best = np.inf
        for o in range(obs_kind.shape[0]):
            kind = obs_kind[o]
            if kind == OBS_OTHER:
                continue
            for r in range(3):  # into the obstacle's frame: R_o^T (x - p_o)
                ta[r] = 0.0
                tb[r] = 0.0
                for e in range(3):
                    ta[r] += obs_R[o, e, r] * (wa[e] - obs_p[o, e])
                    tb[r] += obs_R[o, e, r] * (wb[e] - obs_p[o, e])
            if kind == OBS_BOX:
                h[0], h[1], h[2] = obs_param[o, 0], obs_param[o, 1], obs_param[o, 2]
                dd = _segment_box_sdf(ta, tb, h, tsort)
            elif kind == OBS_SPHERE:
                z0[0] = z0[1] = z0[2] = 0.0
                dd = _segment_segment(ta, tb, z0, z0) - obs_param[o, 0]
            else:
                z0[0] = z0[1] = 0.0
                z1[0] = z1[1] = 0.0
                z0[2] = -obs_param[o, 1]
                z1[2] = obs_param[o, 1]
                dd = _segment_segment(ta, tb, z0, z1) - obs_param[o, 0]
            best = min(best, dd - cap_r[cc])
        li = cap_link[cc]
        dist_out[li] = min(dist_out[li], best)
    return flag


@njit(cache=True, error_model="numpy")
def _scratch(n, m):
    kd = max(n - m, 1)
    return (
        np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)),
        np.empty((n, m, n)), np.empty((n, m)), np.empty((n, n)), np.empty(n),
        np.empty((m, kd)), np.empty(kd), np.empty(3), np.empty(3), np.empty(3), np.empty(3),
        np.empty(3), np.empty(3), np.empty(3), np.empty((3, 3)), np.empty((3, 3)),
        np.empty(8), np.empty(6),
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def _evaluate_range(start, stop, Q, model, rows, generic, caps, obs, ranks, vols, dists, flags):
    S = _scratch(Q.shape[1], rows.shape[0])
    for k in range(start, stop):
        flags[k] = _one(Q[k], model, rows, generic, caps, obs, S, ranks[k], vols[k], dists[k])


@njit(cache=True, error_model="numpy")
def evaluate_serial(Q, model, rows, generic, caps, obs, ranks, vols, dists, flags):
    """Evaluate every row of Q on the calling thread."""
    _evaluate_range(0, Q.shape[0], Q, model, rows, generic, caps, obs, ranks, vols, dists, flags)


@njit(cache=True, error_model="numpy", parallel=True)
def evaluate_parallel(Q, model, rows, generic, caps, obs, ranks, vols, dists, flags, n_chunks):
    """Evaluate the rows of Q in ``n_chunks`` chunks over numba's threads."""
    N = Q.shape[0]
    for c in prange(n_chunks):
        start, stop = c * N // n_chunks, (c + 1) * N // n_chunks
        _evaluate_range(start, stop, Q, model, rows, generic, caps, obs, ranks, vols, dists, flags)
