"""The control law compiled: Eqs. 27-28 with the barriers, one call per control period.

The same maths as :class:`multipreview.preview.base.Controller` (``velocities``,
``barriers``, ``least_change``, ``soft_change``), held to it by the tests: the hand
part ``J_n^+ dr_nd``, the attraction ``K_v E (q_ref - q)`` scaled onto the speed
limits, and its least change under the speed limits (hard), the potential barrier
of every link inside ``d_s`` (gradient by central differences of the link distances)
and the joint-limit barrier (soft, by weight). The least-distance programmes are
solved by Lawson and Hanson's reduction to non-negative least squares, with their
NNLS active-set method (Solving Least Squares Problems, ch. 23; scipy's ``nnls``
is the same method).

Two shortcuts change no result: where the attraction already meets every row,
:func:`meets` says so before any row is stacked (``least_change``'s own first test,
row by row), and a link whose row the speed limits imply by :func:`gradient_bound`
(a Lipschitz bound from its shapes' reach) gets no central differences.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.experimental import structref
from numpy.typing import NDArray

from multipreview.kernels import NO_NRT
from multipreview.kernels.amsip import RANK_RTOL
from multipreview.kernels.chart import chart_scratch, task_residual
from multipreview.kernels.distance import distance_scratch, link_distances, some_link_distances
from multipreview.kernels.kinematics import (
    chain_frames,
    chain_joint_frames,
    frames_scratch,
    jacobian_column,
)
from multipreview.kernels.linalg import matmul, matvec
from multipreview.kernels.path import path_point

#: Status bits of :func:`control_law` (= ``multipreview.preview.compiled.LawStatus``).
LAW_OK, LAW_TASK, LAW_SPEED, LAW_POTENTIAL, LAW_LIMIT, LAW_OVERFLOW = 0, 1, 2, 4, 8, 16

#: The least a soft row may give way by, per unit of its missed fraction [rad/s]: a row
#: that holds at ``x_0`` can still give way to a heavier one, at a high price. The
#: Python law (``preview.base.soft_change``) takes it from here.
GIVE = 0.1

#: The soft rows' weights (``preview.base.Controller.barriers`` takes them from here):
#: a link going further into ``d_s`` than its barrier allows, a joint likewise, and
#: the push of either back out below its margin.
LINK_WEIGHT, JOINT_WEIGHT, PUSH_WEIGHT = 1e3, 1e2, 10.0


class LawProblem(NamedTuple):
    """The control law's fixed inputs (flat, like the other problems).

    Flat, not the field's ``ChartProblem`` and the evaluator's ``AmsipProblem`` nested:
    numba unboxes every field of a nested problem at each call, and those carry
    fields the law does not read; ``bench_controller.py``'s ``law_call`` time rose
    with them (tried on 2026-12-14). The fields are read from those problems
    (:class:`~multipreview.preview.compiled.CompiledLaw`), so their values have one
    source.

    Attributes:
        R_par, p_par, axis, prismatic, tip_local, hand_rotation: the chain
            (:class:`~multipreview.kernels.model.ModelArrays`).
        rows: ``(m,)`` task rows of the 6-row hand Jacobian.
        red: ``(k,)`` indices of the redundant joints.
        cap_joint, cap_a, cap_b, cap_r, cap_link, hull_*, obs_kind, obs_R, obs_p,
            obs_param: link capsules, link hulls and obstacles
            (:class:`~multipreview.kernels.amsip.AmsipProblem`).
        n_links: L, the links with a distance.
        lower, upper, vmax: ``(n,)`` joint limits [rad] and speed limits [rad/s].
        d_s: the safety distance [m].
        K_p, K_v, K_s, phi_m, h, K_l, limit_margin: the gains
            (:class:`~multipreview.preview.base.Gains`; ``phi_m`` its barrier potential).
    """

    R_par: NDArray[np.float64]
    p_par: NDArray[np.float64]
    axis: NDArray[np.float64]
    prismatic: NDArray[np.bool_]
    tip_local: NDArray[np.float64]
    hand_rotation: NDArray[np.float64]
    rows: NDArray[np.int64]
    red: NDArray[np.int64]
    cap_joint: NDArray[np.int64]
    cap_a: NDArray[np.float64]
    cap_b: NDArray[np.float64]
    cap_r: NDArray[np.float64]
    cap_link: NDArray[np.int64]
    hull_joint: NDArray[np.int64] | None
    hull_link: NDArray[np.int64] | None
    hull_vstart: NDArray[np.int64] | None
    hull_v: NDArray[np.float64] | None
    hull_nbr_start: NDArray[np.int64] | None
    hull_nbr: NDArray[np.int64] | None
    hull_fstart: NDArray[np.int64] | None
    hull_n: NDArray[np.float64] | None
    hull_c: NDArray[np.float64] | None
    hull_centre: NDArray[np.float64] | None
    hull_radius: NDArray[np.float64] | None
    obs_kind: NDArray[np.int64]
    obs_R: NDArray[np.float64]
    obs_p: NDArray[np.float64]
    obs_param: NDArray[np.float64]
    n_links: int
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    vmax: NDArray[np.float64]
    d_s: float
    K_p: float
    K_v: float
    K_s: float
    phi_m: float
    h: float
    K_l: float
    limit_margin: float


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _column_dot(v, A, j, c):
    """``v . A[j:, c]``."""
    acc = 0.0
    for i in range(v.size):
        acc += v[i] * A[j + i, c]
    return acc


@njit(cache=True, nogil=True, error_model="numpy")
def _passive_lstsq(E, e, passive):
    """Least squares on the passive columns of E, zero elsewhere (Householder QR).

    The passive columns are independent (Lawson and Hanson's invariant); a column
    that is numerically dependent on the previous ones gets 0.
    """
    cols = np.flatnonzero(passive)
    mr, p = E.shape[0], cols.size
    A = np.ascontiguousarray(E[:, cols])
    y = e.copy()
    for j in range(min(p, mr)):
        v = A[j:, j].copy()
        norm = math.sqrt(_dot(v, v, 0, v.size))
        if norm == 0.0:
            continue
        v[0] += math.copysign(norm, v[0])
        vn = _dot(v, v, 0, v.size)
        for c in range(j, p):
            f = 2.0 * _column_dot(v, A, j, c) / vn
            for i in range(v.size):
                A[j + i, c] -= f * v[i]
        f = 2.0 * _dot(v, y[j:], 0, v.size) / vn
        for i in range(v.size):
            y[j + i] -= f * v[i]
    s = np.zeros(E.shape[1])
    big = max(1.0, np.max(np.abs(A))) if p > 0 else 1.0
    for j in range(min(p, mr) - 1, -1, -1):
        acc = y[j]
        for c in range(j + 1, min(p, mr)):
            acc -= A[j, c] * s[cols[c]]
        s[cols[j]] = acc / A[j, j] if abs(A[j, j]) > 1e-14 * big else 0.0
    return s


@njit(cache=True, nogil=True, error_model="numpy")
def _interpolate(x, s, passive, tol):
    """Lawson-Hanson's inner step: move x towards s until a passive entry hits 0."""
    alpha = 2.0
    for j in range(x.size):
        if passive[j] and s[j] <= tol:
            alpha = min(alpha, x[j] / (x[j] - s[j]))
    for j in range(x.size):
        x[j] += alpha * (s[j] - x[j])
        if passive[j] and x[j] <= tol:
            passive[j] = False
            x[j] = 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def nnls(E, e, maxiter):
    """``argmin |E u - e|`` over ``u >= 0`` (Lawson and Hanson's active set); ``(u, ok)``.

    ``ok`` is False when ``maxiter`` least-squares solves did not settle (scipy's
    ``nnls`` raises there).
    """
    nc = E.shape[1]
    u = np.zeros(nc)
    passive = np.zeros(nc, dtype=np.bool_)
    tol = 10.0 * 2.220446049250313e-16 * max(E.shape[0], nc) * max(1.0, np.max(np.abs(E)))
    w = matvec(E.T, e)
    it = 0
    while True:
        t, best = -1, tol
        for j in range(nc):
            if not passive[j] and w[j] > best:
                t, best = j, w[j]
        if t < 0:
            return u, True
        passive[t] = True
        while True:
            it += 1
            if it > maxiter:
                return u, False
            s = _passive_lstsq(E, e, passive)
            if np.all(s[passive] > tol):
                u[:] = s
                break
            _interpolate(u, s, passive, tol)
        w = matvec(E.T, e - matvec(E, u))


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _row_norm(A, i):
    """The Euclidean norm of row i of A (one loop for :func:`meets` and :func:`least_change`)."""
    acc = 0.0
    for e in range(A.shape[1]):
        acc += A[i, e] * A[i, e]
    return math.sqrt(acc)


@njit(cache=True, nogil=True, error_model="numpy")
def _row_norms(A):
    """``(r,)`` the norm of each row of A, by :func:`_row_norm`.

    numpy's row sums (``np.sum(A * A, axis=1)``) add in the same order.
    """
    norms = np.empty(A.shape[0])
    for i in range(A.shape[0]):
        norms[i] = _row_norm(A, i)
    return norms


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def meets(A, b, z):
    """Whether z meets every row of ``A x >= b`` by :func:`least_change`'s own test.

    Row by row as there (norm, normalised bound minus normalised row times z, to
    within 1e-12), without building anything: True exactly when ``least_change``
    would return z unchanged with status 0 at its first test; False also when a
    row's test is not finite (``least_change`` decides then).
    """
    for i in range(A.shape[0]):
        norm = _row_norm(A, i)
        if not norm > 1e-9:
            continue
        acc = 0.0
        for e in range(A.shape[1]):
            acc += A[i, e] / norm * z[e]
        h = b[i] / norm - acc
        if not (math.isfinite(h) and h <= 1e-12):
            return False
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def least_change(A, b, z):
    """As ``preview.base.least_change``: the nearest x to z with ``A x >= b``; ``(x, status)``.

    ``status``: 0 solved, 1 no x meets every row, :data:`LAW_OVERFLOW` the bounds
    overflow.
    """
    if meets(A, b, z):
        return z.copy(), 0
    norms = _row_norms(A)
    use = np.flatnonzero(norms > 1e-9)
    Au = A[use] / norms[use].reshape(-1, 1)
    bu = b[use] / norms[use]
    h = bu - matvec(Au, z)
    if not np.all(np.isfinite(h)):
        return z.copy(), LAW_OVERFLOW
    k, scale = z.size, np.max(np.abs(h))
    E = np.empty((k + 1, use.size))
    E[:k] = Au.T
    E[k] = h / scale
    e = np.zeros(k + 1)
    e[k] = 1.0
    u, ok = nnls(E, e, 3 * use.size)
    r = matvec(E, u) - e
    if not ok or abs(r[k]) < 1e-9:
        return z.copy(), 1
    x = z - scale * (r[:k] / r[k])
    if np.any(matvec(Au, x) < bu - 1e-7 * (1.0 + np.abs(bu))):
        return z.copy(), 1
    return x, 0


@njit(cache=True, nogil=True, error_model="numpy")
def soft_change(H, c, S, sb, w, z):
    """As ``preview.base.soft_change`` with the soft levels stacked: ``(x, status)``.

    Args:
        H: ``(h, k)`` hard rows ``H x >= c``.
        c: ``(h,)`` their bounds.
        S: ``(r, k)`` soft rows ``S x >= sb``.
        sb: ``(r,)`` their bounds.
        w: ``(r,)`` each soft row's weight.
        z: ``(k,)`` the point to correct.
    """
    x, status = least_change(np.vstack((H, S)), np.concatenate((c, sb)), z)
    if status != 1:
        return x, status
    k, r = z.size, sb.size
    x0, status = least_change(H, c, z)
    if status == LAW_OVERFLOW:
        return x0, status
    if status == 1:
        x0 = np.zeros(k)
    norms = np.maximum(_row_norms(S), 1e-300)
    Su, su = S / norms.reshape(-1, 1), sb / norms
    gap = np.maximum(su - matvec(Su, x0), 0.0) + GIVE
    M = np.zeros((H.shape[0] + r, k + r))
    M[: H.shape[0], :k] = H
    M[H.shape[0] :, :k] = Su
    for i in range(r):
        M[H.shape[0] + i, k + i] = gap[i] / w[i]
    u, status = least_change(M, np.concatenate((c, su)), np.concatenate((z, np.zeros(r))))
    if status == 1:
        return x0, 0
    return u[:k], status


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _dot(x, y, start, stop):
    """``x[start:stop] . y[start:stop]``."""
    acc = 0.0
    for i in range(start, stop):
        acc += x[i] * y[i]
    return acc


@njit(cache=True, nogil=True, error_model="numpy")
def _svd_pinv(J):
    """``J^+`` with the rank tolerance of ``kinematics.pinv`` (SVD)."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    cut = RANK_RTOL * max(1.0, s[0]) if s.size else 0.0
    out = np.zeros((J.shape[1], J.shape[0]))
    for i in range(s.size):
        if s[i] > cut:
            out += np.outer(Vt[i], U[:, i]) / s[i]
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def _pinv(J):
    """``J^+`` of a wide ``J (m, n)``: ``J^T (J J^T)^-1`` by Cholesky, or the SVD's.

    The normal equations lose ``cond(J)^2`` of precision: they are used only where
    the Cholesky pivots say ``cond(J J^T) < 1e6`` or so (relative error ~1e-10);
    elsewhere, near a singularity, the SVD with ``kinematics.pinv``'s rank tolerance.
    """
    m = J.shape[0]
    G = matmul(J, J.T)
    Lc = np.zeros((m, m))
    top = 0.0
    for a in range(m):
        top = max(top, G[a, a])
    for a in range(m):
        acc = G[a, a] - _dot(Lc[a], Lc[a], 0, a)
        if not acc > 1e-6 * top:
            return _svd_pinv(J)
        Lc[a, a] = math.sqrt(acc)
        for b in range(a + 1, m):
            Lc[b, a] = (G[b, a] - _dot(Lc[b], Lc[a], 0, a)) / Lc[a, a]
    X = np.ascontiguousarray(J.T.copy())  # solve X (L L^T) = J^T: rows of X
    for r in range(X.shape[0]):
        y = X[r]
        for a in range(m):
            y[a] = (y[a] - _dot(Lc[a], y, 0, a)) / Lc[a, a]
        for a in range(m - 1, -1, -1):
            acc = y[a]
            for b in range(a + 1, m):
                acc -= Lc[b, a] * y[b]
            y[a] = acc / Lc[a, a]
    return X


@njit(cache=True, nogil=True, error_model="numpy")
def hand_part(q, linear, p_d, R_d, prob, sc):
    """``(J_n^+ dr_nd, P)``: the hand part [rad/s] and the null-space projector.

    ``linear (3,)`` is the path's linear feed-forward [m/s] (``dr_d``), ``p_d, R_d``
    the hand target, ``sc`` a chart scratch: its frames are left at q.
    """
    n, m = q.size, prob.rows.size
    r = np.empty(m)
    task_residual(q, prob, p_d, R_d, sc, r)
    Jn = np.empty((m, n))
    for j in range(n):
        jacobian_column(sc.fr.tips, sc.fr.pw, sc.fr.aw, prob.prismatic, n - 1, j, sc.col)
        for a in range(m):
            Jn[a, j] = sc.col[prob.rows[a]]
    Jp = _pinv(Jn)
    for a in range(m):  # dr_nd = dr_d + K_p (r_d - r), dr_d's angular rows 0
        r[a] = (linear[prob.rows[a]] if prob.rows[a] < 3 else 0.0) - prob.K_p * r[a]
    return matvec(Jp, r), np.eye(n) - matmul(Jp, Jn)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _potential(d, d_s):
    """``phi(d)`` (as ``potential.link_potential``: NaN and deep penetrations clamped)."""
    di = -1.0 if math.isnan(d) else max(d, -1.0)
    gap = (d_s - min(di, d_s)) / d_s
    return -1000.0 * gap * gap + 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def frames_at(q, prob):
    """The kinematics (:class:`~multipreview.kernels.kinematics.Frames`) at q [rad]."""
    fr = frames_scratch(q.size)
    chain_frames(q, prob, fr)
    return fr


@njit(cache=True, nogil=True, error_model="numpy")
def distances(fr, prob):
    """``(L,)`` link distances [m] of the configuration whose frames are ``fr``."""
    d = np.empty(prob.n_links)
    link_distances(prob, fr.Rw, fr.pw, distance_scratch(), d)
    return d


@njit(cache=True, nogil=True, error_model="numpy")
def link_potentials(d, d_s):
    """``(L,)`` link potentials ``phi_i`` of the link distances ``d (L,)`` [m]."""
    phi = np.empty(d.size)
    for i in range(d.size):
        phi[i] = _potential(d[i], d_s)
    return phi


@njit(cache=True, nogil=True, error_model="numpy")
def potentials(fr, prob):
    """``(L,)`` link potentials ``phi_i`` of the configuration whose frames are ``fr``."""
    return link_potentials(distances(fr, prob), prob.d_s)


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _point_reach(fr, f, j, na, e0, e1, e2):
    """``|a_j x r| / na``: how far the point ``e`` of frame f is from joint j's axis [m].

    ``na`` is ``|a_j|`` (:func:`_axis_length`), taken once for all the points.
    """
    a0, a1, a2 = fr.aw[j, 0], fr.aw[j, 1], fr.aw[j, 2]
    R, p, o = fr.Rw[f], fr.pw[f], fr.pw[j]
    r0 = p[0] - o[0] + R[0, 0] * e0 + R[0, 1] * e1 + R[0, 2] * e2
    r1 = p[1] - o[1] + R[1, 0] * e0 + R[1, 1] * e1 + R[1, 2] * e2
    r2 = p[2] - o[2] + R[2, 0] * e0 + R[2, 1] * e1 + R[2, 2] * e2
    c0, c1, c2 = r1 * a2 - r2 * a1, r2 * a0 - r0 * a2, r0 * a1 - r1 * a0
    return math.sqrt(c0 * c0 + c1 * c1 + c2 * c2) / na


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _axis_length(fr, j):
    """``|a_j|``: a prismatic joint j moves every point beyond it this far per metre."""
    a0, a1, a2 = fr.aw[j, 0], fr.aw[j, 1], fr.aw[j, 2]
    return math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _reach(fr, cc, j, prob):
    """The most a point of capsule ``cc`` moves per unit of joint j [m/rad, m/m] (0: j beyond it).

    A step of revolute joint j turns everything from frame j on about its axis: a
    point at rho from the axis moves ``2 rho sin(delta / 2) <= rho delta``, and on the
    segment rho is largest at an end (a distance to a line is convex along it).
    """
    f = prob.cap_joint[cc] - 1
    if j > f:
        return 0.0
    na = _axis_length(fr, j)
    if prob.prismatic[j]:
        return na
    best = 0.0
    for end in (prob.cap_a, prob.cap_b):
        best = max(best, _point_reach(fr, f, j, na, end[cc, 0], end[cc, 1], end[cc, 2]))
    return best


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _hull_reach(fr, hh, j, prob):
    """:func:`_reach` of link hull ``hh``: rho is largest at a vertex (convex, as above).

    A hull's signed distance is 1-Lipschitz in its vertices' positions, as a
    capsule's is in its segment's.
    """
    f = prob.hull_joint[hh] - 1
    if j > f:
        return 0.0
    na = _axis_length(fr, j)
    if prob.prismatic[j]:
        return na
    best, V = 0.0, prob.hull_v
    for k in range(prob.hull_vstart[hh], prob.hull_vstart[hh + 1]):
        best = max(best, _point_reach(fr, f, j, na, V[k, 0], V[k, 1], V[k, 2]))
    return best


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _hulls_reach(hull_joint, fr, i, j, prob):
    """The largest :func:`_hull_reach` over link i's hulls; -1 when it has none.

    ``hull_joint`` is ``prob.hull_joint`` (None: no hulls, the body is pruned).
    """
    best = -1.0
    if hull_joint is None:
        return best
    for hh in range(hull_joint.size):
        if prob.hull_link[hh] == i:
            best = max(best, _hull_reach(fr, hh, j, prob))
    return best


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _hulls_last(hull_joint, links, last, prob):
    """``last`` raised to the joint of every hull of the ``links`` (None: no hulls)."""
    if hull_joint is None:
        return last
    for hh in range(hull_joint.size):
        if links[prob.hull_link[hh]]:
            last = max(last, hull_joint[hh])
    return last


@njit(cache=True, nogil=True, error_model="numpy")
def gradient_bound(fr, i, d_i, vm, prob):
    """An upper bound of ``|G_i| . vm`` for link i at distance ``d_i`` [m], without G_i.

    A link's signed distance is a minimum of capsule and hull distances, each
    1-Lipschitz in the shape's points while apart, so a step h of joint j changes it
    by at most ``Delta_j = rho_j h`` (:func:`_reach`, :func:`_hull_reach`: the largest
    over the link's shapes); on ``[d_i - Delta_j, d_i + Delta_j]`` the potential's
    slope is at most ``2000 (d_s - max(d_i - Delta_j, -1)) / d_s^2``
    (:func:`_potential`), so the central difference of joint j is at most ``rho_j``
    times that. NaN: no bound; also for a link with a hull when the step may touch
    (``d_i - Delta_j <= 0``): a touching hull's value is a separating-axis bound
    (:mod:`~multipreview.kernels.hull`), which jumps at contact.
    """
    total = 0.0
    for j in range(vm.size):
        rho = 0.0
        for cc in range(prob.cap_joint.size):
            if prob.cap_link[cc] == i:
                rho = max(rho, _reach(fr, cc, j, prob))
        hull = _hulls_reach(prob.hull_joint, fr, i, j, prob)
        rho = max(rho, hull)
        low = max(d_i - rho * prob.h, -1.0)
        if hull >= 0.0 and low <= 0.0:
            return np.nan  # a hull's value at contact is not Lipschitz (hull_distance)
        total += vm[j] * rho * 2000.0 * max(prob.d_s - low, 0.0) / (prob.d_s * prob.d_s)
    return total


@njit(cache=True, nogil=True, error_model="numpy")
def potential_gradient(q, fr0, links, prob):
    """``(L, n)``: ``dphi_i/dq`` of the ``links`` (central differences, step h; 0 elsewhere).

    As ``Controller.potential_gradient`` on those rows: a joint beyond every shape
    of a link leaves its distance unchanged, so its column is 0 without a look.
    ``fr0`` holds the frames at q (:func:`frames_at`): a step of joint j recomputes
    the frames from j to the last capsule's only (:func:`chain_joint_frames`; the
    frames before j are q's, the same bits as the whole chain's at the step).
    """
    n, L = q.size, prob.n_links
    last = 0
    for cc in range(prob.cap_joint.size):
        if links[prob.cap_link[cc]]:
            last = max(last, prob.cap_joint[cc])
    last = _hulls_last(prob.hull_joint, links, last, prob)
    last = min(n, last)
    G = np.zeros((L, n))
    if last == 0:
        return G
    fr, ds = frames_scratch(n), distance_scratch()
    fr.Rw[:last] = fr0.Rw[:last]
    fr.pw[:last] = fr0.pw[:last]
    d, x = np.empty(L), q.copy()
    for j in range(last):
        for sign in (1.0, -1.0):
            x[j] = q[j] + sign * prob.h
            chain_joint_frames(x, j, last, prob, fr)
            some_link_distances(prob, fr.Rw, fr.pw, ds, links, d)
            for i in range(L):
                if links[i]:
                    G[i, j] += sign * _potential(d[i], prob.d_s)
        x[j] = q[j]
        fr.Rw[j] = fr0.Rw[j]  # the next joint's steps start from q's frame j
        fr.pw[j] = fr0.pw[j]
    return G / (2.0 * prob.h)


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def bound_implies(rate, bound):
    """Whether ``rate < -|G_i| . vm`` follows from ``bound >= |G_i| . vm`` [1/s].

    With a margin for the central differences' rounding, relative 1e-6 and absolute
    1e-6: a capsule on its joint's axis has a bound of 0 where its differences are
    rounding, up to 1.3e-9 (pa10-s0-023, link 0; a review's sweep of 137 scenes).
    """
    return rate < -(1.0 + 1e-6) * bound - 1e-6


@njit(cache=True, nogil=True, error_model="numpy")
def potential_rows(q, fr, P, dq_task, vm, prob):
    """The potential barrier's rows ``(A, rate, hand)``, one per link with ``phi_i < 0``.

    ``fr`` holds the frames at q (:func:`frames_at`; the hand part's, in the law).

    A row that every joint speed within ``vm`` [rad/s] meets is left out: under the
    speed rows it cannot bind (``|G_i . dq| <= |G_i| . vm``), so the programme's
    solution is the same. Where :func:`gradient_bound` already shows it, the row's
    gradient is not computed (the other rows' are the same bits: a link's central
    differences do not depend on which other links are asked for).
    """
    k = prob.red.size
    if prob.K_s == 0.0:
        return np.zeros((0, k)), np.zeros(0), np.zeros(0)
    d = distances(fr, prob)
    phi = link_potentials(d, prob.d_s)
    rates = -prob.K_s * (phi - prob.phi_m)
    rows = phi < 0.0
    for i in range(d.size):  # rows the bound already shows the speed limits imply
        if rows[i]:
            rows[i] = not bound_implies(rates[i], gradient_bound(fr, i, d[i], vm, prob))
    inside = np.flatnonzero(rows)
    if inside.size == 0:
        return np.zeros((0, k)), np.zeros(0), np.zeros(0)
    G = np.ascontiguousarray(potential_gradient(q, fr, rows, prob)[inside])
    rate = rates[inside]
    keep = np.flatnonzero(rate >= -matvec(np.abs(G), vm))  # else the speed limits imply the row
    G = np.ascontiguousarray(G[keep])
    A = np.ascontiguousarray(matmul(G, P)[:, prob.red])
    return A, rate[keep], matvec(G, dq_task)


@njit(cache=True, nogil=True, error_model="numpy")
def limit_rows(q, P, dq_task, vm, prob):
    """The joint-limit barrier's rows ``(A, rate, hand)`` (none with K_l = 0).

    One per joint near enough to a limit to bind: joint j's row
    ``s_j dq_j >= rate_j`` with ``rate_j < -vm_j`` is implied by its speed rows
    ``|dq_j| <= vm_j`` and left out (the same solution).
    """
    k = prob.red.size
    if prob.K_l == 0.0:
        return np.zeros((0, k)), np.zeros(0), np.zeros(0)
    sign = np.where(q - prob.lower <= prob.upper - q, 1.0, -1.0)
    rate = -prob.K_l * (np.minimum(q - prob.lower, prob.upper - q) - prob.limit_margin)
    keep = np.flatnonzero(rate >= -vm)  # else joint j's speed rows imply its row
    A = np.ascontiguousarray((sign.reshape(-1, 1) * P[:, prob.red])[keep])
    return A, rate[keep], (sign * dq_task)[keep]


@njit(cache=True, nogil=True, error_model="numpy")
def _null_speed_scale(dq_task, dq_null, vmax):
    """As ``preview.base.null_speed_scale``."""
    s = 1.0
    for j in range(dq_task.size):
        if abs(dq_task[j] + dq_null[j]) > vmax[j] and dq_null[j] != 0.0:
            bound = math.copysign(vmax[j], dq_null[j])
            s = min(s, (bound - dq_task[j]) / dq_null[j])
    return max(0.0, s)


@njit(cache=True, nogil=True, error_model="numpy")
def _finite(A, b):
    return np.all(np.isfinite(A)) and np.all(np.isfinite(b))


@njit(cache=True, nogil=True, error_model="numpy")
def barrier_change(q, fr, v, P, dq_task, prob):
    """``v_z`` changed least under the speed limits and the barriers (``Controller.barriers``).

    Returns ``(v_z, status)`` with the :data:`LAW_SPEED`, :data:`LAW_POTENTIAL` and
    :data:`LAW_LIMIT` bits of the sources whose rows are not finite.
    """
    red = prob.red
    vm = np.maximum(prob.vmax, np.abs(dq_task))
    Pz = np.ascontiguousarray(P[:, red])
    H, c = np.vstack((Pz, -Pz)), np.concatenate((-vm - dq_task, dq_task - vm))
    pA, prate, phand = potential_rows(q, fr, P, dq_task, vm, prob)
    lA, lrate, lhand = limit_rows(q, P, dq_task, vm, prob)
    status = 0
    if not _finite(H, c):
        status |= LAW_SPEED
    if not _finite(pA, prate - phand):
        status |= LAW_POTENTIAL
    if not _finite(lA, lrate - lhand):
        status |= LAW_LIMIT
    if status:
        return v[red].copy(), status
    z = np.ascontiguousarray(v[red])
    hold_p, hold_l = np.minimum(prate, 0.0) - phand, np.minimum(lrate, 0.0) - lhand
    full_p, full_l = prate - phand, lrate - lhand
    if (
        meets(H, c, z) and meets(pA, full_p, z) and meets(lA, full_l, z)
        and meets(pA, hold_p, z) and meets(lA, hold_l, z)
    ):  # fmt: skip
        return z, 0  # soft_change's first test, block by block: nothing stacked
    S = np.vstack((pA, lA, pA, lA))
    sb = np.concatenate((hold_p, hold_l, full_p, full_l))
    w = np.concatenate(
        (
            np.full(prate.size, LINK_WEIGHT),
            np.full(lrate.size, JOINT_WEIGHT),
            np.full(prate.size + lrate.size, PUSH_WEIGHT),
        )
    )
    return soft_change(H, c, S, sb, w, z)


@njit(cache=True, nogil=True, error_model="numpy")
def control_law(q, q_ref, linear, p_d, R_d, prob, dq_task, dq_null):
    """One period of the law into ``dq_task, dq_null`` [rad/s]; returns the status bits.

    Args:
        q: ``(n,)`` the configuration [rad].
        q_ref: ``(n,)`` the null-space term's reference [rad].
        linear: ``(3,)`` the path's linear feed-forward ``dr_d`` [m/s].
        p_d: ``(3,)`` the hand target's position [m].
        R_d: ``(3, 3)`` its orientation.
        prob: the :class:`LawProblem`.
        dq_task: ``(n,)`` out: the hand part [rad/s].
        dq_null: ``(n,)`` out: the null-space part [rad/s].
    """
    n = q.size
    sc = chart_scratch(n, prob.rows.size)
    dt, P = hand_part(q, linear, p_d, R_d, prob, sc)
    dq_task[:] = dt
    if not np.all(np.isfinite(dt)):
        return LAW_TASK
    E = np.zeros(n)
    E[prob.red] = 1.0
    v = prob.K_v * E * (q_ref - q)
    v = v * _null_speed_scale(dt, matvec(P, v), prob.vmax)
    vz, status = barrier_change(q, sc.fr, v, P, dt, prob)
    v[prob.red] = vz
    dq_null[:] = matvec(P, v)
    return status


@structref.register
class LawHandleType(types.StructRef):
    """numba's type of a :class:`LawHandle` (its fields' types, as given)."""

    def preprocess_fields(self, fields):
        """The fields' types without literals (one type for every handle of a robot)."""
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class LawHandle(structref.StructRefProxy):
    """A :class:`LawProblem` and a path's table behind one pointer (:func:`law_handle`).

    The path's is a :class:`~multipreview.kernels.path.PathTable`.

    A call of :func:`control_step` unboxes this one argument, where the two tuples
    are 40 fields unboxed at each call (``bench_controller.py``'s law call: 31.5 us
    before, the feed-forward outside it; 21.6 us with it inside). A structref, unlike
    a jitclass, lets the kernels that take it be cached.
    """


structref.define_proxy(LawHandle, LawHandleType, ["problem", "path"])


@njit(cache=True)
def law_handle(problem, path):
    """The :class:`LawHandle` of ``problem`` and ``path``.

    Built in a cached kernel: the proxy's own constructor compiles at each start.
    """
    return LawHandle(problem, path)


@njit(cache=True, error_model="numpy")  # holds the GIL: see below
def control_step(q, q_ref, t, dt, handle, dq_task, dq_null):
    """:func:`control_law` with the path's feed-forward taken here; returns the status bits.

    Unlike the other kernels it keeps the GIL for its call (about 12 us): in a thread
    beside the previewer's, releasing it meant waiting to get it back from the
    previewer's Python, and that wait was most of the control step's p95
    (``bench_threaded.py``; the numbers are in the README's "The previewer in a
    thread").

    The hand target is the path's at ``t`` [s] and ``dr_d`` its secant over the period
    ``dt > 0`` [s], ``(r_d(t + dt) - r_d(t)) / dt``, as ``Controller.feed_forward``
    computes them (:func:`~multipreview.kernels.path.path_point` is the path's
    ``position`` to the bit); the orientation is the table's (a constant one).

    Args:
        q: ``(n,)`` the configuration [rad].
        q_ref: ``(n,)`` the null-space term's reference [rad].
        t: the time now [s].
        dt: the control period [s].
        handle: the :class:`LawHandle` of the law's problem and the hand path's table.
        dq_task: ``(n,)`` out: the hand part [rad/s].
        dq_null: ``(n,)`` out: the null-space part [rad/s].
    """
    path = handle.path
    p_d, ahead = np.empty(3), np.empty(3)
    path_point(path, t, p_d)
    path_point(path, t + dt, ahead)
    linear = (ahead - p_d) / dt
    return control_law(q, q_ref, linear, p_d, path.rotation, handle.problem, dq_task, dq_null)
