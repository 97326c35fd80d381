"""Sequence selection of multi preview (paper Sec. 4, Fig. 3; formulation Sec. 5).

At each future time ``t_i*`` there are a few candidate configurations (local optima
of S). A sequence ``q(t) -> x_1 -> ... -> x_d`` takes one candidate per future time.
It is *safe* when every member has S > 0 and every move between consecutive members
(the first from the arm itself) passes the transition predicate. Among safe
sequences the longest wins (the far previews are advisory when nothing reaches
them), then the largest sum of S; ties go to the lexicographically smallest index
sequence. With no safe first member there is no sequence and the hand must stop.

The predicate is passed in, so that this unit knows nothing of charts or
evaluators and can be tested on constructed stages.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

#: ``transition(stage, i_from, i_to)``: may the arm move from candidate ``i_from`` of
#: stage ``stage - 1`` (``i_from = -1``: the arm itself, at stage 0) to candidate
#: ``i_to`` of stage ``stage`` safely?
Transition = Callable[[int, int, int], bool]


class SequenceChoice(NamedTuple):
    """The chosen sequence.

    Attributes:
        indices: the candidate index at each stage of the chosen prefix (empty: none).
        total: the sum of the members' S (``-inf`` when none).
    """

    indices: tuple[int, ...]
    total: float

    @property
    def found(self) -> bool:
        """Whether a safe first member exists (else the hand must stop)."""
        return bool(self.indices)


def select_sequence(stage_S: Sequence[Sequence[float]], transition: Transition) -> SequenceChoice:
    """The best safe sequence over stages of candidates (Fig. 3).

    Sequences are tried longest first, then best first, so most transitions are
    never asked for; each pair asked for is asked once.

    Args:
        stage_S: ``stage_S[i][j]`` is S of candidate j at future time i.
        transition: the safety predicate of a move (see :data:`Transition`).

    Returns:
        The chosen indices and their sum of S.
    """
    cache: dict[tuple[int, int, int], bool] = {}

    def ok(stage: int, i_from: int, i_to: int) -> bool:
        key = (stage, i_from, i_to)
        if key not in cache:
            cache[key] = bool(transition(stage, i_from, i_to))
        return cache[key]

    positive = [[j for j, s in enumerate(S) if s > 0] for S in stage_S]
    for depth in range(len(stage_S), 0, -1):
        cols = [np.array([stage_S[k][j] for j in positive[k]], dtype=float) for k in range(depth)]
        # the sums in itertools.product order (index order), summed left to right
        total = functools.reduce(np.add.outer, cols).ravel()
        for flat in np.argsort(-total, kind="stable"):  # best first, ties in index order
            at = np.unravel_index(flat, [c.size for c in cols])
            seq = tuple(positive[k][int(i)] for k, i in enumerate(at))
            if all(ok(k, seq[k - 1] if k else -1, j) for k, j in enumerate(seq)):
                return SequenceChoice(seq, float(total[flat]))
    return SequenceChoice((), float("-inf"))
