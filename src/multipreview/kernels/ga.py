"""The GA's generation compiled: parents, BLX-alpha children, Gaussian mutation, warm starts.

Every random number is drawn beforehand by the caller with numpy's Generator, in
the order and with the calls of the Python operators
(:mod:`multipreview.ga.operators`), so a fused generation repeats the Python one bit
for bit (a test holds it so). Genes are the redundant joint values [rad].
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from multipreview.kernels import NO_NRT
from multipreview.kernels.field import field_rows


class Draws(NamedTuple):
    """One generation's random numbers (C children, I immigrants, k genes, n joints).

    Attributes:
        ia, ib: ``(C, size)`` tournament draws of the two parents.
        blend: ``(C, k)`` uniforms of the BLX-alpha children.
        keep: ``(C,)`` uniforms: a child is its first parent when >= the crossover rate.
        hit: ``(C, k)`` uniforms: a gene mutates when < the mutation rate.
        noise: ``(C, k)`` ``N(0, scale^2)`` draws (a fraction of each gene's range).
        Zi: ``(I, k)`` immigrant genes [rad].
        anywhere: ``(I,)`` True for an immigrant warm-started from a random configuration.
        Qr: ``(count(anywhere), n)`` those random configurations [rad].
    """

    ia: NDArray[np.int64]
    ib: NDArray[np.int64]
    blend: NDArray[np.float64]
    keep: NDArray[np.float64]
    hit: NDArray[np.float64]
    noise: NDArray[np.float64]
    Zi: NDArray[np.float64]
    anywhere: NDArray[np.bool_]
    Qr: NDArray[np.float64]


class Operators(NamedTuple):
    """Parameters of the default operators (TournamentSelection, BlendCrossover, GaussianMutation).

    Attributes:
        alpha: BLX widening.
        cross_rate: probability that a pair is crossed.
        mutation_rate: per-gene probability of a mutation.
        mating_radius: parents further apart (max norm) are not crossed [rad].
        lower, upper: ``(k,)`` gene bounds [rad].
    """

    alpha: float
    cross_rate: float
    mutation_rate: float
    mating_radius: float
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _tournament(fitness, draws):
    """The first of the drawn indices with the largest fitness (``np.argmax`` order)."""
    best = draws[0]
    for t in range(1, draws.shape[0]):
        if fitness[draws[t]] > fitness[best]:
            best = draws[t]
    return best


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _max_dist(x, y):
    """Max-norm distance of two gene vectors [rad]."""
    d = 0.0
    for g in range(x.shape[0]):
        d = max(d, abs(x[g] - y[g]))
    return d


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _child(c, a, b, PZ, dr, op, out):
    """Child c of parents a, b into ``out (k,)``: BLX-alpha, kept copy, mutation, clip."""
    for g in range(PZ.shape[1]):
        za, zb = PZ[a, g], PZ[b, g]
        lo, hi = min(za, zb), max(za, zb)
        span = hi - lo
        lo_, hi_ = lo - op.alpha * span, hi + op.alpha * span
        out[g] = lo_ + (hi_ - lo_) * dr.blend[c, g]
    if dr.keep[c] >= op.cross_rate:
        for g in range(PZ.shape[1]):
            out[g] = PZ[a, g]
    for g in range(PZ.shape[1]):
        hit = 1.0 if dr.hit[c, g] < op.mutation_rate else 0.0
        x = out[g] + hit * (dr.noise[c, g] * (op.upper[g] - op.lower[g]))
        out[g] = min(max(x, op.lower[g]), op.upper[g])


@njit(cache=True, nogil=True, error_model="numpy")
def children(PZ, PQ, known_P, shared, dr, op, Z, Q0, known):
    """The children (rows ``0:C`` of ``Z``, ``Q0``): genes and the nearer parent's solution.

    ``shared`` is the selection fitness (clearing winners first). Parents further
    apart than the mating radius give a mutated copy of the first. ``known[c]`` is
    the warm-start parent's ``known_P`` (its S where it is an evaluated solution).
    """
    for c in range(dr.ia.shape[0]):
        a = _tournament(shared, dr.ia[c])
        b = _tournament(shared, dr.ib[c])
        if _max_dist(PZ[a], PZ[b]) > op.mating_radius:
            b = a
        _child(c, a, b, PZ, dr, op, Z[c])
        w = b if _max_dist(Z[c], PZ[b]) < _max_dist(Z[c], PZ[a]) else a
        for j in range(PQ.shape[1]):
            Q0[c, j] = PQ[w, j]
        known[c] = known_P[w]


@njit(cache=True, nogil=True, error_model="numpy")
def immigrants(PZ, PQ, PS, known_P, dr, home, start, Z, Q0, known):
    """The immigrants (rows ``start:`` of ``Z``, ``Q0``) and their warm starts.

    Each starts from the nearest feasible individual's solution (max norm; home when
    none is feasible), or from its random configuration where ``dr.anywhere``;
    ``known`` as in :func:`children` (NaN for home and random starts).
    """
    r = 0
    for i in range(dr.Zi.shape[0]):
        row = start + i
        for g in range(PZ.shape[1]):
            Z[row, g] = dr.Zi[i, g]
        best, near = np.inf, -1
        for p in range(PZ.shape[0]):
            if np.isfinite(PS[p]):
                d = _max_dist(dr.Zi[i], PZ[p])
                if d < best:
                    best, near = d, p
        for j in range(Q0.shape[1]):
            Q0[row, j] = home[j] if near < 0 else PQ[near, j]
        known[row] = np.nan if near < 0 else known_P[near]
        if dr.anywhere[i]:
            known[row] = np.nan
            for j in range(Q0.shape[1]):
                Q0[row, j] = dr.Qr[r, j]
            r += 1


@njit(cache=True, nogil=True, error_model="numpy")
def new_rows(PZ, PQ, PS, known_P, shared, dr, op, home, Z, Q0, known):
    """Children then immigrants into ``Z, Q0`` (genes and warm starts), unsolved.

    ``known_P (P,)`` is each individual's S where its Q is an evaluated solution
    (NaN elsewhere); ``known (N,)`` receives the warm starts' (see
    :func:`~multipreview.kernels.field.solve_row`).
    """
    children(PZ, PQ, known_P, shared, dr, op, Z, Q0, known)
    immigrants(PZ, PQ, PS, known_P, dr, home, dr.ia.shape[0], Z, Q0, known)


@njit(cache=True, nogil=True, error_model="numpy")
def offspring_rows(PZ, PQ, PS, known_P, shared, dr, op, home, fld, Z, Q, known, out):
    """One generation's new rows: children and immigrants, their chart solves and S.

    ``fld = (chart problem, target positions, rotations, Newton cap, AMSIP problem,
    d_s)``; ``out = (S, status, residual, iterations, flags)`` as
    :func:`~multipreview.kernels.field.field_rows` (Q in place).
    """
    new_rows(PZ, PQ, PS, known_P, shared, dr, op, home, Z, Q, known)
    cp, P, R, max_iter, ap, safety = fld
    field_rows(Q, Z, cp, P, R, max_iter, ap, safety, known, out)
