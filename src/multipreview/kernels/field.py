"""The chart field fused: chart solve, then AMSIP and S, per row, in one kernel pass.

The same maths as :meth:`multipreview.field.ChartField.solve` with a
:class:`~multipreview.evaluator.fast.FastEvaluator` (formulation Sec. 3-4):
``S = AMSI (x (2 - x))`` with ``x = min(d_min, d_s) / d_s``, ``AMSI`` the sum of the
link volumes (summed in numpy's order for fewer than 8 links), ``S = -inf`` where
the chart did not converge or q is outside the limits. A row the evaluator kernel
flags (see :mod:`~multipreview.kernels.amsip`) is reported so that the caller
recomputes it with the reference backend; and the pattern search of
:func:`climb` stops at one, for the caller to redo the climb in Python.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from multipreview.kernels import CONVERGED, NO_NRT
from multipreview.kernels.amsip import AmsipProblem, AmsipScratch, amsip_scratch, evaluate_frames
from multipreview.kernels.chart import ChartProblem, ChartScratch, chart_newton, chart_scratch


class RowProblem(NamedTuple):
    """What one chart-field row at one hand target needs besides its genes and warm start.

    Attributes:
        chart: the chart's problem.
        p_d: ``(3,)`` hand position target [m].
        R_d: ``(3, 3)`` hand rotation target.
        max_iter: the Newton cap.
        amsip: the evaluator's problem.
        safety: the safety distance d_s [m].
    """

    chart: ChartProblem
    p_d: NDArray[np.float64]
    R_d: NDArray[np.float64]
    max_iter: int
    amsip: AmsipProblem
    safety: float


class RowScratch(NamedTuple):
    """Scratch of :func:`solve_row` for one thread (uninitialised)."""

    chart: ChartScratch
    amsip: AmsipScratch
    ranks: NDArray[np.int64]
    vols: NDArray[np.float64]
    dists: NDArray[np.float64]


@njit(cache=True, nogil=True)
def row_scratch(n, m_chart, m_amsip):
    """A :class:`RowScratch` for n joints, m_chart chart and m_amsip evaluator task rows."""
    return RowScratch(
        chart_scratch(n, m_chart),
        amsip_scratch(n, m_amsip),
        np.empty(n - 1, dtype=np.int64),
        np.empty(n - 1),
        np.empty(n - 1),
    )


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def solve_one(q, z, rp, sc):
    """:func:`solve_row` of a configuration that is a warm start only (``known`` NaN).

    ``rp`` a :class:`RowProblem`, ``sc`` a :class:`RowScratch`. Returns ``(S, flag)``.
    """
    s, _, _, _, fl = solve_row(
        q, z, rp.chart, rp.p_d, rp.R_d, rp.max_iter, rp.amsip, rp.safety,
        sc.chart, sc.amsip, sc.ranks, sc.vols, sc.dists, np.nan,
    )  # fmt: skip
    return s, fl


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def evaluation_value(q, vols, dists, safety, lower, upper):
    """S of one evaluated row (as ``Evaluator._values``): AMSI times the potential factor.

    ``vols, dists (L,)`` from :func:`~multipreview.kernels.amsip.evaluate_frames`,
    ``safety`` the safety distance d_s [m]; -inf outside the joint limits.
    """
    amsi = 0.0
    d_min = np.inf
    for i in range(vols.shape[0]):
        amsi += vols[i]
        d_min = min(d_min, dists[i])
    x = min(d_min, safety) / safety
    S = amsi * (x * (2.0 - x))
    for j in range(q.shape[0]):
        if not (lower[j] <= q[j] and upper[j] >= q[j]):
            return -np.inf
    return S


@njit(cache=True, nogil=True, error_model="numpy", inline="always", **NO_NRT)
def _same(a, b):
    """Whether two vectors are equal element for element (a loop: no generators here)."""
    for j in range(a.shape[0]):  # noqa: SIM110
        if a[j] != b[j]:
            return False
    return True


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def solve_row(q, z, cp, p_d, R_d, max_iter, ap, safety, csc, asc, ranks, vols, dists, known):
    """Chart solve of one row in place on q, then S where it converged.

    ``known`` is S of the warm start q itself when it is a configuration already
    evaluated (NaN if not): a solve that leaves q exactly as it was (converged in
    0 iterations) then takes it instead of evaluating q again (the same value).
    Returns ``(S, status, residual, iterations, flag)``; flag: the evaluator kernel
    wants the reference backend for this row (S is then the kernel's, to be redone).
    """
    start = csc.trial  # the chart uses trial only in its line search: free here
    if not np.isnan(known):
        for j in range(q.shape[0]):
            start[j] = q[j]
    st, res, it = chart_newton(q, z, cp, p_d, R_d, max_iter, csc)
    if st != CONVERGED:
        return -np.inf, st, res, it, False
    if it == 0 and not np.isnan(known) and _same(q, start):
        return known, st, res, it, False
    flag = evaluate_frames(csc.fr, ap, asc, ranks, vols, dists)  # the chart's last kinematics
    return evaluation_value(q, vols, dists, safety, cp.lower, cp.upper), st, res, it, flag


@njit(cache=True, nogil=True, error_model="numpy")
def field_range(start, stop, Q, Z, cp, P, R, max_iter, ap, safety, known, out):
    """:func:`solve_row` for rows ``start:stop`` (in place on Q, the warm starts).

    ``known (N,)``: S of each warm start or NaN; ``out = (S, status, residual,
    iterations, flags)``, each ``(N,)``.
    """
    S, status, residual, iterations, flags = out
    csc, asc, ranks, vols, dists = row_scratch(Q.shape[1], cp.rows.shape[0], ap.rows.shape[0])
    for k in range(start, stop):
        s, st, res, it, fl = solve_row(
            Q[k], Z[k], cp, P[k], R[k], max_iter, ap, safety, csc, asc, ranks, vols, dists, known[k]
        )
        S[k], status[k], residual[k], iterations[k], flags[k] = s, st, res, it, fl


@njit(cache=True, nogil=True, error_model="numpy")
def field_rows(Q, Z, cp, P, R, max_iter, ap, safety, known, out):
    """:func:`solve_row` for every row (in place on Q, the warm starts), on this thread.

    ``out = (S, status, residual, iterations, flags)``.
    """
    field_range(0, Q.shape[0], Q, Z, cp, P, R, max_iter, ap, safety, known, out)


@njit(cache=True, nogil=True, error_model="numpy", parallel=True)
def field_rows_parallel(
    Q, Z, cp, P, R, max_iter, ap, safety, known, S, status, residual, iterations, flags, n_chunks
):
    """:func:`field_rows` in ``n_chunks`` chunks of rows over numba's threads."""
    N = Q.shape[0]
    for c in prange(n_chunks):
        start, stop = c * N // n_chunks, (c + 1) * N // n_chunks
        out = (S, status, residual, iterations, flags)
        field_range(start, stop, Q, Z, cp, P, R, max_iter, ap, safety, known, out)


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _best(St):
    """Index of the first largest value (``np.argmax`` order)."""
    i = 0
    for d in range(1, St.shape[0]):
        if St[d] > St[i]:
            i = d
    return i


@njit(cache=True, nogil=True, error_model="numpy")
def climb(z, q, S, h, dirs, lower, upper, rp, Zt, Qt, St, budget):
    """Pattern search in place on the peak ``z (k,), q (n,)`` with value S (``GA._climb``).

    Steps of h [rad] along the rows of ``dirs (D, k)``, each trial clipped to the gene
    bounds and warm-started from q; the best trial is taken when it beats S, else h
    is halved, until h < 1e-3, or until a round ends with ``budget`` rows solved
    (a call from ``(z, q, S, h)`` again resumes it: the same steps). ``rp`` a
    :class:`RowProblem`; ``Zt, Qt, St`` are ``(D, .)`` scratch. Returns
    ``(S, h, rows, done)``; done is False when a trial needed the reference backend
    (the caller then redoes the climb).
    """
    sc = row_scratch(q.shape[0], rp.chart.rows.shape[0], rp.amsip.rows.shape[0])
    rows = 0
    while h >= 1e-3:
        for d in range(dirs.shape[0]):
            for g in range(z.shape[0]):
                Zt[d, g] = min(max(z[g] + h * dirs[d, g], lower[g]), upper[g])
            Qt[d, :] = q
            s, fl = solve_one(Qt[d], Zt[d], rp, sc)
            if fl:
                return S, h, rows, False
            St[d] = s
        rows += dirs.shape[0]
        i = _best(St)
        if St[i] > S:
            z[:] = Zt[i]
            q[:] = Qt[i]
            S = St[i]
        else:
            h /= 2
        if rows >= budget:
            break
    return S, h, rows, True
