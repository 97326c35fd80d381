"""The points of a transition check: chart solve, retry from the nearer end, link distance.

The same maths as ``TransitionCheck._solve`` on a chart field whose evaluator is the
fast one with every link-obstacle pair in closed form
(:mod:`multipreview.preview.transition`): each point is solved from its warm start
(the straight-line interpolation), and a point whose chart fails from there is
solved again from the nearer end of the move; where it converged, its distance is
the smallest signed link-obstacle distance, -inf outside the joint limits or where
it did not converge.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from multipreview.kernels import CONVERGED, NO_NRT
from multipreview.kernels.chart import chart_newton
from multipreview.kernels.distance import link_distances
from multipreview.kernels.field import row_scratch
from multipreview.kernels.kinematics import chain_frames


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def min_distance(q, ap, sc, dist, lower, upper):
    """Smallest link distance of q [m] (``Evaluation.distances.min``); -inf outside the limits.

    ``ap`` the evaluator's :class:`~multipreview.kernels.amsip.AmsipProblem`, ``sc``
    its scratch, ``dist (L,)`` scratch, ``lower, upper (n,)`` the joint limits [rad].
    """
    for j in range(q.shape[0]):
        if not (lower[j] <= q[j] and upper[j] >= q[j]):
            return -np.inf
    chain_frames(q, ap, sc.fr)
    link_distances(ap, sc.fr.Rw, sc.fr.pw, sc.ds, dist)
    d = np.inf
    for i in range(dist.shape[0]):
        d = min(d, dist[i])
    return d


@njit(cache=True, nogil=True, error_model="numpy")
def move_points(Q, Z, f, q_a, q_b, cp, P, R, ap, lower, upper, d_out):
    """Solve the points of a move in place on their warm starts ``Q (N, n)``.

    ``Z (N, k)`` the redundant values [rad], ``f (N,)`` the fractions of the move
    from ``q_a`` to ``q_b`` (the retry's start: ``q_a`` where f <= 0.5),
    ``P (N, 3)``, ``R (N, 3, 3)`` the hand targets, ``cp`` the chart's problem (its
    Newton cap), ``ap`` the evaluator's, ``lower, upper`` the joint limits.
    Writes ``d_out (N,)`` [m] and returns the number of retries.
    """
    sc = row_scratch(Q.shape[1], cp.rows.shape[0], ap.rows.shape[0])
    retries = 0
    for k in range(Q.shape[0]):
        st, _, _ = chart_newton(Q[k], Z[k], cp, P[k], R[k], cp.max_iter, sc.chart)
        if st != CONVERGED:
            Q[k, :] = q_a if f[k] <= 0.5 else q_b
            st, _, _ = chart_newton(Q[k], Z[k], cp, P[k], R[k], cp.max_iter, sc.chart)
            retries += 1
        ok = st == CONVERGED
        d_out[k] = min_distance(Q[k], ap, sc.amsip, sc.dists, lower, upper) if ok else -np.inf
    return retries
