"""Compiled kinematics of a serial chain: frames, link tips, Jacobian columns, log3.

The chain is a :class:`~multipreview.kernels.model.ModelArrays` (or any flat
problem NamedTuple with the same fields ``R_par, p_par, axis, prismatic,
tip_local``). Tests hold every kernel to Pinocchio.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from multipreview.kernels import NO_NRT


class Frames(NamedTuple):
    """Kinematic scratch of one configuration (n joints), written by :func:`chain_frames`.

    Attributes:
        Rw: ``(n, 3, 3)`` world rotation of each joint frame.
        pw: ``(n, 3)`` world origin of each joint frame [m].
        aw: ``(n, 3)`` world joint axes.
        tips: ``(n, 3)`` world link tips [m] (the hand last).
        R0: ``(3, 3)`` scratch (the parent rotation times the placement).
        rot: ``(3, 3)`` scratch (the joint rotation).
    """

    Rw: NDArray[np.float64]
    pw: NDArray[np.float64]
    aw: NDArray[np.float64]
    tips: NDArray[np.float64]
    R0: NDArray[np.float64]
    rot: NDArray[np.float64]


@njit(cache=True, nogil=True, error_model="numpy")
def frames_scratch(n):
    """A :class:`Frames` for an n-joint chain (uninitialised)."""
    return Frames(
        np.empty((n, 3, 3)),
        np.empty((n, 3)),
        np.empty((n, 3)),
        np.empty((n, 3)),
        np.empty((3, 3)),
        np.empty((3, 3)),
    )


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def axis_rotation(u0, u1, u2, angle, rot):
    """Rodrigues' formula: ``rot = Rot(u, angle)`` for a unit axis u, angle [rad]."""
    ct = math.cos(angle)
    st = math.sin(angle)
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


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _joint_placement(j, R_par, p_par, Rw, pw, R0):
    """``R0 = R_{j-1} R_par_j`` and ``p_j = p_{j-1} + R_{j-1} p_par_j`` (joint j at zero)."""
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


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def joint_frames(q, start, stop, R_par, p_par, axis, prismatic, Rw, pw, aw, R0, rot):
    """Joint frames ``Rw, pw`` and world axes ``aw`` of joints ``start .. stop - 1`` at ``q`` [rad].

    ``R_j = R_{j-1} R_par_j Rot(axis_j, q_j)``, ``p_j = p_{j-1} + R_{j-1} p_par_j``
    (+ the axis times q_j [m] for a prismatic joint): frame ``start - 1`` is read as
    it stands, so a change of ``q[start:]`` needs only this range again (the same
    operations as the whole chain's, hence the same bits). ``R0`` and ``rot`` are
    (3, 3) scratch.
    """
    for j in range(start, stop):
        _joint_placement(j, R_par, p_par, Rw, pw, R0)
        u0, u1, u2 = axis[j, 0], axis[j, 1], axis[j, 2]
        for r in range(3):
            aw[j, r] = R0[r, 0] * u0 + R0[r, 1] * u1 + R0[r, 2] * u2
        if prismatic[j]:
            for r in range(3):
                pw[j, r] += aw[j, r] * q[j]
                for c in range(3):
                    Rw[j, r, c] = R0[r, c]
        else:
            axis_rotation(u0, u1, u2, q[j], rot)
            for r in range(3):
                for c in range(3):
                    Rw[j, r, c] = R0[r, 0] * rot[0, c] + R0[r, 1] * rot[1, c] + R0[r, 2] * rot[2, c]


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def forward_kinematics(q, R_par, p_par, axis, prismatic, tip_local, Rw, pw, aw, tips, R0, rot):
    """Joint frames ``Rw, pw``, world joint axes ``aw`` and link tips ``tips`` at ``q`` [rad].

    :func:`joint_frames` of the whole chain, then each tip ``p_i + R_i tip_local_i``.
    ``R0`` and ``rot`` are (3, 3) scratch.
    """
    n = q.shape[0]
    joint_frames(q, 0, n, R_par, p_par, axis, prismatic, Rw, pw, aw, R0, rot)
    for i in range(n):
        for r in range(3):
            tips[i, r] = (
                pw[i, r]
                + Rw[i, r, 0] * tip_local[i, 0]
                + Rw[i, r, 1] * tip_local[i, 1]
                + Rw[i, r, 2] * tip_local[i, 2]
            )


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def chain_frames(q, chain, fr):
    """:func:`forward_kinematics` of ``chain`` (fields as ModelArrays) into ``fr`` (Frames)."""
    forward_kinematics(
        q,
        chain.R_par,
        chain.p_par,
        chain.axis,
        chain.prismatic,
        chain.tip_local,
        fr.Rw,
        fr.pw,
        fr.aw,
        fr.tips,
        fr.R0,
        fr.rot,
    )


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def chain_joint_frames(q, start, stop, chain, fr):
    """:func:`joint_frames` ``start .. stop - 1`` of ``chain`` into ``fr`` (its tips untouched)."""
    joint_frames(
        q, start, stop, chain.R_par, chain.p_par, chain.axis, chain.prismatic,
        fr.Rw, fr.pw, fr.aw, fr.R0, fr.rot,
    )  # fmt: skip


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def jacobian_column(tips, pw, aw, prismatic, i, j, col):
    """Column j of the world-aligned 6-row Jacobian of tip i into ``col`` (j <= i; Eq. 5).

    Rows: linear velocity [m/rad] then angular velocity; ``a_j x (tip_i - p_j)`` and
    ``a_j`` for a revolute joint, ``a_j`` and 0 for a prismatic one.
    """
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


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _log3_near_pi(E, c, theta, v0, v1, v2, w):
    """log3 for theta near pi: the axis from the symmetric part, signs from the skew part."""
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


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def log3(E, w):
    """Rotation vector ``w`` [rad] of the rotation E (as ``pinocchio.log3``); returns theta."""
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
    else:
        _log3_near_pi(E, c, theta, v0, v1, v2, w)
    return theta


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def jlog3(theta, w, out):
    """``pinocchio.Jlog3``: derivative of log3 for a right perturbation, at ``w = log3(E)``.

    ``I + 1/2 [w]x + alpha [w]x^2`` with ``[w]x^2 = w w^T - |w|^2 I`` and
    ``alpha = 1/theta^2 - (1 + cos theta) / (2 theta sin theta)``.
    """
    if theta < 1e-4:
        alpha = 1.0 / 12.0 + theta * theta / 720.0
    else:
        alpha = 1.0 / (theta * theta) - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))
    w0, w1, w2 = w[0], w[1], w[2]
    ww = w0 * w0 + w1 * w1 + w2 * w2
    out[0, 0] = 1.0 + alpha * (w0 * w0 - ww)
    out[1, 1] = 1.0 + alpha * (w1 * w1 - ww)
    out[2, 2] = 1.0 + alpha * (w2 * w2 - ww)
    out[0, 1] = -0.5 * w2 + alpha * w0 * w1
    out[1, 0] = 0.5 * w2 + alpha * w0 * w1
    out[0, 2] = 0.5 * w1 + alpha * w0 * w2
    out[2, 0] = -0.5 * w1 + alpha * w0 * w2
    out[1, 2] = -0.5 * w0 + alpha * w1 * w2
    out[2, 1] = 0.5 * w0 + alpha * w1 * w2
