"""The GA's peaks in one kernel call: the clearing winners less those on a better hill.

The sequential acceptance of :meth:`multipreview.ga.base.GeneticAlgorithm.peaks`
(Ursem's hill-valley test, 1999): candidates best first; one is dropped when an
accepted peak within 3 niche radii lies within 1e-2 rad of it, or when S at the
points 1/4, 1/2 and 3/4 of the way from it to that peak (each a chart solve
warm-started from the candidate's configuration) never falls below the candidate's
S. The Python loop evaluates the tests in batches, some of which the acceptance
then never reads; here each test is evaluated when it is read, and stops at its
first point below the candidate's S. The decisions are the same (every test is a
function of its pair alone), the rows fewer.
"""

from __future__ import annotations

from numba import njit

from multipreview.kernels import NO_NRT
from multipreview.kernels.field import row_scratch, solve_one
from multipreview.kernels.ga import _max_dist

#: where on the segment from a candidate to a better peak the hill-valley test looks
FRACTIONS = (0.25, 0.5, 0.75)

#: genes closer than this [rad] (max norm) are one peak, with no test
SAME_PEAK = 1e-2


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def same_hill(z_i, z_j, q_j, S_j, rp, sc, zt, qt):
    """Hill-valley test of candidate ``j`` against the better peak ``i``.

    ``z (k,)`` genes [rad], ``q_j (n,)`` the candidate's configuration (each point's
    warm start), ``rp`` a :class:`~multipreview.kernels.field.RowProblem`, ``sc`` its
    scratch, ``zt (k,), qt (n,)`` scratch. Returns ``(hill, rows, flag)``: hill when
    no point's S is below ``S_j`` (an unsolved point, S = -inf, is a valley); flag
    when a point needed the reference backend (hill is then meaningless).
    """
    rows = 0
    for f in FRACTIONS:
        for g in range(z_j.shape[0]):
            zt[g] = z_j[g] + f * (z_i[g] - z_j[g])
        for j in range(q_j.shape[0]):  # a loop: no NRT here
            qt[j] = q_j[j]
        s, fl = solve_one(qt, zt, rp, sc)
        rows += 1
        if fl:
            return False, rows, True
        if not s >= S_j:
            return False, rows, False
    return True, rows, False


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _near_copy(Z, accepted, count, j, reach):
    """Whether an accepted peak within ``reach`` [rad] is within :data:`SAME_PEAK` of j."""
    for a in range(count):
        d = _max_dist(Z[accepted[a]], Z[j])
        if d < reach and d < SAME_PEAK:
            return True
    return False


@njit(cache=True, nogil=True, error_model="numpy")
def hill_peaks(Z, Q, S, radius, merge, rp, accepted, start, count, budget):
    """Accept candidates best first into ``accepted (max_peaks,)`` (indices into the rows).

    ``Z (W, k)`` genes [rad], ``Q (W, n)`` configurations, ``S (W,)`` their S, sorted
    best first; ``radius`` the niche radius [rad] (tests reach 3 radii); ``merge``
    runs the hill-valley tests (else only near copies are dropped); ``rp`` a
    :class:`~multipreview.kernels.field.RowProblem`. The loop starts at candidate
    ``start`` with ``count`` accepted, and returns after the candidate whose tests
    bring its rows to ``budget`` (a call from there resumes it: the same decisions).
    Returns ``(count, rows, done, next)``: done is False when a test point needed
    the reference backend (the caller then runs the Python loop); the loop is over
    when ``next`` is the number of candidates.
    """
    sc = row_scratch(Q.shape[1], rp.chart.rows.shape[0], rp.amsip.rows.shape[0])
    zt, qt = Z[0].copy(), Q[0].copy()
    reach = 3.0 * radius
    rows = 0
    for j in range(start, Z.shape[0]):
        if count >= accepted.shape[0]:
            return count, rows, True, Z.shape[0]
        drop = _near_copy(Z, accepted, count, j, reach)
        a = 0
        while merge and not drop and a < count:
            i = accepted[a]
            a += 1
            d = _max_dist(Z[i], Z[j])
            if d >= reach or d < SAME_PEAK:
                continue
            drop, r, flag = same_hill(Z[i], Z[j], Q[j], S[j], rp, sc, zt, qt)
            rows += r
            if flag:
                return count, rows, False, j
        if not drop:
            accepted[count] = j
            count += 1
        if rows >= budget:
            return count, rows, True, j + 1
    return count, rows, True, Z.shape[0]
