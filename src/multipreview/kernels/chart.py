"""The redundancy chart compiled: Newton with backtracking, one row per solve, batched.

Formulation Sec. 4 and 7, the algorithm of :class:`multipreview.chart.RedundancyChart`
(``chart._newton``): the redundant joints are set, the ``m`` free joints are solved
for the task rows of the hand error ``[p - p_d; log3(R R_d^T)]`` [m, rad], steps
capped at 0.5 rad, backtracking by halves, the free joints clipped to their limits.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from multipreview.kernels import CONVERGED, JOINT_LIMIT, NO_CONVERGENCE, NO_NRT
from multipreview.kernels.kinematics import (
    Frames,
    chain_frames,
    frames_scratch,
    jacobian_column,
    jlog3,
    log3,
)
from multipreview.kernels.linalg import solve_square


class ChartProblem(NamedTuple):
    """Everything a chart solve needs but the rows' data (flat: it enters parallel loops).

    Attributes:
        R_par, p_par, axis, prismatic, tip_local, hand_rotation: the chain
            (:class:`~multipreview.kernels.model.ModelArrays`).
        red: ``(k,)`` indices of the redundant joints.
        free: ``(m,)`` indices of the solved joints.
        lower, upper: ``(n,)`` joint limits [rad].
        rows: ``(m,)`` task rows of the 6-vector hand error.
        tol: residual norm accepted as solved [m, rad].
        max_iter: Newton iterations per solve.
    """

    R_par: NDArray[np.float64]
    p_par: NDArray[np.float64]
    axis: NDArray[np.float64]
    prismatic: NDArray[np.bool_]
    tip_local: NDArray[np.float64]
    hand_rotation: NDArray[np.float64]
    red: NDArray[np.int64]
    free: NDArray[np.int64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    rows: NDArray[np.int64]
    tol: float
    max_iter: int


class ChartScratch(NamedTuple):
    """Work arrays of one chart solve (n joints, m task rows), built once per chunk.

    Attributes:
        fr: the kinematics (:class:`~multipreview.kernels.kinematics.Frames`).
        E: ``(3, 3)`` rotation error ``R R_d^T``.
        JLE: ``(3, 3)`` ``Jlog3(E) E^T``.
        JL: ``(3, 3)`` ``Jlog3(E)``.
        w: ``(3,)`` ``log3(E)`` [rad].
        full: ``(6,)`` a 6-vector before row selection.
        r, r_trial: ``(m,)`` residuals at q and at the trial point.
        step: ``(m,)`` Newton step [rad].
        Jr: ``(m, m)`` residual Jacobian on the free joints.
        col: ``(6,)`` one Jacobian column.
        trial: ``(n,)`` the trial configuration [rad].
    """

    fr: Frames
    E: NDArray[np.float64]
    JLE: NDArray[np.float64]
    JL: NDArray[np.float64]
    w: NDArray[np.float64]
    full: NDArray[np.float64]
    r: NDArray[np.float64]
    r_trial: NDArray[np.float64]
    step: NDArray[np.float64]
    Jr: NDArray[np.float64]
    col: NDArray[np.float64]
    trial: NDArray[np.float64]


@njit(cache=True, nogil=True, error_model="numpy")
def chart_scratch(n, m):
    """A :class:`ChartScratch` for n joints and m task rows (uninitialised)."""
    return ChartScratch(
        frames_scratch(n),
        np.empty((3, 3)),
        np.empty((3, 3)),
        np.empty((3, 3)),
        np.empty(3),
        np.empty(6),
        np.empty(m),
        np.empty(m),
        np.empty(m),
        np.empty((m, m)),
        np.empty(6),
        np.empty(n),
    )


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def task_residual(q, prob, p_d, R_d, sc, r):
    """Hand error in the task rows into ``r`` (as ``chart.task_residual``).

    Returns ``(|r|, theta)`` with theta the angle of ``E = R_hand R_d^T`` [rad];
    leaves the kinematics of q in ``sc.fr`` and E, log3(E) in ``sc.E, sc.w``.
    """
    fr, E, w, full = sc.fr, sc.E, sc.w, sc.full
    Rw, R0, hand_rot = fr.Rw, fr.R0, prob.hand_rotation
    n = q.shape[0]
    chain_frames(q, prob, fr)
    for a in range(3):  # R0 = R_hand = Rw[n-1] hand_rot
        for b in range(3):
            R0[a, b] = (
                Rw[n - 1, a, 0] * hand_rot[0, b]
                + Rw[n - 1, a, 1] * hand_rot[1, b]
                + Rw[n - 1, a, 2] * hand_rot[2, b]
            )
    for a in range(3):
        for b in range(3):
            E[a, b] = R0[a, 0] * R_d[b, 0] + R0[a, 1] * R_d[b, 1] + R0[a, 2] * R_d[b, 2]
    theta = log3(E, w)
    for a in range(3):
        full[a] = fr.tips[n - 1, a] - p_d[a]
        full[3 + a] = w[a]
    rows = prob.rows
    norm = 0.0
    for k in range(rows.shape[0]):
        r[k] = full[rows[k]]
        norm += r[k] * r[k]
    return math.sqrt(norm), theta


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def residual_jacobian(prob, theta, sc):
    """``sc.Jr``: Jacobian of the task residual on the free joints at the kinematics in sc.

    Position rows are the hand Jacobian's, rotation rows ``Jlog3(E) E^T J_w``.
    """
    fr, E, JLE, full, col = sc.fr, sc.E, sc.JLE, sc.full, sc.col
    free, rows = prob.free, prob.rows
    m = rows.shape[0]
    n = fr.tips.shape[0]
    jlog3(theta, sc.w, sc.JL)
    JL = sc.JL
    for a in range(3):
        for b in range(3):
            JLE[a, b] = JL[a, 0] * E[b, 0] + JL[a, 1] * E[b, 1] + JL[a, 2] * E[b, 2]
    for c in range(m):
        jacobian_column(fr.tips, fr.pw, fr.aw, prob.prismatic, n - 1, free[c], col)
        for a in range(3):
            full[a] = col[a]
            full[3 + a] = JLE[a, 0] * col[3] + JLE[a, 1] * col[4] + JLE[a, 2] * col[5]
        for k in range(m):
            sc.Jr[k, c] = full[rows[k]]


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def newton_step(sc):
    """``sc.step = -Jr^-1 r`` capped at 0.5 rad (norm); False if Jr is singular."""
    m = sc.r.shape[0]
    step = sc.step
    for k in range(m):
        sc.r_trial[k] = -sc.r[k]
    if not solve_square(sc.Jr, sc.r_trial, step):
        return False
    big = 0.0
    for k in range(m):
        big += step[k] * step[k]
    big = math.sqrt(big)
    if big > 0.5:  # limit one step to 0.5 rad: stays in the basin near far starts
        for k in range(m):
            step[k] *= 0.5 / big
    return True


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def line_search(q, norm, prob, p_d, R_d, sc):
    """Backtracking along ``sc.step`` (alpha = 1, 1/2, ... > 1e-4), clipped to the limits.

    The first trial that lowers the residual norm is taken into q (and ``sc.r``, and the
    kinematics in sc are then its). Returns ``(accepted, norm, theta)``.
    """
    free, lower, upper = prob.free, prob.lower, prob.upper
    n, m = q.shape[0], free.shape[0]
    trial = sc.trial
    alpha = 1.0
    while alpha > 1e-4:
        for j in range(n):
            trial[j] = q[j]
        for k in range(m):
            j = free[k]
            trial[j] = min(max(q[j] + alpha * sc.step[k], lower[j]), upper[j])
        n_trial, th_trial = task_residual(trial, prob, p_d, R_d, sc, sc.r_trial)
        if n_trial < norm:
            for j in range(n):
                q[j] = trial[j]
            for k in range(m):
                sc.r[k] = sc.r_trial[k]
            return True, n_trial, th_trial
        alpha *= 0.5
    return False, norm, 0.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _start(q, z, prob):
    """Set the redundant joints to z and clip the free ones; False if z is outside the limits."""
    red, free, lower, upper = prob.red, prob.free, prob.lower, prob.upper
    for k in range(red.shape[0]):
        q[red[k]] = z[k]
        if z[k] < lower[red[k]] or z[k] > upper[red[k]]:
            return False
    for k in range(free.shape[0]):
        j = free[k]
        q[j] = min(max(q[j], lower[j]), upper[j])
    return True


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _failure_status(q, prob):
    """JOINT_LIMIT when a free joint sits on a limit (Newton stalled there), else NO_CONVERGENCE."""
    free, lower, upper = prob.free, prob.lower, prob.upper
    for k in range(free.shape[0]):
        j = free[k]
        if q[j] <= lower[j] or q[j] >= upper[j]:
            return JOINT_LIMIT
    return NO_CONVERGENCE


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def chart_newton(q, z, prob, p_d, R_d, max_iter, sc):
    """One chart solve in place on the warm start q (as ``chart._newton``).

    Returns ``(status, residual norm [m, rad], iterations)``: iterations is the number
    of Newton steps taken (0 when z is outside the limits).
    """
    if not _start(q, z, prob):
        return JOINT_LIMIT, np.inf, 0
    norm, theta = task_residual(q, prob, p_d, R_d, sc, sc.r)
    used = max_iter
    for it in range(max_iter):
        if norm <= prob.tol:
            return CONVERGED, norm, it
        residual_jacobian(prob, theta, sc)
        if not newton_step(sc):
            used = it
            break
        accepted, norm, th = line_search(q, norm, prob, p_d, R_d, sc)
        if not accepted:
            used = it
            break
        theta = th
    if norm <= prob.tol:
        return CONVERGED, norm, used
    return _failure_status(q, prob), norm, used


@njit(cache=True, nogil=True, error_model="numpy")
def chart_range(start, stop, Q, Z, prob, P, R, max_iter, status, residual, iterations):
    """Chart solves of rows ``start:stop`` (in place on Q, the warm starts)."""
    sc = chart_scratch(Q.shape[1], prob.rows.shape[0])
    for k in range(start, stop):
        st, nr, it = chart_newton(Q[k], Z[k], prob, P[k], R[k], max_iter, sc)
        status[k] = st
        residual[k] = nr
        iterations[k] = it


@njit(cache=True, nogil=True, error_model="numpy")
def chart_batch_serial(Q, Z, prob, P, R, status, residual, iterations):
    """Chart solves for every row on this thread (in place on Q, the warm starts).

    ``Z (N, k)`` redundant values [rad]; ``P (N, 3)`` [m] and ``R (N, 3, 3)`` each
    row's hand target; outputs ``status (N,)`` int8, ``residual (N,)``,
    ``iterations (N,)``.
    """
    chart_range(0, Q.shape[0], Q, Z, prob, P, R, prob.max_iter, status, residual, iterations)


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def chart_batch_parallel(Q, Z, prob, P, R, status, residual, iterations, n_chunks):
    """:func:`chart_batch_serial` in ``n_chunks`` chunks of rows over numba's threads."""
    N = Q.shape[0]
    for c in prange(n_chunks):
        start, stop = c * N // n_chunks, (c + 1) * N // n_chunks
        chart_range(start, stop, Q, Z, prob, P, R, prob.max_iter, status, residual, iterations)
