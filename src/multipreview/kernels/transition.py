"""A transition check, compiled: its points, and the whole certified check of a move.

The same maths as :class:`multipreview.preview.transition.TransitionCheck` (its
module docstring) on a chart field whose evaluator is the fast one with every
link-obstacle pair in closed form.

- :func:`move_points`: each point is solved from its warm start (the straight-line
  interpolation), and a point whose chart fails from there is solved again from the
  nearer end of the move; where it converged, its distance is the smallest signed
  link-obstacle distance, -inf outside the joint limits or where it did not
  converge (``TransitionCheck._solve``).
- :func:`move_times`: when the arm is at a fraction of the move (``TransitionCheck.times``).
- :func:`check_move`: ``TransitionCheck.check`` in one call, on a path given as a
  :class:`~multipreview.kernels.path.PathTable`: the first points at most
  ``max_step`` apart, then every uncertified segment halved, the points and their
  order as the Python loop's.
- :func:`move_begin` and :func:`move_step`: the same check in resumable calls of a
  budget of rows each (a :class:`MoveRun` carries it between them; ``PENDING``
  until the verdict), the points and their order as one call's; :func:`check_move`
  is the two with no budget.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from multipreview.kernels import CONVERGED, NO_BUDGET, NO_NRT
from multipreview.kernels.amsip import AmsipProblem
from multipreview.kernels.chart import ChartProblem, chart_newton
from multipreview.kernels.distance import link_distances
from multipreview.kernels.field import RowScratch, row_scratch
from multipreview.kernels.kinematics import chain_frames
from multipreview.kernels.path import PathTable, path_point


class MoveProblem(NamedTuple):
    """Everything :func:`check_move` needs but the move.

    Attributes:
        chart: the chart's problem (its Newton cap is used for every point).
        amsip: the evaluator's problem (the link distances).
        path: the hand path.
        lower, upper: ``(n,)`` joint limits [rad].
        vmax: ``(n,)`` joint speed limits [rad/s].
        radii: ``(n,)`` the Lipschitz radii r_j [m] (``lipschitz_radii``).
        K_v: the null-space gain [1/s].
        max_step: largest joint change between the first points [rad].
        min_step: joint change below which an uncertified segment is unsafe [rad].
        min_fraction: smallest fraction of the move between two points.
    """

    chart: ChartProblem
    amsip: AmsipProblem
    path: PathTable
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    vmax: NDArray[np.float64]
    radii: NDArray[np.float64]
    K_v: float
    max_step: float
    min_step: float
    min_fraction: float


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def min_distance(q, ap, sc, dist, lower, upper):
    """Smallest link distance of q [m] (``Evaluation.distances.min``); -inf outside the limits.

    ``ap`` the evaluator's :class:`~multipreview.kernels.amsip.AmsipProblem`, ``sc``
    its scratch, ``dist (L,)`` scratch, ``lower, upper (n,)`` the joint limits [rad].
    """
    chain_frames(q, ap, sc.fr)
    return frames_min_distance(q, sc.fr, ap, sc, dist, lower, upper)


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def frames_min_distance(q, fr, ap, sc, dist, lower, upper):
    """:func:`min_distance` of q whose kinematics ``fr`` holds (the chart's, after its solve)."""
    for j in range(q.shape[0]):
        if not (lower[j] <= q[j] and upper[j] >= q[j]):
            return -np.inf
    link_distances(ap, fr.Rw, fr.pw, sc.ds, dist)
    d = np.inf
    for i in range(dist.shape[0]):
        d = min(d, dist[i])
    return d


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _solve_point(q, z, f, q_a, q_b, cp, p_d, R_d, ap, lower, upper, sc):
    """One point in place on its warm start ``q``: ``(min link distance [m], retried)``.

    ``z`` its redundant values, ``f`` its fraction of the move (the retry starts from
    ``q_a`` where f <= 0.5, else ``q_b``), ``p_d, R_d`` the hand target, ``sc`` a
    :class:`~multipreview.kernels.field.RowScratch`.
    """
    st, _, _ = chart_newton(q, z, cp, p_d, R_d, cp.max_iter, sc.chart)
    retried = st != CONVERGED
    if retried:
        end = q_a if f <= 0.5 else q_b
        for j in range(q.shape[0]):
            q[j] = end[j]
        st, _, _ = chart_newton(q, z, cp, p_d, R_d, cp.max_iter, sc.chart)
    if st != CONVERGED:
        return -np.inf, retried
    return frames_min_distance(q, sc.chart.fr, ap, sc.amsip, sc.dists, lower, upper), retried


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
        d_out[k], retried = _solve_point(
            Q[k], Z[k], f[k], q_a, q_b, cp, P[k], R[k], ap, lower, upper, sc
        )
        retries += retried
    return retries


class MoveScratch(NamedTuple):
    """Work arrays of one :func:`move_step` call: a row's scratch, a point's z and hand position."""

    row: RowScratch
    z: NDArray[np.float64]
    p: NDArray[np.float64]


#: :func:`_certify`'s verdicts on the points so far.
UNSAFE, SAFE, SPLIT = 0, 1, 2


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def move_time(f, T_v, K_v, t_a, t_b):
    """When the arm is at fraction ``f`` of the move [s].

    ``t_a + min(t_b - t_a, max(-ln(1 - f) / K_v, f T_v))``: exponential convergence
    at the gain ``K_v`` [1/s], or the slowest joint's time ``T_v`` [s] at its limit.
    """
    expo = -np.log1p(-min(f, 1.0)) / max(K_v, 1e-9)
    return t_a + min(t_b - t_a, max(expo, f * T_v))


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def move_times(f, T_v, K_v, t_a, t_b, out):
    """Write :func:`move_time` of each fraction ``f (N,)`` into ``out (N,)`` [s]."""
    for k in range(f.shape[0]):
        out[k] = move_time(f[k], T_v, K_v, t_a, t_b)


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _round(f, q_a, q_b, t_a, t_b, T_v, mp, Q, d, ws):
    """Solve the points ``f (N,)`` of the move into ``Q (N, n)``, ``d (N,)``; the retries.

    ``ws`` a :class:`MoveScratch` (built once per :func:`move_step` call).
    """
    retries = 0
    red = mp.chart.red
    for k in range(f.shape[0]):
        q = Q[k]
        for j in range(q.shape[0]):
            q[j] = q_a[j] + f[k] * (q_b[j] - q_a[j])
        for i in range(red.shape[0]):
            ws.z[i] = q[red[i]]
        path_point(mp.path, move_time(f[k], T_v, mp.K_v, t_a, t_b), ws.p)
        d[k], retried = _solve_point(
            q, ws.z, f[k], q_a, q_b, mp.chart, ws.p, mp.path.rotation, mp.amsip,
            mp.lower, mp.upper, ws.row,
        )  # fmt: skip
        retries += retried
    return retries


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _certify(f, Q, d, mp, bad):
    """The verdict on the points so far; marks in ``bad`` the segments to halve.

    Unsafe: a point failed or touches (d <= 0), or a segment left uncertified is
    finer than ``min_step`` in every joint or than ``min_fraction`` (a jump between
    branches). Safe: every segment has ``d_a + d_b > sum_j r_j |q_b,j - q_a,j|``.
    """
    for k in range(d.shape[0]):
        if not np.isfinite(d[k]) or d[k] <= 0:
            return UNSAFE
    split = False
    for i in range(d.shape[0] - 1):
        bound, widest = 0.0, 0.0
        for j in range(Q.shape[1]):
            step = abs(Q[i + 1, j] - Q[i, j])
            bound += step * mp.radii[j]
            widest = max(widest, step)
        bad[i] = d[i] + d[i + 1] <= bound
        if bad[i]:
            if f[i + 1] - f[i] < mp.min_fraction or widest < mp.min_step:
                return UNSAFE
            split = True
    return SPLIT if split else SAFE


@njit(cache=True, nogil=True, error_model="numpy")
def _merge(f, Q, d, bad, fm, Qm, dm):
    """The points with each halved segment's midpoint inserted, in order of f."""
    N = f.shape[0] + fm.shape[0]
    f2, Q2, d2 = np.empty(N), np.empty((N, Q.shape[1])), np.empty(N)
    k = m = 0
    for i in range(f.shape[0]):
        f2[k], Q2[k], d2[k] = f[i], Q[i], d[i]
        k += 1
        if i < bad.shape[0] and bad[i]:
            f2[k], Q2[k], d2[k] = fm[m], Qm[m], dm[m]
            k, m = k + 1, m + 1
    return f2, Q2, d2


class MoveRun(NamedTuple):
    """A transition check in progress (:func:`move_step` resumes it).

    Attributes:
        f: ``(N,)`` fractions of the move of the points solved and merged so far.
        Q: ``(N, n)`` their configurations [rad].
        d: ``(N,)`` their smallest link distances [m].
        bad: ``(N - 1,)`` the segments whose midpoints ``fm`` are.
        fm: ``(M,)`` the round's points: the first points, then the midpoints.
        Qm: ``(M, n)`` their configurations [rad] (the first ``counts[0]`` solved).
        dm: ``(M,)`` their distances [m].
        T_v: the slowest joint's time at its speed limit [s].
        counts: ``(2,)`` int64, updated in place: the round's points solved so far,
            and the check's rows so far.
    """

    f: NDArray[np.float64]
    Q: NDArray[np.float64]
    d: NDArray[np.float64]
    bad: NDArray[np.bool_]
    fm: NDArray[np.float64]
    Qm: NDArray[np.float64]
    dm: NDArray[np.float64]
    T_v: float
    counts: NDArray[np.int64]


#: :func:`move_step`'s verdict while points remain (besides ``UNSAFE``, ``SAFE``).
PENDING = 3


@njit(cache=True, nogil=True, error_model="numpy")
def move_begin(q_a, t_a, q_b, t_b, mp):
    """The check's start: ``(reachable, run)``, the first points at most ``max_step`` apart.

    Unreachable (a joint faster than its limit over ``t_b - t_a``): ``run``'s round is
    empty. ``mp`` the :class:`MoveProblem`; configurations [rad], times [s].
    """
    span, T_v, n = 0.0, 0.0, q_a.shape[0]
    reachable = True
    for j in range(n):
        dq = abs(q_b[j] - q_a[j])
        reachable = reachable and dq <= mp.vmax[j] * (t_b - t_a) + 1e-12
        span, T_v = max(span, dq), max(T_v, dq / mp.vmax[j])
    m = max(1, int(np.ceil(span / mp.max_step))) if reachable else -1
    fm = np.empty(m + 1)
    for i in range(m):
        fm[i] = i * (1.0 / m)  # np.linspace(0, 1, m + 1)
    if m >= 0:
        fm[m] = 1.0
    empty = np.empty(0)
    counts = np.zeros(2, dtype=np.int64)
    run = MoveRun(empty, np.empty((0, n)), empty, np.zeros(0, dtype=np.bool_),
                  fm, np.empty((m + 1, n)), np.empty(m + 1), T_v, counts)  # fmt: skip
    return reachable, run


@njit(cache=True, nogil=True, error_model="numpy")
def _next_round(run, mp):
    """Merge the solved round into the points: ``(verdict, run)``, the next round's midpoints."""
    if run.f.shape[0] == 0:
        f, Q, d = run.fm, run.Qm, run.dm
    else:
        f, Q, d = _merge(run.f, run.Q, run.d, run.bad, run.fm, run.Qm, run.dm)
    bad = np.zeros(f.shape[0] - 1, dtype=np.bool_)
    verdict = _certify(f, Q, d, mp, bad)
    if verdict != SPLIT:
        bad[:] = False  # a finished check has no midpoints: resumed, it answers the same
    at = np.flatnonzero(bad)
    fm = 0.5 * (f[at] + f[at + 1])
    run.counts[0] = 0
    nxt = MoveRun(f, Q, d, bad, fm, np.empty((at.shape[0], Q.shape[1])),
                  np.empty(at.shape[0]), run.T_v, run.counts)  # fmt: skip
    return verdict, nxt


@njit(cache=True, nogil=True, error_model="numpy")
def move_step(q_a, t_a, q_b, t_b, mp, run, budget):
    """Resume the check ``run`` for about ``budget`` rows: ``(verdict, run, rows spent)``.

    The points of each round are solved in order, and a call returns before a point
    once it spent ``budget`` rows (so at most ``budget`` + 1: a point's retry), with
    ``PENDING``; otherwise at the verdict, ``SAFE`` or ``UNSAFE``. Calls with any
    budgets solve the same points in the same order as one call; a budget below 1
    counts as 1 (a call solves at least a point), and a finished check resumed
    answers its verdict again with no rows.
    """
    budget = max(budget, 1)
    ws = MoveScratch(row_scratch(q_a.shape[0], mp.chart.rows.shape[0], mp.amsip.rows.shape[0]),
                     np.empty(mp.chart.red.shape[0]), np.empty(3))  # fmt: skip
    spent, c = 0, run.counts
    while True:
        while c[0] < run.fm.shape[0]:
            if spent >= budget:
                return PENDING, run, spent
            k = c[0]
            one = 1 + _round(run.fm[k : k + 1], q_a, q_b, t_a, t_b, run.T_v, mp,
                             run.Qm[k : k + 1], run.dm[k : k + 1], ws)  # fmt: skip
            spent, c[0], c[1] = spent + one, k + 1, c[1] + one
        verdict, run = _next_round(run, mp)
        if verdict != SPLIT:
            return verdict, run, spent


@njit(cache=True, nogil=True, error_model="numpy")
def check_move(q_a, t_a, q_b, t_b, mp):
    """``TransitionCheck.check`` of the move ``q_a`` at ``t_a`` -> ``q_b`` at ``t_b`` [rad, s].

    Returns ``(safe, reachable, rows, min_distance [m])`` (``MoveCheck``'s fields):
    :func:`move_begin`, then :func:`move_step` with no budget.
    """
    reachable, run = move_begin(q_a, t_a, q_b, t_b, mp)
    if not reachable:
        return False, False, 0, np.inf
    verdict, run, _ = move_step(q_a, t_a, q_b, t_b, mp, run, np.int64(NO_BUDGET))
    return verdict == SAFE, True, run.counts[1], run.d.min()
