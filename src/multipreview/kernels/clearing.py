"""Clearing niching (Petrowski 1996) of the GA, compiled, and its Python entry point."""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from multipreview._arrays import kernel_array


@njit(cache=True, nogil=True, error_model="numpy")
def _niche_of(Z, winners, nw, i, radius):
    """Index in ``winners[:nw]`` of the first winner within ``radius`` of row i, or -1."""
    k = Z.shape[1]
    for w in range(nw):
        d = 0.0
        for g in range(k):
            d = max(d, abs(Z[winners[w], g] - Z[i, g]))
        if d < radius:
            return w
    return -1


@njit(cache=True, nogil=True, error_model="numpy")
def clearing_kernel(Z, fitness, order, radius, capacity, keep):
    """Clearing of genes ``Z (P, k)`` [rad] visited in ``order`` (best first) into ``keep``.

    An individual within ``radius`` (max norm) of the first winner it is near joins
    that niche while it holds fewer than ``capacity``, else it is cleared; one near no
    winner becomes a winner. Non-finite fitness ends the visit. Returns the winners'
    count; ``keep`` is True for the winners and the niche members kept.
    """
    P = Z.shape[0]
    winners = np.empty(P, dtype=np.int64)
    counts = np.empty(P, dtype=np.int64)
    nw = 0
    for i in order:
        if not np.isfinite(fitness[i]):
            break
        found = _niche_of(Z, winners, nw, i, radius)
        if found >= 0:
            if counts[found] < capacity:
                counts[found] += 1
                keep[i] = True
            continue
        winners[nw] = i
        counts[nw] = 1
        nw += 1
        keep[i] = True
    return nw


def clearing(
    Z: NDArray[np.float64], fitness: NDArray[np.float64], radius: float, capacity: int = 1
) -> NDArray[np.bool_]:
    """Clearing niching (Petrowski 1996): the winners of each niche.

    Individuals are taken best first; one within ``radius`` [rad] (max norm) of the
    first winner it is near, once that winner's niche holds ``capacity``
    individuals, is cleared. Infeasible (-inf) ones never win.

    Returns:
        ``(P,)`` True for the niche winners.
    """
    keep = np.zeros(fitness.size, dtype=np.bool_)
    order = np.argsort(-fitness, kind="stable")
    clearing_kernel(kernel_array(Z), fitness, order, float(radius), int(capacity), keep)
    return keep
