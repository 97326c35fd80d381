"""The global reference's dynamic-programming step with checked moves (compiled).

A move from cell ``a`` of stage k to cell ``b`` of stage k + 1 is allowed when it
is within the speed window and every grid cell that the straight segment from a to
b crosses (sampled at half a cell) is safe (S > 0) in both stages' maps: the arm
passes those redundant-joint values between the two stage times.

The rule is symmetric: the window is, and :func:`_line_safe` samples the segment at
``s / n`` for an odd ``n``, so no sample lies halfway between two cells and the
segment from b to a crosses the same cells, each checked in both masks. So
:func:`dp_step` with the two stages swapped is the DP run backwards (the value-to-go
of stage k from stage k + 1's; :func:`multipreview.preview.global_reference.plan_policy`).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _line_safe(a0: int, a1: int, b0: int, b1: int, safe_a: np.ndarray, safe_b: np.ndarray) -> bool:
    """Every cell on the segment (a0, a1) -> (b0, b1) is safe in both masks."""
    n = 2 * max(abs(b0 - a0), abs(b1 - a1)) + 1
    for s in range(1, n):
        f = s / n
        i = int(np.floor(a0 + f * (b0 - a0) + 0.5))
        j = int(np.floor(a1 + f * (b1 - a1) + 0.5))
        if not (safe_a[i, j] and safe_b[i, j]):
            return False
    return True


@njit(cache=True, nogil=True)
def dp_step(V_prev, S_next, safe_prev, safe_next, wa, wb, V_next, back):
    """One stage of the DP: ``V_next[b] = S_next[b] + max V_prev[a]`` over allowed moves.

    Args:
        V_prev: ``(A, B)`` best sums up to stage k (-inf: unreachable).
        S_next: ``(A, B)`` S of stage k + 1's map.
        safe_prev: ``(A, B)`` bool, S > 0 in stage k's map.
        safe_next: ``(A, B)`` bool, S > 0 in stage k + 1's map.
        wa: window half-width along the first redundant joint [cells].
        wb: window half-width along the second [cells].
        V_next: ``(A, B)`` output (-inf where no allowed move reaches a safe cell).
        back: ``(A, B, 2)`` output, the best predecessor cell (-1: none).
    """
    A, B = S_next.shape
    for b0 in range(A):
        for b1 in range(B):
            V_next[b0, b1] = -np.inf
            back[b0, b1, 0] = -1
            back[b0, b1, 1] = -1
            if not safe_next[b0, b1]:
                continue
            best = -np.inf
            for a0 in range(max(0, b0 - wa), min(A, b0 + wa + 1)):
                for a1 in range(max(0, b1 - wb), min(B, b1 + wb + 1)):
                    v = V_prev[a0, a1]
                    if v > best and _line_safe(a0, a1, b0, b1, safe_prev, safe_next):
                        best = v
                        back[b0, b1, 0] = a0
                        back[b0, b1, 1] = a1
            if best > -np.inf:
                V_next[b0, b1] = S_next[b0, b1] + best
