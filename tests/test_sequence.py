"""Sequence selection (Fig. 3) on constructed stages, with the transition predicate given."""

from __future__ import annotations

from multipreview.preview.sequence import select_sequence


def predicate(unsafe=(), log=None):
    """A transition predicate: every move safe except those in ``unsafe``."""

    def ok(stage, a, b):
        if log is not None:
            log.append((stage, a, b))
        return (stage, a, b) not in unsafe

    return ok


def test_a_safe_sequence_beats_an_unsafe_one_with_a_higher_sum():
    stages = [[3.0, 1.0], [3.0, 1.0]]
    choice = select_sequence(stages, predicate(unsafe={(0, -1, 0)}))
    assert choice.indices == (1, 0) and choice.total == 4.0
    # with every move safe the best sum wins
    assert select_sequence(stages, predicate()).indices == (0, 0)


def test_an_unsafe_later_move_excludes_the_sequence_not_the_stage():
    stages = [[3.0, 2.0], [3.0, 1.0], [1.0]]
    choice = select_sequence(stages, predicate(unsafe={(1, 0, 0), (2, 0, 0)}))
    assert choice.indices == (0, 1, 0)  # 3 + 1 + 1 beats nothing else safe of length 3


def test_the_longest_safe_prefix_wins():
    # no full sequence is safe: the best prefix of length 1 is used
    stages = [[5.0, 1.0], [1.0]]
    choice = select_sequence(stages, predicate(unsafe={(1, 0, 0), (1, 1, 0)}))
    assert choice.indices == (0,) and choice.total == 5.0
    # a full safe sequence beats a better prefix: length first, then sum
    choice = select_sequence(stages, predicate(unsafe={(1, 0, 0)}))
    assert choice.indices == (1, 0) and choice.total == 2.0


def test_no_safe_first_member_means_stop():
    stages = [[2.0, 1.0], [1.0, 1.0]]
    choice = select_sequence(stages, predicate(unsafe={(0, -1, 0), (0, -1, 1)}))
    assert not choice.found and choice.indices == ()
    # members with S <= 0 are never safe, whatever the moves
    assert not select_sequence([[0.0, -1.0]], predicate()).found


def test_ties_are_broken_deterministically():
    stages = [[1.0, 1.0, 1.0], [2.0, 2.0]]
    assert select_sequence(stages, predicate()).indices == (0, 0)
    assert select_sequence(stages, predicate(unsafe={(0, -1, 0)})).indices == (1, 0)
    assert select_sequence(stages, predicate(unsafe={(1, 0, 0)})).indices == (0, 1)


def test_each_move_is_asked_at_most_once_and_lazily():
    log: list[tuple[int, int, int]] = []
    stages = [[3.0, 2.0, 1.0], [3.0, 2.0, 1.0], [3.0, 2.0, 1.0]]
    select_sequence(stages, predicate(unsafe={(2, 0, 0)}, log=log))
    assert len(log) == len(set(log))
    assert len(log) < 3 + 9 + 9  # the best sequences are tried first
