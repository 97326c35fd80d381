"""Sequence selection (Fig. 3) on constructed stages, with the transition predicate given."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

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


def _brute_force(stage_S, unsafe):
    """Every sequence of positive members, longest then best sum (summed left to right)
    then smallest indices, the first whose moves are all safe."""
    import itertools

    def total(seq):
        out = 0.0
        for k, j in enumerate(seq):
            out = out + stage_S[k][j]
        return out

    positive = [[j for j, s in enumerate(S) if s > 0] for S in stage_S]
    for depth in range(len(stage_S), 0, -1):
        for seq in sorted(itertools.product(*positive[:depth]), key=lambda q: (-total(q), q)):
            if all((k, seq[k - 1] if k else -1, j) not in unsafe for k, j in enumerate(seq)):
                return seq, total(seq)
    return (), float("-inf")


@settings(max_examples=300, deadline=None)
@given(
    stage_S=st.lists(
        st.lists(
            st.sampled_from([-1.0, 0.0, 0.1, 0.2, 0.3, 0.7, 1.0 / 3.0]), min_size=0, max_size=4
        ),
        min_size=1,
        max_size=3,
    ),
    data=st.data(),
)
def test_selection_is_the_brute_force_choice(stage_S, data):
    """Ties (repeated values) included: the same indices and the same sum, bit for bit."""
    moves = [(k, a, b) for k in range(len(stage_S)) for a in range(-1 if k == 0 else 0,
             len(stage_S[k - 1]) if k else 0) for b in range(len(stage_S[k]))]  # fmt: skip
    unsafe = set(data.draw(st.lists(st.sampled_from(moves), max_size=6))) if moves else set()
    got = select_sequence(stage_S, predicate(unsafe))
    want = _brute_force(stage_S, unsafe)
    assert got.indices == tuple(want[0]) and got.total == want[1]
