"""Which GAs step this period under a work budget (issue 12, item 2).

The p GAs of multi preview are the discretionary work of a period; the own-basin
climbs, the held redundant joints and the transition checks are not (they decide
what is safe), so a budget can only choose which GAs step. They step in turn,
starting with the one after the last GA that stepped by the budget, as long as
the period's estimated chart + S rows stay within the budget; the first in turn
always steps, so that every GA steps at least every p periods. The estimate is
the last measured one: each GA's rows at its last step of the same kind (its
generations and hill-valley tests; a step that re-evaluates the population costs a
population more) and the rows of the rest of the last period. It is an estimate: a
period can spend more than the budget.

``preview.rotate`` is a budget of ``-inf``: one GA a period in turn, whatever the
estimates; with no budget every GA steps every period.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple


class Turns(NamedTuple):
    """The GAs to step this period.

    Attributes:
        due: the GAs that step, in turn order.
        next_turn: the GA first in turn next period.
    """

    due: tuple[int, ...]
    next_turn: int


def budget_turns(turn: int, ga_rows: Sequence[int], other_rows: int, budget: float) -> Turns:
    """The GAs that step this period under a budget of chart + S rows.

    Args:
        turn: the GA first in turn (``0 <= turn < p``).
        ga_rows: ``(p,)`` each GA's estimated rows at its next step.
        other_rows: the rows the last period spent outside the GAs' steps.
        budget: rows a period may spend (``inf``: every GA steps; ``-inf``: one GA).

    Returns:
        The GAs in turn order from ``turn``, while ``other_rows`` plus their rows
        stay within ``budget`` (the first always), and the next period's first.
    """
    p = len(ga_rows)
    due = [turn]
    spent = other_rows + ga_rows[turn]
    for k in range(1, p):
        i = (turn + k) % p
        if spent + ga_rows[i] > budget:
            break
        due.append(i)
        spent += ga_rows[i]
    return Turns(tuple(due), (due[-1] + 1) % p)
