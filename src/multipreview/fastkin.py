"""Compiled kinematics shared by the fast evaluator and the fast redundancy chart.

Everything is read from the Pinocchio model by :func:`model_arrays` (joint
placements, joint axes from each joint's motion subspace, tip-frame placements),
so the kernels know nothing about a particular robot. Tests check every kernel
against Pinocchio.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from multipreview.errors import MultipreviewError
from multipreview.robot import Robot

#: Chart status codes of the compiled solver (see :class:`multipreview.chart.IKResult`).
CONVERGED, JOINT_LIMIT, NO_CONVERGENCE = 0, 1, 2
STATUS_NAMES = ("converged", "joint_limit", "no_convergence")


class ModelArrays(NamedTuple):
    """A serial chain as arrays, read from a Pinocchio model.

    Attributes:
        R_par: ``(n, 3, 3)`` rotation of each joint's placement in its parent.
        p_par: ``(n, 3)`` translation of each joint's placement [m].
        axis: ``(n, 3)`` joint axis in the joint frame.
        prismatic: ``(n,)`` True for a prismatic joint.
        tip_local: ``(n, 3)`` each link tip in its joint's frame [m] (the hand last).
        hand_rotation: ``(3, 3)`` hand frame orientation in the last joint's frame.
    """

    R_par: NDArray[np.float64]
    p_par: NDArray[np.float64]
    axis: NDArray[np.float64]
    prismatic: NDArray[np.bool_]
    tip_local: NDArray[np.float64]
    hand_rotation: NDArray[np.float64]


def model_arrays(robot: Robot) -> ModelArrays:
    """Read the chain of ``robot`` into arrays for the kernels.

    Raises:
        MultipreviewError: a tip frame does not move with its link's joint.
    """
    model = robot.model
    n = robot.nq
    R_par = np.empty((n, 3, 3))
    p_par = np.empty((n, 3))
    axis = np.empty((n, 3))
    prismatic = np.zeros(n, dtype=np.bool_)
    q0 = np.zeros(model.nq)
    for j in range(1, n + 1):
        R_par[j - 1] = model.jointPlacements[j].rotation
        p_par[j - 1] = model.jointPlacements[j].translation
        jm = model.joints[j]
        jd = jm.createData()
        jm.calc(jd, q0)
        S = np.asarray(jd.S).reshape(6)
        prismatic[j - 1] = bool(np.linalg.norm(S[3:]) == 0.0)
        axis[j - 1] = S[:3] if prismatic[j - 1] else S[3:]
    tip_local = np.empty((n, 3))
    for i, fid in enumerate(robot.tip_frame_ids):
        frame = model.frames[fid]
        if int(frame.parentJoint) != i + 1:
            raise MultipreviewError(
                f"tip frame {frame.name!r} of link {i + 1} moves with joint "
                f"{model.names[frame.parentJoint]!r}, not {model.names[i + 1]!r}"
            )
        tip_local[i] = frame.placement.translation
    hand = model.frames[robot.tip_frame_ids[-1]].placement.rotation.copy()
    return ModelArrays(R_par, p_par, axis, prismatic, tip_local, hand)


@njit(cache=True, error_model="numpy")
def forward_kinematics(q, R_par, p_par, axis, prismatic, tip_local, Rw, pw, aw, tips, R0, rot):
    """Joint frames ``Rw, pw``, world joint axes ``aw`` and link tips ``tips`` at ``q``.

    ``R_j = R_{j-1} R_par_j Rot(axis_j, q_j)``, ``p_j = p_{j-1} + R_{j-1} p_par_j``
    (+ the axis times q_j for a prismatic joint). ``R0`` and ``rot`` are (3, 3) scratch.
    """
    n = q.shape[0]
    for j in range(n):
        for r in range(3):
            for c in range(3):
                if j == 0:
                    R0[r, c] = R_par[j, r, c]
                else:
                    s = 0.0
                    for e in range(3):
                        s += Rw[j - 1, r, e] * R_par[j, e, c]
                    R0[r, c] = s
            if j == 0:
                pw[j, r] = p_par[j, r]
            else:
                s = pw[j - 1, r]
                for e in range(3):
                    s += Rw[j - 1, r, e] * p_par[j, e]
                pw[j, r] = s
        u0, u1, u2 = axis[j, 0], axis[j, 1], axis[j, 2]
        for r in range(3):
            aw[j, r] = R0[r, 0] * u0 + R0[r, 1] * u1 + R0[r, 2] * u2
        if prismatic[j]:
            for r in range(3):
                pw[j, r] += aw[j, r] * q[j]
                for c in range(3):
                    Rw[j, r, c] = R0[r, c]
        else:
            ct = math.cos(q[j])
            st = math.sin(q[j])
            vt = 1.0 - ct
            rot[0, 0] = ct + u0 * u0 * vt
            rot[0, 1] = u0 * u1 * vt - u2 * st
            rot[0, 2] = u0 * u2 * vt + u1 * st
            rot[1, 0] = u1 * u0 * vt + u2 * st
            rot[1, 1] = ct + u1 * u1 * vt
            rot[1, 2] = u1 * u2 * vt - u0 * st
            rot[2, 0] = u2 * u0 * vt - u1 * st
            rot[2, 1] = u2 * u1 * vt + u0 * st
            rot[2, 2] = ct + u2 * u2 * vt
            for r in range(3):
                for c in range(3):
                    Rw[j, r, c] = R0[r, 0] * rot[0, c] + R0[r, 1] * rot[1, c] + R0[r, 2] * rot[2, c]
    for i in range(n):
        for r in range(3):
            tips[i, r] = (
                pw[i, r]
                + Rw[i, r, 0] * tip_local[i, 0]
                + Rw[i, r, 1] * tip_local[i, 1]
                + Rw[i, r, 2] * tip_local[i, 2]
            )


@njit(cache=True, error_model="numpy")
def jacobian_column(tips, pw, aw, prismatic, i, j, col):
    """Column j of the world-aligned 6-row Jacobian of tip i into ``col`` (j <= i)."""
    if prismatic[j]:
        col[0], col[1], col[2] = aw[j, 0], aw[j, 1], aw[j, 2]
        col[3] = col[4] = col[5] = 0.0
    else:
        d0 = tips[i, 0] - pw[j, 0]
        d1 = tips[i, 1] - pw[j, 1]
        d2 = tips[i, 2] - pw[j, 2]
        col[0] = aw[j, 1] * d2 - aw[j, 2] * d1
        col[1] = aw[j, 2] * d0 - aw[j, 0] * d2
        col[2] = aw[j, 0] * d1 - aw[j, 1] * d0
        col[3], col[4], col[5] = aw[j, 0], aw[j, 1], aw[j, 2]


@njit(cache=True, error_model="numpy")
def log3(E, w):
    """Rotation vector ``w`` of the rotation matrix E (as ``pinocchio.log3``); returns theta."""
    tr = E[0, 0] + E[1, 1] + E[2, 2]
    c = min(1.0, max(-1.0, 0.5 * (tr - 1.0)))
    theta = math.acos(c)
    v0 = E[2, 1] - E[1, 2]
    v1 = E[0, 2] - E[2, 0]
    v2 = E[1, 0] - E[0, 1]
    if theta < 1e-6:
        f = 0.5 * (1.0 + theta * theta / 6.0)
        w[0], w[1], w[2] = f * v0, f * v1, f * v2
    elif theta < math.pi - 1e-4:
        f = theta / (2.0 * math.sin(theta))
        w[0], w[1], w[2] = f * v0, f * v1, f * v2
    else:  # near pi: the axis from the symmetric part, signs from the skew part
        for k in range(3):
            w[k] = theta * math.sqrt(max(0.0, (E[k, k] - c) / (1.0 - c)))
        k = 0
        if w[1] > w[k]:
            k = 1
        if w[2] > w[k]:
            k = 2
        vk = v0 if k == 0 else (v1 if k == 1 else v2)
        if vk < 0.0:
            w[k] = -w[k]
        for o in range(3):
            if o != k:
                sym = E[k, o] + E[o, k]
                if sym * w[k] < 0.0:
                    w[o] = -w[o]
    return theta


@njit(cache=True, error_model="numpy")
def jlog3(theta, w, out):
    """``pinocchio.Jlog3``: derivative of log3 for a right perturbation, at ``w = log3(E)``."""
    if theta < 1e-4:
        alpha = 1.0 / 12.0 + theta * theta / 720.0
    else:
        alpha = 1.0 / (theta * theta) - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))
    w0, w1, w2 = w[0], w[1], w[2]
    ww = w0 * w0 + w1 * w1 + w2 * w2
    # I + 1/2 [w]x + alpha [w]x^2, with [w]x^2 = w w^T - |w|^2 I
    out[0, 0] = 1.0 + alpha * (w0 * w0 - ww)
    out[1, 1] = 1.0 + alpha * (w1 * w1 - ww)
    out[2, 2] = 1.0 + alpha * (w2 * w2 - ww)
    out[0, 1] = -0.5 * w2 + alpha * w0 * w1
    out[1, 0] = 0.5 * w2 + alpha * w0 * w1
    out[0, 2] = 0.5 * w1 + alpha * w0 * w2
    out[2, 0] = -0.5 * w1 + alpha * w0 * w2
    out[1, 2] = -0.5 * w0 + alpha * w1 * w2
    out[2, 1] = 0.5 * w0 + alpha * w1 * w2


@njit(cache=True, error_model="numpy")
def _task_residual(q, arrs, p_d, R_d, rows, S, r):
    """Hand error in the task rows into ``r`` (as ``chart.task_residual``); returns its norm."""
    R_par, p_par, axis, prismatic, tip_local, hand_rot = arrs
    Rw, pw, aw, tips, R0, rot, E, w, full = S[0], S[1], S[2], S[3], S[4], S[5], S[6], S[7], S[8]
    n = q.shape[0]
    forward_kinematics(q, R_par, p_par, axis, prismatic, tip_local, Rw, pw, aw, tips, R0, rot)
    # E = R_hand R_d^T with R_hand = Rw[n-1] hand_rot
    for a in range(3):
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
        full[a] = tips[n - 1, a] - p_d[a]
        full[3 + a] = w[a]
    norm = 0.0
    for k in range(rows.shape[0]):
        r[k] = full[rows[k]]
        norm += r[k] * r[k]
    return math.sqrt(norm), theta


@njit(cache=True, error_model="numpy")
def _solve_square(A, b, x):
    """Solve A x = b (A is destroyed) by Gaussian elimination with partial pivoting."""
    m = b.shape[0]
    for k in range(m):
        x[k] = b[k]
    scale = 0.0
    for i in range(m):
        for j in range(m):
            scale = max(scale, abs(A[i, j]))
    for k in range(m):
        p = k
        for i in range(k + 1, m):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        if abs(A[p, k]) <= 1e-14 * max(1.0, scale):
            return False
        if p != k:
            for j in range(m):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            x[k], x[p] = x[p], x[k]
        for i in range(k + 1, m):
            f = A[i, k] / A[k, k]
            for j in range(k, m):
                A[i, j] -= f * A[k, j]
            x[i] -= f * x[k]
    for k in range(m - 1, -1, -1):
        s = x[k]
        for j in range(k + 1, m):
            s -= A[k, j] * x[j]
        x[k] = s / A[k, k]
    return True


@njit(cache=True, error_model="numpy")
def chart_newton(q, z, red, free, lower, upper, arrs, p_d, R_d, rows, tol, max_iter, S):
    """Newton with backtracking on the joints ``free`` (as ``chart._newton``), in place on q.

    Returns (status, residual norm, iterations).
    """
    pw, aw, tips = S[1], S[2], S[3]
    E, w, full = S[6], S[7], S[8]
    r, r_trial, step, Jr, col, JL, trial = S[9], S[10], S[11], S[12], S[13], S[14], S[15]
    m = rows.shape[0]
    n = q.shape[0]
    for k in range(red.shape[0]):
        q[red[k]] = z[k]
        if z[k] < lower[red[k]] or z[k] > upper[red[k]]:
            return JOINT_LIMIT, np.inf, 0
    for k in range(m):
        j = free[k]
        q[j] = min(max(q[j], lower[j]), upper[j])
    norm, theta = _task_residual(q, arrs, p_d, R_d, rows, S, r)
    for it in range(max_iter):
        if norm <= tol:
            return CONVERGED, norm, it
        # residual Jacobian on the free joints: position rows, and Jlog3(E) E^T J_w
        jlog3(theta, w, JL)
        for a in range(3):  # JL <- JL E^T, reusing E's storage through R0
            for b in range(3):
                S[4][a, b] = JL[a, 0] * E[b, 0] + JL[a, 1] * E[b, 1] + JL[a, 2] * E[b, 2]
        for c in range(m):
            jacobian_column(tips, pw, aw, arrs[3], n - 1, free[c], col)
            for a in range(3):
                full[a] = col[a]
                full[3 + a] = S[4][a, 0] * col[3] + S[4][a, 1] * col[4] + S[4][a, 2] * col[5]
            for k in range(m):
                Jr[k, c] = full[rows[k]]
        for k in range(m):
            r_trial[k] = -r[k]
        if not _solve_square(Jr, r_trial, step):
            break
        big = 0.0
        for k in range(m):
            big += step[k] * step[k]
        big = math.sqrt(big)
        if big > 0.5:
            for k in range(m):
                step[k] *= 0.5 / big
        alpha = 1.0
        accepted = False
        while alpha > 1e-4:
            for j in range(n):
                trial[j] = q[j]
            for k in range(m):
                j = free[k]
                trial[j] = min(max(q[j] + alpha * step[k], lower[j]), upper[j])
            n_trial, th_trial = _task_residual(trial, arrs, p_d, R_d, rows, S, r_trial)
            if n_trial < norm:
                for j in range(n):
                    q[j] = trial[j]
                for k in range(m):
                    r[k] = r_trial[k]
                norm, theta = n_trial, th_trial
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            break
        # the kinematics in S are the accepted trial's: the Jacobian below is at the new q
    if norm <= tol:
        return CONVERGED, norm, max_iter
    for k in range(m):
        j = free[k]
        if q[j] <= lower[j] or q[j] >= upper[j]:
            return JOINT_LIMIT, norm, max_iter
    return NO_CONVERGENCE, norm, max_iter


@njit(cache=True, error_model="numpy")
def _scratch(n, m):
    return (
        np.empty((n, 3, 3)),
        np.empty((n, 3)),
        np.empty((n, 3)),
        np.empty((n, 3)),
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
        np.empty((3, 3)),
        np.empty(n),
    )


@njit(cache=True, error_model="numpy")
def _chart_range(start, stop, Q, Z, problem, p_d, R_d, status, residual):
    red, free, lower, upper, arrs, rows, tol, max_iter = problem
    S = _scratch(Q.shape[1], rows.shape[0])
    for k in range(start, stop):
        st, nr, _ = chart_newton(
            Q[k], Z[k], red, free, lower, upper, arrs, p_d[k], R_d[k], rows, tol, max_iter, S
        )
        status[k] = st
        residual[k] = nr


@njit(cache=True, error_model="numpy")
def chart_batch_serial(Q, Z, problem, p_d, R_d, status, residual):
    """Chart solves for every row (in place on Q, the warm starts), on this thread.

    ``problem`` is ``(red, free, lower, upper, arrays, rows, tol, max_iter)``;
    ``p_d (N, 3)`` and ``R_d (N, 3, 3)`` are each row's hand target.
    """
    _chart_range(0, Q.shape[0], Q, Z, problem, p_d, R_d, status, residual)


@njit(cache=True, error_model="numpy", parallel=True)
def chart_batch_parallel(Q, Z, problem, p_d, R_d, status, residual, n_chunks):
    """Chart solves for every row, in ``n_chunks`` chunks over numba's threads."""
    N = Q.shape[0]
    for c in prange(n_chunks):
        start, stop = c * N // n_chunks, (c + 1) * N // n_chunks
        _chart_range(start, stop, Q, Z, problem, p_d, R_d, status, residual)
