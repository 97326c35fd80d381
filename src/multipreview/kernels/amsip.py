"""The fused AMSIP evaluator pass: one configuration in, link ranks, volumes, distances out.

Per configuration (formulation Sec. 2-3): forward kinematics, the task-selected
Jacobian of every link tip (Eq. 5), the hand's null-space basis N (Householder QR
of ``J_n^T``, Eq. 17), the singular values of each avoidance matrix ``M_i = J_i N``
(Eq. 24) and their volume (Eq. 26), and the closed-form signed distances of the
link capsules to the analytic obstacles. Rows the kernel cannot settle to the
reference backend's precision (a nearly singular hand Jacobian, a singular value
near the rank tolerance) are flagged for the reference backend.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from multipreview.kernels import NO_NRT
from multipreview.kernels.distance import DistanceScratch, distance_scratch, link_distances
from multipreview.kernels.kinematics import Frames, chain_frames, frames_scratch, jacobian_column
from multipreview.kernels.linalg import (
    householder_null_space,
    jacobi_singular_values,
    two_column_singular_values,
)

RANK_RTOL = 1e-9  # as multipreview.kinematics.RANK_RTOL


class AmsipProblem(NamedTuple):
    """The evaluator's fixed inputs (flat: it enters parallel loops).

    Attributes:
        R_par, p_par, axis, prismatic, tip_local: the chain
            (:class:`~multipreview.kernels.model.ModelArrays`).
        rows: ``(m,)`` task rows of the 6-row Jacobians.
        generic: ``(n - 1,)`` generic rank of each avoidance matrix (the volume's order).
        cap_joint: ``(C,)`` joint id each link capsule moves with.
        cap_a, cap_b: ``(C, 3)`` capsule segment ends in the joint frame [m].
        cap_r: ``(C,)`` capsule radii [m].
        cap_link: ``(C,)`` 0-based link of each capsule.
        hull_joint, hull_link: ``(H,)`` joint id and 0-based link of each link hull
            (every ``hull_*`` None for a robot without hulls: the kernels then
            compile without the hull code).
        hull_vstart, hull_fstart: ``(H + 1,)`` where each hull's vertices and faces start.
        hull_v: ``(V, 3)`` the hulls' vertices in their joint frames [m].
        hull_nbr_start, hull_nbr: each vertex's neighbours along its hull's edges (CSR,
            indices into hull_v).
        hull_n, hull_c: ``(F, 3)``, ``(F,)`` face normals (outward, unit) and offsets
            [m]: a hull is ``n . x <= c`` over its faces (joint frame).
        hull_centre: ``(H, 3)`` a point inside each hull (its vertices' mean) [m].
        hull_radius: ``(H,)`` the farthest vertex from it [m].
        obs_kind: ``(O,)`` ``OBS_*`` kinds of :mod:`~multipreview.kernels.distance`.
        obs_R, obs_p: ``(O, 3, 3)``, ``(O, 3)`` obstacle placements [m].
        obs_param: ``(O, 3)`` half sizes, or radius and half length [m].
        closed_form: singular values of two-column avoidance matrices in closed form
            (:func:`~multipreview.kernels.linalg.two_column_singular_values`) instead
            of Jacobi sweeps.
    """

    R_par: NDArray[np.float64]
    p_par: NDArray[np.float64]
    axis: NDArray[np.float64]
    prismatic: NDArray[np.bool_]
    tip_local: NDArray[np.float64]
    rows: NDArray[np.int64]
    generic: NDArray[np.int64]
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
    closed_form: bool


class AmsipScratch(NamedTuple):
    """Work arrays of one evaluation (n joints, m task rows, kd = n - m), built once per chunk.

    Attributes:
        fr: the kinematics.
        J: ``(n, m, n)`` task-selected link-tip Jacobians.
        A: ``(n, m)`` ``J_n^T``, factorised in place.
        Qm: ``(n, n)`` the orthogonal factor; its last kd columns are N.
        v: ``(n,)`` a Householder vector.
        B: ``(m, kd)`` the avoidance matrix ``M_i = J_i N``.
        sig: ``(kd,)`` its singular values.
        col: ``(6,)`` one Jacobian column.
        ds: the distance scratch.
    """

    fr: Frames
    J: NDArray[np.float64]
    A: NDArray[np.float64]
    Qm: NDArray[np.float64]
    v: NDArray[np.float64]
    B: NDArray[np.float64]
    sig: NDArray[np.float64]
    col: NDArray[np.float64]
    ds: DistanceScratch


@njit(cache=True, nogil=True, error_model="numpy")
def amsip_scratch(n, m):
    """An :class:`AmsipScratch` for n joints and m task rows (uninitialised)."""
    kd = max(n - m, 1)
    return AmsipScratch(
        frames_scratch(n),
        np.empty((n, m, n)),
        np.empty((n, m)),
        np.empty((n, n)),
        np.empty(n),
        np.empty((m, kd)),
        np.empty(kd),
        np.empty(6),
        distance_scratch(),
    )


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def task_jacobians(tips, pw, aw, prismatic, rows, J, col):
    """``J[i, :, j]``: task rows of tip i's Jacobian column j, zero for j > i (Eq. 5)."""
    n, m = J.shape[0], J.shape[1]
    for i in range(n):
        for j in range(n):
            if j > i:
                for r in range(m):
                    J[i, r, j] = 0.0
                continue
            jacobian_column(tips, pw, aw, prismatic, i, j, col)
            for r in range(m):
                J[i, r, j] = col[rows[r]]


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def hand_null_space(J, A, Qm, v):
    """N = ``Qm[:, m:]`` for the hand's ``J_n = J[n-1]`` (Eq. 17); True if J_n is near-singular."""
    n, m = J.shape[0], J.shape[1]
    for a in range(n):
        for b in range(m):
            A[a, b] = J[n - 1, b, a]
    dmin, dmax = householder_null_space(A, Qm, v)
    return dmin <= 1e-6 * max(1.0, dmax)


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _avoidance_matrix(i, J, Qm, B):
    """``B = J_i N`` (Eq. 24), the columns j <= i of J_i only."""
    m = J.shape[1]
    kd = J.shape[0] - m
    for r in range(m):
        for c in range(kd):
            s = 0.0
            for j in range(i + 1):
                s += J[i, r, j] * Qm[j, m + c]
            B[r, c] = s


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _rank_and_sort(sig, kd):
    """Rank of sorted-descending ``sig[:kd]`` at tolerance ``RANK_RTOL max(1, sigma_max)``.

    Returns ``(rank, flag)``; flag when a value is within ``1e-12 max(1, sigma_max)``
    of the tolerance (Jacobi and LAPACK's SVD are both accurate to ~1e-15 sigma_max:
    a rank decision can differ from the reference's only this close to it).
    """
    smax = 0.0
    for c in range(kd):
        smax = max(smax, sig[c])
    tol = RANK_RTOL * max(1.0, smax)
    rank = 0
    flag = False
    for c in range(kd):
        if sig[c] > tol:
            rank += 1
        if abs(sig[c] - tol) < 1e-12 * max(1.0, smax):
            flag = True
    for c in range(1, kd):  # sort the singular values, largest first
        x = sig[c]
        e = c
        while e > 0 and sig[e - 1] < x:
            sig[e] = sig[e - 1]
            e -= 1
        sig[e] = x
    return rank, flag


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def link_volume(i, J, Qm, B, sig, g, closed_form):
    """Rank and volume of link i's avoidance ellipsoid (Eq. 24-26); returns (rank, vol, flag).

    The volume is the product of the top ``g`` (the generic rank) singular values, 0
    when g is 0 (manipulability.py's definition).
    """
    kd = B.shape[1]
    _avoidance_matrix(i, J, Qm, B)
    if closed_form and kd == 2:
        two_column_singular_values(B, sig)
    else:
        jacobi_singular_values(B, sig)
    rank, flag = _rank_and_sort(sig, kd)
    vol = 1.0
    for c in range(g):
        vol *= sig[c]
    return rank, (vol if g > 0 else 0.0), flag


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def evaluate_row(q, prob, sc, ranks_out, vol_out, dist_out):
    """Evaluate one configuration q [rad]; return True if it needs the reference backend."""
    chain_frames(q, prob, sc.fr)
    return evaluate_frames(sc.fr, prob, sc, ranks_out, vol_out, dist_out)


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def evaluate_frames(fr, prob, sc, ranks_out, vol_out, dist_out):
    """:func:`evaluate_row` of the configuration whose kinematics ``fr`` holds.

    ``fr`` a :class:`~multipreview.kernels.kinematics.Frames` of q (``sc.fr``, or the
    chart's own after its last solve: the same numbers, computed once). The
    NamedTuples are unpacked here once per row: the helpers take arrays.
    """
    n = fr.tips.shape[0]
    J, Qm, B, sig = sc.J, sc.Qm, sc.B, sc.sig
    generic, closed_form = prob.generic, prob.closed_form
    task_jacobians(fr.tips, fr.pw, fr.aw, prob.prismatic, prob.rows, J, sc.col)
    flag = hand_null_space(J, sc.A, Qm, sc.v)
    for i in range(n - 1):
        rank, vol, f = link_volume(i, J, Qm, B, sig, generic[i], closed_form)
        ranks_out[i] = rank
        vol_out[i] = vol
        flag = flag or f
    link_distances(prob, fr.Rw, fr.pw, sc.ds, dist_out)
    return flag


@njit(cache=True, nogil=True, error_model="numpy")
def evaluate_range(start, stop, Q, prob, ranks, vols, dists, flags):
    """:func:`evaluate_row` for rows ``start:stop`` of Q."""
    sc = amsip_scratch(Q.shape[1], prob.rows.shape[0])
    for k in range(start, stop):
        flags[k] = evaluate_row(Q[k], prob, sc, ranks[k], vols[k], dists[k])


@njit(cache=True, nogil=True, error_model="numpy")
def evaluate_serial(Q, prob, ranks, vols, dists, flags):
    """Evaluate every row of ``Q (N, n)`` on the calling thread into ``(N, n - 1)`` outputs."""
    evaluate_range(0, Q.shape[0], Q, prob, ranks, vols, dists, flags)


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def evaluate_parallel(Q, prob, ranks, vols, dists, flags, n_chunks):
    """:func:`evaluate_serial` in ``n_chunks`` chunks of rows over numba's threads."""
    N = Q.shape[0]
    for c in prange(n_chunks):
        start, stop = c * N // n_chunks, (c + 1) * N // n_chunks
        evaluate_range(start, stop, Q, prob, ranks, vols, dists, flags)
