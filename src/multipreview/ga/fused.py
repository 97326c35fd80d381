"""The GA's compiled paths: a whole generation, the pattern-search climb and the peaks.

Used by :class:`~multipreview.ga.base.GeneticAlgorithm` when it runs the default
operators and fitness on a :class:`~multipreview.evaluator.fast.FastEvaluator` whose
scene needs no Coal pairs (and fewer than 8 intermediate links: the kernels sum the
volumes in numpy's order only for those). The random numbers are drawn here with
the GA's numpy Generator in the Python operators' order, so results are bit for bit
those of the Python path (``tests/test_fused.py``). The peaks are the Python loop's
too, with fewer rows solved (each hill test is evaluated when it is read, and stops
at its first point below), so the work counters differ from the Python path's. When
a kernel meets a row that needs the reference backend it returns None and the caller
redoes the work in Python; the rows that call solved before are then not counted.
With the work counter's ``chunk`` set (a sliced previewer's slice), the climbs, the
peaks and the generations on one chart thread run in calls of at least ``chunk``
rows (a climb stops after the round, the peaks after the candidate's tests, that
reach it), resumed where they stopped: the same decisions and rows, except that the
rows of the calls before a fallback to Python stay counted (a flagged row is rare).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from multipreview._arrays import kernel_array
from multipreview.chart import HandTarget, IKStatus
from multipreview.field import fused_rows
from multipreview.ga.operators import BlendCrossover, GaussianMutation, TournamentSelection
from multipreview.kernels import field as kf
from multipreview.kernels import ga as kg
from multipreview.kernels import peaks as kp

if TYPE_CHECKING:
    from multipreview.ga.base import Candidates, GeneticAlgorithm, Peak


def eligible(ga: GeneticAlgorithm) -> bool:
    """Whether ``ga`` can run the compiled paths (see the module docstring)."""
    from multipreview.ga.base import GeneticAlgorithm

    ev = ga.field.evaluator
    cls = type(ga)
    return bool(
        ga.config.fused
        and cls.fitness is GeneticAlgorithm.fitness
        and cls._random_genes is GeneticAlgorithm._random_genes
        and type(ga.selection) is TournamentSelection
        and type(ga.crossover) is BlendCrossover
        and type(ga.mutation) is GaussianMutation
        and fused_rows(ev)
    )


def operators(ga: GeneticAlgorithm) -> kg.Operators:
    """The default operators' parameters for the kernels."""
    assert isinstance(ga.crossover, BlendCrossover) and isinstance(ga.mutation, GaussianMutation)
    return kg.Operators(
        float(ga.crossover.alpha),
        float(ga.crossover.rate),
        float(ga.mutation.rate),
        float(ga.config.mating_radius),
        kernel_array(ga.lower),
        kernel_array(ga.upper),
    )


def draws(ga: GeneticAlgorithm, size: int, n_child: int, n_imm: int) -> kg.Draws:
    """One generation's random numbers, in the order the Python operators draw them.

    Selection (twice), ``BlendCrossover.cross`` (``uniform(lo, hi)`` is
    ``lo + (hi - lo) random()``: the uniforms are drawn here, the bounds applied in
    the kernel), ``GaussianMutation.mutate``, then ``GeneticAlgorithm._random_genes``.
    """
    rng, P, k = ga.rng, ga.config.population, ga.lower.size
    assert isinstance(ga.mutation, GaussianMutation)
    ia = rng.integers(0, P, size=(n_child, size))
    ib = rng.integers(0, P, size=(n_child, size))
    blend = rng.random((n_child, k))
    keep = rng.random(n_child)
    hit = rng.random((n_child, k))
    noise = rng.normal(0.0, ga.mutation.scale, (n_child, k))
    if n_imm:
        Zi = rng.uniform(ga.lower, ga.upper, size=(n_imm, k))
        anywhere = rng.random(n_imm) < 0.5
        Qr = ga.chart.robot.random_configurations(int(anywhere.sum()), rng)
    else:
        Zi, anywhere, Qr = np.empty((0, k)), np.zeros(0, np.bool_), np.empty((0, ga.lower.size))
    return kg.Draws(ia, ib, blend, keep, hit, noise, Zi, anywhere, kernel_array(Qr))


def offspring(
    ga: GeneticAlgorithm, target: HandTarget, shared: NDArray[np.float64], n_child: int, n_imm: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int8]]:
    """Children and immigrants with their chart solves and S, in one kernel call.

    With several chart threads (``ChartField(threads=...)``) the rows are solved in
    a second, parallel call (not chunked), and with a work counter's ``chunk`` (a
    sliced previewer's) in calls of that many rows on one thread (rows are
    independent: the same results).

    Rows the evaluator kernel flags are recomputed by the evaluator (which hands
    them to the reference backend). Returns ``(Z, Q, S, status)``.
    """
    Pop = ga.population
    assert Pop is not None and isinstance(ga.selection, TournamentSelection)
    dr = draws(ga, ga.selection.size, n_child, n_imm)
    N, k, n = n_child + n_imm, ga.lower.size, ga.chart.robot.nq
    Z, Q, S = np.empty((N, k)), np.empty((N, n)), np.empty(N)
    status = np.empty(N, dtype=np.int8)
    residual, its, flags = np.empty(N), np.empty(N, dtype=np.int64), np.empty(N, dtype=np.bool_)
    fld = ga.field.kernel_rows(target, N, ga.child_field.fast.max_iterations)
    # an individual's S is the evaluation of its Q where its chart solve converged
    known_P = np.where(Pop.status == IKStatus.CONVERGED, Pop.S, np.nan)
    known = np.empty(N)
    out = (S, status, residual, its, flags)
    home = kernel_array(ga.chart.home)  # a scenario's is read-only: another signature
    threads, budget = ga.field.fast.threads, ga.field.work.budget()
    split = (threads > 1 and N > 1) or N > budget
    if split:  # threads, or a sliced previewer's chunks: the field counts its rows
        kg.new_rows(Pop.Z, Pop.Q, Pop.S, known_P, shared, dr, operators(ga), home, Z, Q, known)
        ga.field.solve_rows(Q, Z, fld, known, out)
        ga.evaluations += N
    else:
        kg.offspring_rows(
            Pop.Z, Pop.Q, Pop.S, known_P, shared, dr, operators(ga), home, fld,
            Z, Q, known, out,
        )  # fmt: skip
    if flags.any():
        S[flags] = ga.child_field.evaluator(Q[flags])
    if not split:
        count(ga, N)
    return Z, Q, S, status


def row_problem(ga: GeneticAlgorithm, target: HandTarget) -> kf.RowProblem:
    """The :class:`~multipreview.kernels.field.RowProblem` of the GA's field at ``target``."""
    cp, P, R, cap, ap, safety = ga.field.kernel_rows(target, 1)
    return kf.RowProblem(cp, P[0], R[0], cap, ap, safety)


def count(ga: GeneticAlgorithm, rows: int) -> None:
    """Count ``rows`` solved rows on the GA and on its field's work counter."""
    ga.field.evaluations += rows
    ga.evaluations += rows


def climb(ga: GeneticAlgorithm, p: Peak, target: HandTarget, h: float) -> Peak | None:
    """The pattern search of ``GeneticAlgorithm._climb``: one kernel call, or one per chunk.

    Returns None when a trial needs the reference backend: the caller then runs the
    Python climb (the rows of calls before it stay counted: they were solved).
    """
    from multipreview.ga.base import Peak

    k = p.z.size
    dirs = np.vstack([np.eye(k), -np.eye(k)])
    z, q = np.array(p.z, dtype=float), np.array(p.q, dtype=float)
    D, rp, S, h = dirs.shape[0], row_problem(ga, target), float(p.S), float(h)
    scratch = np.empty((D, k)), np.empty((D, q.size)), np.empty(D)
    while h >= 1e-3:  # in calls of the work counter's budget, read before each call
        budget = ga.field.work.budget()
        S, h, rows, done = kf.climb(z, q, S, h, dirs, ga.lower, ga.upper, rp, *scratch, budget)
        if not done:
            return None
        count(ga, rows)
    return Peak(z, q, float(S))


def peaks(
    ga: GeneticAlgorithm,
    cands: Candidates,
    target: HandTarget,
    max_peaks: int,
    merge: bool,
) -> list[int] | None:
    """The acceptance loop of ``GeneticAlgorithm.peaks``: one kernel call, or one per chunk.

    Args:
        ga: the GA (its field and niche radius).
        cands: the candidates, best first.
        target: the hand target of the living population.
        max_peaks: at most this many.
        merge: run the hill-valley tests.

    Returns:
        The accepted candidates' indices, best first; None when a test point needs
        the reference backend (the caller then runs the Python loop; the rows of
        calls before it stay counted).
    """
    W = cands.S.size
    if W == 0:
        return []
    accepted, rp = np.empty(max_peaks, dtype=np.intp), row_problem(ga, target)
    accepted_count = start = 0
    while start < W:
        accepted_count, rows, done, start = kp.hill_peaks(
            cands.Z, cands.Q, cands.S, float(ga.config.niche_radius), merge, rp, accepted,
            start, accepted_count, ga.field.work.budget(),
        )  # fmt: skip
        if not done:
            return None
        count(ga, rows)
    return accepted[:accepted_count].tolist()
