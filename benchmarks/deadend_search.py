"""Search for a Fig. 3 *dead-end* trap for the 4-link planar arm (planar4).

A dead end (paper Fig. 3): a component A of the safe set (cells with S > 0 of the
(J1, J2) map on the arm's own IK branch) holds q(0) and is the best 3 s ahead for a
long time, but dies at t_c, while another component B lives to the end of the path;
A is joined to B by safe configurations only until t_sw, with
t_c - 9 < t_sw < t_c - 3: single preview (3 s ahead) sees A die only after the way to
B has closed, multi preview (9 s ahead) sees it in time.

What the script does, per candidate scene (generated from a fixed seed):

1. own-branch maps (``branch_maps``, as the global reference) at 1 s stages on a
   coarse grid (``--coarse`` deg);
2. components of the safe set per stage (``scipy.ndimage.label``, 8-connectivity;
   the grid spans J1, J2 in [-pi, pi] and, unless ``--no-wrap``, the rows/columns at
   -pi and +pi are joined, which only adds links (the joints cannot cross +-pi):
   conservative for a dead end), linked between consecutive stages when they share
   a safe cell (overlap: a shared cell needs no motion, and motion within a
   component is taken as free, which only adds links; a 1 s stage at vmax = 1 rad/s
   moves at most 57 deg, which overlap may miss: checked by ``plan_global`` in 3);
   a component is *live* if a chain of linked components reaches the last stage;
   the *A line* is every dead component reachable from q(0)'s; its first dead
   components hang on live parents at ``t_sw`` (the last stage where A is still
   joined to a live component); ``t_c`` the first stage with no A component.
   Criterion: ``t_c - 9 < t_sw < t_c - 3``; A better than every live component
   3 s ahead, i.e. best S of A > best S of B at every stage tau in
   [3, t_sw + 3] (for tau <= t_sw, A and B share components; their cells are split
   by geodesic distance within the safe set to A's and B's cells of the next stage,
   propagated back from t_sw + 1);
3. the candidates that pass are re-checked on a fine grid (``--fine`` deg): the same
   criterion must hold, and ``plan_global`` (2 deg, 1 s stages) must complete the
   path (feasible), and, for every stage k from t_sw + 1 to t_c - 1, ``plan_global``
   with stage k's map restricted to A's cells (others set to -inf) must fail to reach
   the end (no way from A to B after t_sw, with the planner's own speed-limited,
   checked moves);
4. for those, the controllers (NoPreview, SinglePreview, MultiPreview) are run once
   each with ``multipreview compare`` (``--controllers-run``); outcomes are only
   recorded, never used to select.

Families (``--family``, documented in :func:`make_scene` and the constants above it):
planar4's target block (face x = 0.9 m) and a path of :data:`PATHS` (planar4's own,
its reverse, or a 20 s one from y = -0.5 to 0.5 m), plus

- ``free``: 1-3 boxes anywhere in front of the arm (the previous hand search, widened);
- ``shelfpost`` (default): a shelf above or below the shoulder (as planar4-trap's,
  which closes the elbow-up side late) and 1-2 small posts anywhere, down to 4 cm
  from the hand path;
- ``corridor``: the lead "shut the elbow switch with a post": a shelf above and a
  post just outside L(t), where straight links 1-2 meet the 0.5 m circle round the
  hand, at a random time; optionally a box below;
- ``bar``: a thin horizontal bar above the shoulder (from the near misses of the
  first two), and optionally one more box;
- ``shelflimit``: a shelf, maybe a post, and random limits of J3 and J4 (planar4's
  xacro arguments ``j3_upper`` etc.), for a death of A that S does not foreshadow;
- ``traplimit``: planar4-trap's shelf jittered, J3's upper limit always (95-130 deg).

Candidates with joint limits are analysed on the own-branch maps of the same scene and
q(0) *without* limits, masked by the limits (:func:`masked`; the limited chart's flood
stops at barred cells and misses pockets of the branch), screened and re-checked alike.
What the controllers did on the 11 traplimit scenes that passed (seed 0, n 400): see
scenarios/planar4-deadend.toml; on 6 of them every preview controller stayed in A and
got out after t_c through configurations whose cells are unsafe, barred or unlinked on
the 1-degree, 1 s maps: a pocket bounded by a limit thins to a sliver the grid does not
resolve, and the criterion's dead end is then an artefact of the maps.

q(0) of a scene is the best safe cell of its own-branch t = 0 map (2 deg), flooded
from planar4's q(0) guess (elbow up, J4 < 0), as planar4's q(0) is that map's optimum.

Usage (about 0.4 s per scene on one core; 1500 scenes take 9-10 min)::

    NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1 python benchmarks/deadend_search.py \
        --family shelfpost --n 1500 --seed 0 [--controllers-run] [--write]
    # one scene's tables (every dead line with a good window):
    python benchmarks/deadend_search.py --family shelfpost --n 878 --only 877 --show

The last printed line is a JSON summary.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from multipreview.distribution import JOINT_LIMIT_CELL, AMSIPMap, amsip_map
from multipreview.preview.global_reference import branch_maps, plan_global, stage_times
from multipreview.scenario import Scenario, ScenarioError, load_scenario

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "out" / "deadend"
EIGHT = np.ones((3, 3), dtype=bool)


# --------------------------------------------------------------------------- structure


def label_safe(S: NDArray[np.float64], wrap: bool) -> tuple[NDArray[np.intp], int]:
    """Components of ``S > 0`` (8-connectivity); with ``wrap``, rows/cols -pi and +pi joined.

    The grid holds both -pi and +pi (the same angle), so wrapping means: the first and
    the last row (column) are one, and 8-neighbours across the seam are joined.
    """
    safe = S > 0
    lab, n = ndimage.label(safe, structure=EIGHT)
    if not wrap or n == 0:
        return lab, n
    parent = list(range(n + 1))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    def join(x: NDArray[np.intp], y: NDArray[np.intp]) -> None:
        for a, b in zip(x, y, strict=True):
            if a and b:
                ra, rb = find(int(a)), find(int(b))
                if ra != rb:
                    parent[ra] = rb

    for first, last in ((lab[0], lab[-1]), (lab[:, 0], lab[:, -1])):
        for shift in (-1, 0, 1):  # last (= first) row's neighbours: the second and the second-last
            join(first, np.roll(last, shift))
    # the row at +pi equals the row at -pi: its neighbours are row 1 and row -2
    for x, y in (
        (lab[1], lab[-1]),
        (lab[0], lab[-2]),
        (lab[:, 1], lab[:, -1]),
        (lab[:, 0], lab[:, -2]),
    ):
        for shift in (-1, 0, 1):
            join(x, np.roll(y, shift))
    roots = np.array([find(i) for i in range(n + 1)])
    uniq, new = np.unique(roots[1:], return_inverse=True)
    remap = np.concatenate([[0], new + 1])
    return remap[lab], int(uniq.size)


@dataclass
class Structure:
    """Components per stage and their links.

    Attributes:
        times: stage times [s].
        labels: per stage, the component label of each cell (0: unsafe).
        n: per stage, the number of components.
        best: per stage, ``(n + 1,)`` best S per component (index 0 unused).
        size: per stage, cells per component.
        links: per stage k < K - 1, the set of (c, d) pairs overlapping k -> k + 1.
        live: per stage, ``(n + 1,)`` bool, a chain reaches the last stage.
        reach: per stage, ``(n + 1,)`` bool, reachable from q(0)'s component.
        c0: q(0)'s component at stage 0 (0: q(0)'s cell is not safe).
    """

    times: NDArray[np.float64]
    labels: list[NDArray[np.intp]]
    n: list[int]
    best: list[NDArray[np.float64]]
    size: list[NDArray[np.intp]]
    links: list[set[tuple[int, int]]]
    live: list[NDArray[np.bool_]]
    reach: list[NDArray[np.bool_]]
    c0: int


def q0_cell(m: AMSIPMap, q0: NDArray[np.float64], red: NDArray[np.intp]) -> tuple[int, int]:
    """The grid cell of q(0)'s redundant joints."""
    return m.cell(q0[red])


def structure(
    maps: list[AMSIPMap], times: NDArray[np.float64], cell0: tuple[int, int], wrap: bool
) -> Structure:
    """Label, link, and mark live and reachable components."""
    labels, ns, best, size = [], [], [], []
    for m in maps:
        lab, n = label_safe(m.S, wrap)
        labels.append(lab)
        ns.append(n)
        b = np.full(n + 1, -np.inf)
        if n:
            b[1:] = ndimage.maximum(m.S, lab, index=np.arange(1, n + 1))
        best.append(b)
        size.append(np.bincount(lab.ravel(), minlength=n + 1))
    links = []
    for k in range(len(maps) - 1):
        both = (labels[k] > 0) & (labels[k + 1] > 0)
        pairs = set(zip(labels[k][both].tolist(), labels[k + 1][both].tolist(), strict=True))
        links.append(pairs)
    K = len(maps)
    live = [np.zeros(n + 1, dtype=bool) for n in ns]
    live[-1][1:] = True
    for k in range(K - 2, -1, -1):
        for c, d in links[k]:
            if live[k + 1][d]:
                live[k][c] = True
    reach = [np.zeros(n + 1, dtype=bool) for n in ns]
    c0 = int(labels[0][cell0])
    if c0:
        reach[0][c0] = True
        for k in range(K - 1):
            for c, d in links[k]:
                if reach[k][c]:
                    reach[k + 1][d] = True
    return Structure(times, labels, ns, best, size, links, live, reach, c0)


def geodesic_split(
    safe: NDArray[np.bool_], seedA: NDArray[np.bool_], seedB: NDArray[np.bool_]
) -> NDArray[np.int8]:
    """Cells of ``safe`` labelled 1 (A) or 2 (B) by the nearer seed set, growing in ``safe``.

    Simultaneous breadth-first growth (8-connectivity); a cell reached by both at
    the same step goes to B. 0: not reached (another component).
    """
    out = np.zeros(safe.shape, dtype=np.int8)
    out[seedB & safe] = 2
    out[seedA & safe & (out == 0)] = 1
    while True:
        grownB = ndimage.binary_dilation(out == 2, EIGHT) & safe & (out == 0)
        grownA = ndimage.binary_dilation(out == 1, EIGHT) & safe & (out == 0) & ~grownB
        if not (grownA.any() or grownB.any()):
            return out
        out[grownB] = 2
        out[grownA] = 1


@dataclass
class Trap:
    """One dead line of a scene and the criterion's numbers.

    Attributes:
        k_sw: index of t_sw, the last stage where A is joined to a live component.
        k_c: index of t_c, the first stage with no A cell (len(times): never).
        t_sw, t_c: those times [s].
        bestA, bestB: per stage, best S of A's and of B's cells (-inf: none).
        cellsA, cellsB: per stage, safe cells of A and of B.
        q0_in_A: q(0)'s cell is on A's side at stage 0.
        better_until: the last stage up to which A is better than B (from stage 0).
        ok_window: t_c - 9 < t_sw < t_c - 3.
        ok_better: A better than B at every stage tau in [3 s, t_sw + 3 s].
        passes: ok_window and ok_better and q0_in_A.
        sides: per stage, each cell's side: 1 A, 2 B, 0 neither.
    """

    k_sw: int
    k_c: int
    t_sw: float
    t_c: float
    bestA: list[float] = field(default_factory=list)
    bestB: list[float] = field(default_factory=list)
    cellsA: list[int] = field(default_factory=list)
    cellsB: list[int] = field(default_factory=list)
    q0_in_A: bool = False
    better_until: float = -1.0
    ok_window: bool = False
    ok_better: bool = False
    passes: bool = False
    sides: list[NDArray[np.int8]] = field(default_factory=list, repr=False)


def dead_lines(st: Structure, maps: list[AMSIPMap], cell0: tuple[int, int]) -> list[Trap]:
    """Every dead line reachable from q(0): its t_sw, t_c, and both sides' best S per stage."""
    K = len(maps)
    traps = []
    if not st.c0:
        return traps
    for k0 in range(1, K):
        parents_live = set()
        for c, d in st.links[k0 - 1]:
            if st.reach[k0 - 1][c] and st.live[k0 - 1][c] and not st.live[k0][d]:
                parents_live.add(d)
        if not parents_live:
            continue
        # group the first-dead components at k0 that share descendants into one line
        groups: list[set[int]] = []
        closures: list[list[set[int]]] = []
        for d in sorted(parents_live):
            clo = [set() for _ in range(K)]
            clo[k0] = {d}
            for k in range(k0, K - 1):
                clo[k + 1] = {e for c, e in st.links[k] if c in clo[k]}
            merged = False
            for g, cl in zip(groups, closures, strict=True):
                if any(cl[k] & clo[k] for k in range(k0, K)):
                    g.add(d)
                    for k in range(K):
                        cl[k] |= clo[k]
                    merged = True
                    break
            if not merged:
                groups.append({d})
                closures.append(clo)
        for clo in closures:
            traps.append(_trap(st, maps, cell0, k0, clo))
    return traps


def _trap(
    st: Structure, maps: list[AMSIPMap], cell0: tuple[int, int], k0: int, clo: list[set[int]]
) -> Trap:
    K = len(maps)
    times = st.times
    k_c = max((k for k in range(K) if clo[k]), default=k0) + 1
    tr = Trap(
        k_sw=k0 - 1,
        k_c=k_c,
        t_sw=float(times[k0 - 1]),
        t_c=float(times[k_c]) if k_c < K else float("inf"),
    )
    sides: list[NDArray[np.int8]] = [np.zeros(st.labels[0].shape, np.int8) for _ in range(K)]
    for k in range(k0, K):
        lab = st.labels[k]
        A = np.isin(lab, list(clo[k])) & (lab > 0)
        liveB = st.live[k] & st.reach[k]
        B = liveB[lab] & (lab > 0)
        sides[k][A] = 1
        sides[k][B] = 2
    for k in range(k0 - 1, -1, -1):
        lab = st.labels[k]
        reach_cells = st.reach[k][lab] & (lab > 0)
        nxt = sides[k + 1]
        sides[k] = geodesic_split(reach_cells, nxt == 1, nxt == 2)
    for k in range(K):
        S = maps[k].S
        a, b = sides[k] == 1, sides[k] == 2
        tr.bestA.append(float(S[a].max()) if a.any() else float("-inf"))
        tr.bestB.append(float(S[b].max()) if b.any() else float("-inf"))
        tr.cellsA.append(int(a.sum()))
        tr.cellsB.append(int(b.sum()))
    tr.sides = sides
    tr.q0_in_A = bool(sides[0][cell0] == 1)
    bu = -1.0
    for k in range(K):
        if tr.bestA[k] > tr.bestB[k]:
            bu = float(times[k])
        else:
            break
    tr.better_until = bu
    tr.ok_window = bool(tr.t_c - 9 < tr.t_sw < tr.t_c - 3) and np.isfinite(tr.t_c)
    tau = [k for k in range(K) if 3.0 - 1e-9 <= times[k] <= tr.t_sw + 3.0 + 1e-9]
    tr.ok_better = bool(tau) and all(tr.bestA[k] > tr.bestB[k] for k in tau)
    tr.passes = tr.ok_window and tr.ok_better and tr.q0_in_A
    return tr


# --------------------------------------------------------------------------- the family

#: Paths of the family: (name, start [m], velocity [m/s], duration [s]). All run on the
#: face x = 0.9 m of planar4's target block (x = 0.9 .. 1.2 m, y = -0.6 .. 0.6 m).
PATHS: dict[str, tuple[list[float], list[float], float]] = {
    "up16": ([0.9, -0.4, 0.0], [0.0, 0.05, 0.0], 16.0),  # planar4's own path
    "down16": ([0.9, 0.4, 0.0], [0.0, -0.05, 0.0], 16.0),  # the same, reversed
    "up20": ([0.9, -0.5, 0.0], [0.0, 0.05, 0.0], 20.0),  # longer: the hand turns 58 deg
}

#: Box centres are drawn in this rectangle [m] (x, y) and sizes in SIZE [m] (full extents);
#: a box is redrawn if it comes within CLEAR_BASE of the base, if it overlaps the
#: target block, or if it comes within CLEAR_PATH of the hand path.
CENTRE_X, CENTRE_Y = (-0.3, 0.85), (-0.85, 0.85)
SIZE = (0.04, 0.45)
CLEAR_BASE, CLEAR_PATH = 0.15, 0.12

TARGET = """[[shapes]]
name = "target"
role = "target"
type = "box"
size = [0.3, 1.2, 0.2]
xyz = [1.05, 0.0, 0.0]
color = [0.55, 0.55, 0.6, 1.0]
"""

#: planar4's q(0) guess (elbow up, J4 < 0); a scene's q(0) is then the best cell of its
#: own-branch t = 0 map flooded from the IK of this guess (as planar4's is that map's optimum).
GUESS_DEG = [-11.0, -53.0, 106.4, -98.9]


def _box_distance(c: NDArray[np.float64], h: NDArray[np.float64], p: NDArray[np.float64]) -> float:
    """Distance from point p to the box of centre c, half extents h (2-D)."""
    d = np.maximum(np.abs(p - c) - h, 0.0)
    return float(np.hypot(*d))


@dataclass
class Candidate:
    """A generated scene: its index, path, boxes ((x, y, sx, sy) [m]) and joint limits.

    ``limits``: planar4 xacro arguments ``j3_upper`` etc. [rad] (empty: -pi, pi).
    """

    index: int
    path: str
    boxes: list[tuple[float, float, float, float]]
    limits: dict[str, float] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """A file stem."""
        return f"planar4-deadend-s{self.index:04d}"


#: Family "shelfpost": one shelf-like box above or below the shoulder (centre x in
#: SHELF_X, |y| in SHELF_Y, sign drawn; sides in SHELF_SIZE) and 1 or 2 posts (centre in
#: POST_X x POST_Y, sides in POST_SIZE), posts only CLEAR_POST from the hand path.
SHELF_X, SHELF_Y, SHELF_SIZE = (0.0, 0.55), (0.12, 0.65), (0.1, 0.45)
POST_X, POST_Y, POST_SIZE = (0.2, 0.86), (-0.7, 0.7), (0.04, 0.14)
CLEAR_POST = 0.04

#: Family "corridor" (the lead: the elbow classes J2 < 0 and J2 > 0 join only through
#: straight links 1-2 pointing at L(t), the lower crossing of |P2| = 0.8 m with
#: |P2 - hand| = 0.5 m, about 30 deg below the hand's direction, the upper crossing
#: putting the wrist in the target block): an up path (up16 or up20), a shelf above
#: (SHELF_*, y > 0) to close the elbow-up side late, a post just outside L(t) (polar
#: radius in CORR_R, angle that of L(t) at a time uniform in CORR_T, sides in
#: POST_SIZE, CLEAR_POST from the path) to shut the switch from about that time, and
#: with probability 0.5 a third box below the shoulder (FLOOR_*) that may lower the
#: elbow-down side.
CORR_R, CORR_T = (0.78, 1.0), (3.0, 13.0)
FLOOR_X, FLOOR_Y, FLOOR_SIZE = (0.0, 0.6), (-0.75, -0.15), (0.05, 0.35)

#: Family "bar" (from the two near misses of the first runs, free #399 and shelfpost
#: #877: a thin horizontal bar above the base-to-hand line): a bar from x = BAR_X0 to
#: BAR_X1, at height BAR_Y, thickness BAR_T, and with probability 0.5 one more box of
#: the "free" ranges. Use it with ``--paths up16,up20``.
BAR_X0, BAR_X1, BAR_Y, BAR_T = (0.0, 0.4), (0.55, 0.8), (0.05, 0.45), (0.03, 0.12)

#: Family "shelflimit" (idea: a death of A that S does not foreshadow; S knows no joint
#: limit, so a limit that sweeps over A's cells cuts them while their S is still high): a
#: shelf as in "shelfpost" (SHELF_*, above or below), with probability POST_P one post
#: (POST_*), and limits of the free joints J3, J4 (planar4's xacro arguments; J1, J2
#: keep -pi, pi so the map's grid and its wrap stay as they are): each of J3's upper,
#: J3's lower, J4's lower and J4's upper limit is drawn with the probability and from the
#: range [deg] of LIMIT_DRAWS, redrawn until every joint's range is >= LIMIT_MIN_RANGE.
POST_P = 0.3
LIMIT_DRAWS: dict[str, tuple[float, float, float]] = {
    "j3_upper": (0.7, -30.0, 150.0),
    "j3_lower": (0.5, -150.0, 30.0),
    "j4_lower": (0.5, -170.0, -40.0),
    "j4_upper": (0.5, -120.0, -5.0),
}
LIMIT_MIN_RANGE = 20.0

#: Family "traplimit" (narrowed from a probe: masking the unlimited own-branch maps of
#: planar4-trap's shelf and of planar4's post by 3,551 draws of LIMIT_DRAWS, the
#: criterion passed 8 times, all with the shelf, a path up, and J3's upper limit in
#: 104-122 deg, where elbow-up's best cells are, J3 107-123 deg): planar4-trap's shelf
#: (centre TRAP_SHELF[:2], sides TRAP_SHELF[2:]) with each number moved by up to
#: TRAP_JITTER [m], J3's upper limit always, uniform in TRAP_J3_UPPER [deg], the other
#: three limits as in LIMIT_DRAWS. Use it with ``--paths up16,up20``.
TRAP_SHELF, TRAP_JITTER = (0.25, 0.4, 0.3, 0.45), 0.05
TRAP_J3_UPPER = (95.0, 130.0)

FAMILIES = ("free", "shelfpost", "corridor", "bar", "shelflimit", "traplimit")


def draw_limits(
    rng: np.random.Generator, draws: dict[str, tuple[float, float, float]] = LIMIT_DRAWS
) -> dict[str, float]:
    """Joint limits [rad], rounded to 0.1 deg: ``draws`` maps a limit to (probability, range)."""
    while True:
        lim = {}
        for name, (p, lo, hi) in draws.items():
            if rng.uniform() < p:
                lim[name] = round(float(rng.uniform(lo, hi)), 1)
        rng_ok = all(
            lim.get(f"j{j}_upper", 180.0) - lim.get(f"j{j}_lower", -180.0) >= LIMIT_MIN_RANGE
            for j in (3, 4)
        )
        if rng_ok:
            return {k: round(float(np.radians(v)), 6) for k, v in lim.items()}


def lower_crossing(h: NDArray[np.float64]) -> float:
    """Angle [rad] of L: the lower crossing of |P2| = 0.8 and |P2 - h| = 0.5 (2-D hand h)."""
    d = float(np.hypot(*h))
    g = np.arccos(np.clip((0.8**2 + d * d - 0.5**2) / (2 * 0.8 * d), -1.0, 1.0))
    return float(np.arctan2(h[1], h[0]) - g)


def _draw_box(
    rng: np.random.Generator,
    hand: NDArray[np.float64],
    cx: tuple[float, float],
    cy: tuple[float, float],
    size: tuple[float, float],
    clear_path: float,
    signed_y: bool = False,
) -> tuple[float, float, float, float]:
    """One box (x, y, sx, sy) [m], redrawn until clear of the base, the target and the path."""
    while True:
        y = rng.uniform(*cy)
        if signed_y:
            y *= rng.choice([-1.0, 1.0])
        c = np.array([rng.uniform(*cx), y])
        s = np.array([rng.uniform(*size), rng.uniform(*size)])
        h = s / 2
        if _box_distance(c, h, np.zeros(2)) < CLEAR_BASE:
            continue
        if c[0] + h[0] > 0.9 and abs(c[1]) - h[1] < 0.6:
            continue  # overlaps the target block
        if min(_box_distance(c, h, p) for p in hand) < clear_path:
            continue
        return (
            round(float(c[0]), 3),
            round(float(c[1]), 3),
            round(float(s[0]), 3),
            round(float(s[1]), 3),
        )


def _rounded(c: NDArray[np.float64], size: NDArray[np.float64]) -> tuple[float, ...]:
    """A box ``(x, y, sx, sy)`` [m], to the millimetre."""
    return tuple(round(float(v), 3) for v in (c[0], c[1], size[0], size[1]))


def _corridor_boxes(
    rng: np.random.Generator, hand: NDArray[np.float64], line: tuple[Any, Any, float]
) -> list[Any]:
    """``corridor``: a shelf, a post just outside L(t) at a random t, maybe a floor box."""
    start, vel, dur = line
    boxes = [_draw_box(rng, hand, SHELF_X, (0.12, 0.65), SHELF_SIZE, CLEAR_PATH)]
    while True:  # redraw until clear of the base, the target and the path
        t = rng.uniform(*CORR_T)
        h = np.array(start[:2]) + min(t, dur) * np.array(vel[:2])
        a, r = lower_crossing(h), rng.uniform(*CORR_R)
        c = np.array([r * np.cos(a), r * np.sin(a)])
        sz = np.array([rng.uniform(*POST_SIZE), rng.uniform(*POST_SIZE)])
        hs = sz / 2
        if (
            _box_distance(c, hs, np.zeros(2)) >= CLEAR_BASE
            and c[0] + hs[0] < 0.9
            and min(_box_distance(c, hs, p) for p in hand) >= CLEAR_POST
        ):
            break
    boxes.append(_rounded(c, sz))
    if rng.uniform() < 0.5:
        boxes.append(_draw_box(rng, hand, FLOOR_X, FLOOR_Y, FLOOR_SIZE, CLEAR_PATH))
    return boxes


def _bar_boxes(rng: np.random.Generator, hand: NDArray[np.float64]) -> list[Any]:
    """``bar``: a thin bar above the shoulder, maybe one more box."""
    while True:
        x0, x1 = rng.uniform(*BAR_X0), rng.uniform(*BAR_X1)
        y, th = rng.uniform(*BAR_Y), rng.uniform(*BAR_T)
        c, hs = np.array([(x0 + x1) / 2, y]), np.array([(x1 - x0) / 2, th / 2])
        if (
            _box_distance(c, hs, np.zeros(2)) >= CLEAR_BASE
            and min(_box_distance(c, hs, p) for p in hand) >= CLEAR_PATH
        ):
            break
    boxes: list[Any] = [_rounded(c, np.array([2 * hs[0], th]))]
    if rng.uniform() < 0.5:
        boxes.append(_draw_box(rng, hand, CENTRE_X, CENTRE_Y, SIZE, CLEAR_PATH))
    return boxes


def make_scene(
    rng: np.random.Generator, index: int, paths: list[str], family: str = "free"
) -> Candidate:
    """One candidate of the family.

    The path is drawn uniformly from ``paths`` (keys of :data:`PATHS`). Then

    - ``free``: 1, 2 or 3 boxes (probabilities 0.2, 0.5, 0.3), each with centre uniform
      in CENTRE_X x CENTRE_Y and side lengths uniform in SIZE, clear of the base by
      CLEAR_BASE and of the path by CLEAR_PATH;
    - ``shelfpost``: a shelf (SHELF_*; clear of the path by CLEAR_PATH) and 1 or 2
      posts (probabilities 0.6, 0.4; POST_*, clear of the path by CLEAR_POST);
    - ``corridor``: see :data:`CORR_R` (use it with ``--paths up16,up20``);
    - ``bar``: see :data:`BAR_X0`;
    - ``shelflimit``: see :data:`POST_P`;
    - ``traplimit``: see :data:`TRAP_SHELF`.

    Boxes are not rotated, 0.2 m thick (the planar links are at z = 0), never overlap
    the target block, and are redrawn until they satisfy the clearances.
    """
    path = paths[int(rng.integers(len(paths)))]
    start, vel, dur = PATHS[path]
    hand = np.array(start[:2]) + np.linspace(0, dur, 41)[:, None] * np.array(vel[:2])
    if family == "free":
        nbox = int(rng.choice([1, 2, 3], p=[0.2, 0.5, 0.3]))
        boxes = [_draw_box(rng, hand, CENTRE_X, CENTRE_Y, SIZE, CLEAR_PATH) for _ in range(nbox)]
    elif family == "shelfpost":
        boxes = [_draw_box(rng, hand, SHELF_X, SHELF_Y, SHELF_SIZE, CLEAR_PATH, signed_y=True)]
        npost = int(rng.choice([1, 2], p=[0.6, 0.4]))
        boxes += [_draw_box(rng, hand, POST_X, POST_Y, POST_SIZE, CLEAR_POST) for _ in range(npost)]
    elif family == "corridor":
        boxes = _corridor_boxes(rng, hand, PATHS[path])
    elif family == "bar":
        boxes = _bar_boxes(rng, hand)
    elif family == "shelflimit":
        boxes = [_draw_box(rng, hand, SHELF_X, SHELF_Y, SHELF_SIZE, CLEAR_PATH, signed_y=True)]
        if rng.uniform() < POST_P:
            boxes.append(_draw_box(rng, hand, POST_X, POST_Y, POST_SIZE, CLEAR_POST))
        return Candidate(index, path, boxes, draw_limits(rng))
    elif family == "traplimit":
        c = [round(v + float(rng.uniform(-TRAP_JITTER, TRAP_JITTER)), 3) for v in TRAP_SHELF]
        draws = {**LIMIT_DRAWS, "j3_upper": (1.0, *TRAP_J3_UPPER)}
        return Candidate(index, path, [(c[0], c[1], c[2], c[3])], draw_limits(rng, draws))
    else:
        raise ValueError(f"unknown family {family!r}; families are {FAMILIES}")
    return Candidate(index, path, boxes)


def scene_text(cand: Candidate, header: str = "") -> str:
    """The scene TOML of a candidate."""
    lines = [
        header,
        f'name = "{cand.name}"',
        f'description = "Planar arm dead-end candidate {cand.index} of deadend_search.py"',
        "safety_distance = 0.08",
        "",
        TARGET,
    ]
    for i, (x, y, sx, sy) in enumerate(cand.boxes):
        lines += [
            "[[shapes]]",
            f'name = "box{i + 1}"',
            'type = "box"',
            f"size = [{sx}, {sy}, 0.2]",
            f"xyz = [{x}, {y}, 0.0]",
            "color = [0.8, 0.3, 0.25, 1.0]",
            "",
        ]
    return "\n".join(lines)


def scenario_text(
    cand: Candidate, guess_deg: list[float], scene_file: str, header: str = ""
) -> str:
    """The scenario TOML of a candidate."""
    start, vel, dur = PATHS[cand.path]
    g = ", ".join(f"{v:.3f}" for v in guess_deg)
    return "\n".join(
        [
            header,
            f'name = "{cand.name}"',
            f'description = "Planar arm dead-end candidate {cand.index} '
            '(benchmarks/deadend_search.py)"',
            "",
            "[robot]",
            'model = "planar4"',
            *(
                ["args = { " + ", ".join(f"{k} = {v}" for k, v in cand.limits.items()) + " }"]
                if cand.limits
                else []
            ),
            "",
            "[task]",
            'axes = "x y"',
            'redundant = ["J1", "J2"]',
            f"initial_guess_deg = [{g}]",
            "",
            "[path]",
            f"start = {start}",
            f"velocity = {vel}",
            f"duration = {dur}",
            "",
            "[scene]",
            f'file = "{scene_file}"',
            "",
        ]
    )


def build(cand: Candidate, workdir: Path, step: float) -> tuple[Scenario, list[float]]:
    """Write the candidate's files in ``workdir`` and load it, with q(0) the t = 0 optimum.

    q(0) is the best safe cell of the own-branch t = 0 map (grid ``step``) flooded
    from planar4's guess (clipped to 1 deg inside the candidate's joint limits); with no
    safe cell, the guess itself.

    Raises:
        ScenarioError: the guess does not lead to the t = 0 target (an infeasible start).
    """
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / f"{cand.name}.scene.toml").write_text(scene_text(cand), encoding="utf-8")
    scen_path = workdir / f"{cand.name}.toml"
    lo = [np.degrees(cand.limits.get(f"j{j}_lower", -np.pi)) + 1.0 for j in range(1, 5)]
    hi = [np.degrees(cand.limits.get(f"j{j}_upper", np.pi)) - 1.0 for j in range(1, 5)]
    guess = [float(np.clip(g, a, b)) for g, a, b in zip(GUESS_DEG, lo, hi, strict=True)]
    scen_path.write_text(scenario_text(cand, guess, f"{cand.name}.scene.toml"), "utf-8")
    scen = load_scenario(scen_path)
    f = scen.field()
    m0 = branch_maps(f, scen.path, np.array([0.0]), scen.initial_configuration, step)[0]
    if np.isfinite(m0.S).any() and m0.S.max() > 0:
        a, b = np.unravel_index(int(np.argmax(m0.S)), m0.S.shape)
        guess = [float(v) for v in np.degrees(m0.Q[a, b])]
        scen_path.write_text(scenario_text(cand, guess, f"{cand.name}.scene.toml"), "utf-8")
        scen = load_scenario(scen_path)
    return scen, guess


def free_twin(cand: Candidate, guess: list[float], workdir: Path) -> Scenario | None:
    """The candidate without its joint limits, with the same q(0) guess (None: no limits)."""
    if not cand.limits:
        return None
    free = Candidate(cand.index, cand.path, cand.boxes)
    path = workdir / f"{cand.name}-free.toml"
    path.write_text(scenario_text(free, guess, f"{cand.name}.scene.toml"), "utf-8")
    return load_scenario(path)


# --------------------------------------------------------------------------- checks


@dataclass
class Analysis:
    """The structure of one scene on one grid and its dead lines."""

    maps: list[AMSIPMap]
    st: Structure
    traps: list[Trap]
    cell0: tuple[int, int]
    split: bool  # some dead line with at least MIN_SPLIT cells at a stage


#: A dead line counts as a split (for the statistics) if it has this many cells at a stage.
MIN_SPLIT = 3


#: :func:`helper_starts` adds up to this many safe cells, spread over the helper's safe set.
SPREAD = 24


#: :func:`helper_starts` also takes up to this many cells of every safe component.
PER_COMPONENT = 4


def helper_starts(h: AMSIPMap) -> list[NDArray[np.float64]]:
    """Flood starts from a helper map: its safe cells on the arm's branch (J4 < 0).

    The best cell and up to :data:`PER_COMPONENT` - 1 more (spread) of every safe
    component, and up to :data:`SPREAD` more, evenly spread over the safe cells (a joint
    limit can cut a component into pieces that one flood, which stops at barred cells,
    does not cross).
    """
    safe = (h.S > 0) & (h.Q[..., 3] < 0)
    lab, n = ndimage.label(safe, structure=EIGHT)
    cells = []
    for c in range(1, n + 1):
        mine = np.argwhere(lab == c)
        cells.append(mine[int(np.argmax(h.S[lab == c]))])
        cells += list(mine[:: max(1, len(mine) // (PER_COMPONENT - 1))][: PER_COMPONENT - 1])
    every = np.argwhere(safe)
    if every.size:
        cells += list(every[:: max(1, len(every) // SPREAD)])
    return [np.array(h.Q[a, b]) for a, b in cells]


def robust_branch_maps(
    scen: Scenario, times: NDArray[np.float64], step: float, helpers: list[AMSIPMap] | None
) -> list[AMSIPMap]:
    """Own-branch maps that do not lose the branch.

    Flooded as ``branch_maps`` does, and also from :func:`helper_starts` of
    ``helpers[k]`` (the coarse maps of the same stages, if given) and of the previous
    stage's map of this flood (without it, a pocket of A that the coarse map misses and
    whose cells are not among the previous stage's 10 best was lost: on traplimit #71 the
    1-deg maps had no A cell from 12 s while a flood from the arm's own configuration
    found 36 safe cells at 12 s and 25 at 13 s, joined to B at 14 s).

    ``branch_maps`` floods each stage from the previous stage's best cells; where none
    of them converges at the new target it floods from a configuration of the old one,
    and on the fine grid whole stages came out empty (no cell) while the coarse map of
    the same stage had safe cells: the flood had lost the branch, not the scene. With
    joint limits on J3, J4 it loses it on the screening grid too: when the previous
    stage's best cells (all in one basin) cross a limit, none converges.
    """
    f = scen.field()
    red = f.redundant_index
    q0 = scen.initial_configuration
    seeds = q0[None, :]
    maps: list[AMSIPMap] = []
    for k, t in enumerate(times):
        target = scen.path.target(float(t))
        sol = f.configurations(seeds[:, red], target, seeds)
        ok = np.flatnonzero(sol.converged)
        starts = [sol.Q[ok[0]]] if ok.size else []
        if helpers is not None:
            starts += helper_starts(helpers[k])
        if maps:
            starts += helper_starts(maps[-1])
        if not starts:
            starts = [seeds[0]]
        m = amsip_map(f, target, step=step, starts=starts)
        maps.append(m)
        if np.isfinite(m.S).any():
            flat = np.argsort(-m.S, axis=None)[:10]
            cells = np.stack(np.unravel_index(flat, m.S.shape), axis=1)
            cells = cells[np.isfinite(m.S[cells[:, 0], cells[:, 1]])]
            seeds = np.ascontiguousarray(m.Q[cells[:, 0], cells[:, 1]])
    return maps


def masked(maps: list[AMSIPMap], scen: Scenario) -> list[AMSIPMap]:
    """Maps with S = -inf (cause joint limit) where a cell is outside ``scen``'s limits."""
    lo, hi = scen.robot.lower, scen.robot.upper
    out = []
    for m in maps:
        bad = np.isfinite(m.S) & np.any((m.Q < lo) | (m.Q > hi), axis=-1)
        out.append(
            m._replace(
                S=np.where(bad, -np.inf, m.S),
                cause=np.where(bad, np.int8(JOINT_LIMIT_CELL), m.cause).astype(np.int8),
            )
        )
    return out


def analyse(
    scen: Scenario,
    step_deg: float,
    wrap: bool,
    helpers: list[AMSIPMap] | None = None,
    robust: bool = False,
    free: Scenario | None = None,
) -> Analysis:
    """Own-branch maps at 1 s stages, their components and dead lines.

    With ``helpers`` (coarse maps of the same stages) or ``robust``,
    :func:`robust_branch_maps` (helped by the previous stage without helpers). With
    ``free`` (the same scene and q(0) without ``scen``'s joint limits), the maps are
    ``free``'s, :func:`masked` by ``scen``'s limits: a flood of the limited chart stops
    at barred cells and misses pockets of the branch (on traplimit #71 the limited
    1-deg maps had no A cell at 13 s where a flood from the arm's own configuration
    found 25), the flood without limits covers the whole branch, and the mask is exact
    where J4's upper limit is < 0 (one configuration of the branch per cell).
    """
    f = scen.field()
    q0 = scen.initial_configuration
    times = stage_times(scen.duration, 1.0)
    if free is not None:
        maps = masked(robust_branch_maps(free, times, np.radians(step_deg), helpers), scen)
    elif helpers is None and not robust:
        maps = branch_maps(f, scen.path, times, q0, np.radians(step_deg))
    else:
        maps = robust_branch_maps(scen, times, np.radians(step_deg), helpers)
    cell0 = q0_cell(maps[0], q0, f.redundant_index)
    st = structure(maps, times, cell0, wrap)
    traps = dead_lines(st, maps, cell0)
    split = any(max(tr.cellsA[tr.k_sw + 1 :], default=0) >= MIN_SPLIT for tr in traps)
    return Analysis(maps, st, traps, cell0, split)


def restricted_plan(scen: Scenario, maps: list[AMSIPMap], st: Structure, tr: Trap, k: int) -> bool:
    """plan_global with stage k's map kept only on A's cells: does it still complete?"""
    f = scen.field()
    lab = st.labels[k]
    # A's cells at stage k: the dead line's components (dead, reachable)
    A = (lab > 0) & ~st.live[k][lab] & st.reach[k][lab]
    mm = list(maps)
    m = maps[k]
    mm[k] = m._replace(S=np.where(A, m.S, -np.inf))
    gp = plan_global(f, scen.path, scen.initial_configuration, maps=mm)
    return bool(gp.complete)


def trap_table(tr: Trap, times: NDArray[np.float64]) -> list[str]:
    """Per-stage rows: t, best S of A and B, cells of each."""
    rows = ["   t    best A (cells)    best B (cells)"]
    for k, t in enumerate(times):
        a = "   none" if not np.isfinite(tr.bestA[k]) else f"{tr.bestA[k]:7.4f}"
        b = "   none" if not np.isfinite(tr.bestB[k]) else f"{tr.bestB[k]:7.4f}"
        rows.append(f"  {t:4.1f}  {a} ({tr.cellsA[k]:5d})  {b} ({tr.cellsB[k]:5d})")
    return rows


def trap_summary(tr: Trap) -> dict[str, Any]:
    """JSON-able numbers of a dead line."""
    fin = lambda v: round(v, 4) if np.isfinite(v) else None  # noqa: E731
    return {
        "t_sw": tr.t_sw,
        "t_c": fin(tr.t_c),
        "q0_in_A": tr.q0_in_A,
        "better_until": tr.better_until,
        "ok_window": tr.ok_window,
        "ok_better": tr.ok_better,
        "passes": tr.passes,
        "bestA": [fin(v) for v in tr.bestA],
        "bestB": [fin(v) for v in tr.bestB],
        "cellsA": tr.cellsA,
        "cellsB": tr.cellsB,
    }


def _plain(o: Any) -> Any:
    """JSON fallback for numpy scalars and arrays."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON-able: {type(o).__name__}")


def run_controllers(scen_path: Path, out: Path, controllers: str) -> dict[str, Any]:
    """``multipreview compare`` once, one worker; who completes (from summary.json)."""
    cmd = [
        str(Path(sys.executable).parent / "multipreview"),
        "compare",
        str(scen_path),
        "--out",
        str(out),
        "--controllers",
        controllers,
        "--no-maps",
        "--quiet",
        "--workers",
        "1",
    ]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    res: dict[str, Any] = {
        "returncode": proc.returncode,
        "seconds": round(time.perf_counter() - t0, 1),
    }
    summ = out / "summary.json"
    if summ.is_file():
        res["summary"] = json.loads(summ.read_text(encoding="utf-8"))
    else:
        res["stderr"] = proc.stderr[-2000:]
    return res


def verify(
    scen: Scenario,
    fine: float,
    wrap: bool,
    coarse: list[AMSIPMap],
    free: Scenario | None = None,
) -> dict[str, Any]:
    """Step 3: the criterion on the fine grid, plan_global, and no way from A after t_sw.

    The fine maps are :func:`robust_branch_maps` (helped by the coarse ones); plan_global
    is run on them, and also on ``plan_global``'s own one-start ``branch_maps`` (the
    GlobalReference controller's before 2026-12-15; it now floods from 20 starts),
    reported as ``plan_default_*``. With ``free``, the maps are
    ``free``'s masked by ``scen``'s limits (see :func:`analyse`).
    """
    gp0 = plan_global(scen.field(), scen.path, scen.initial_configuration)
    an = analyse(scen, fine, wrap, helpers=coarse, free=free)
    res: dict[str, Any] = {
        "fine_traps": [trap_summary(t) for t in an.traps if t.passes],
        "plan_default_complete": bool(gp0.complete),
        "plan_default_end": float(gp0.times[-1]),
    }
    passing = [t for t in an.traps if t.passes]
    gp = (
        plan_global(scen.field(), scen.path, scen.initial_configuration, maps=an.maps)
        if an.st.c0
        else None
    )
    res["plan_complete"] = bool(gp is not None and gp.complete)
    res["plan_end"] = float(gp.times[-1]) if gp is not None else None
    res["plan_minS"] = float(gp.S.min()) if gp is not None else None
    res["fine_ok"] = bool(passing)
    res["no_way_from_A"] = None
    if passing and res["plan_complete"]:
        tr = passing[0]
        ks = list(range(tr.k_sw + 1, min(tr.k_c, len(an.maps))))
        res["no_way_from_A"] = not any(restricted_plan(scen, an.maps, an.st, tr, k) for k in ks)
        res["table"] = trap_table(tr, an.st.times)
        # the plan's side per stage: A (dead line) or B (live) or '-' (joined: before the split)
        side = []
        for k, (a, b) in enumerate(gp.cells):
            c = an.st.labels[k][a, b]
            side.append("B" if an.st.live[k][c] else "A")
        res["plan_sides"] = "".join(side)
    res["passes"] = bool(res["fine_ok"] and res["plan_complete"] and res["no_way_from_A"])
    return res


def _arguments(argv: list[str] | None) -> argparse.Namespace:
    """The command line."""
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("--n", type=int, default=400, help="candidate scenes")
    p.add_argument("--seed", type=int, default=0, help="generator seed")
    p.add_argument(
        "--paths", default="up16,down16,up20", help=f"paths of the family, of {list(PATHS)}"
    )
    p.add_argument("--family", default="shelfpost", choices=FAMILIES, help="scene family")
    p.add_argument("--coarse", type=float, default=4.0, help="screening grid [deg]")
    p.add_argument("--fine", type=float, default=2.0, help="verification grid [deg]")
    p.add_argument("--no-wrap", action="store_true", help="do not join J1, J2 = -pi and +pi")
    p.add_argument(
        "--controllers-run", action="store_true", help="run the controllers on passing scenes"
    )
    p.add_argument("--controllers", default="NoPreview,SinglePreview,MultiPreview")
    p.add_argument("--out", type=Path, default=OUT, help="scratch folder")
    p.add_argument(
        "--write",
        action="store_true",
        help="write passing candidates to scenes/ and scenarios/ (planar4-deadend-*)",
    )
    p.add_argument("--only", type=int, nargs="*", help="only these candidate indices")
    p.add_argument(
        "--show", action="store_true", help="print the table of every dead line with a good window"
    )
    return p.parse_args(argv)


def _tally(stats: dict[str, Any], an: Any, i: int, show: bool, label: str) -> None:
    """Count candidate i's structure into ``stats`` (and print its good windows)."""
    if an.st.live[0][an.st.c0]:
        stats["live_start"] += 1
    if an.split:
        stats["with_split"] += 1
        for tr in an.traps:
            if max(tr.cellsA[tr.k_sw + 1 :], default=0) >= MIN_SPLIT and np.isfinite(tr.t_c):
                gap = f"{tr.t_c - tr.t_sw:.0f}"
                stats["gap_hist"][gap] = stats["gap_hist"].get(gap, 0) + 1
    big = [tr for tr in an.traps if max(tr.cellsA[tr.k_sw + 1 :], default=0) >= MIN_SPLIT]
    if any(tr.ok_window for tr in big):
        stats["window_ok"].append(i)
    if any(tr.ok_window and tr.q0_in_A for tr in big):
        stats["window_q0_ok"].append(i)
    if any(tr.ok_better for tr in big):
        stats["better_ok"].append(i)
    for tr in big if show else []:
        if tr.ok_window:
            print(
                f"[{i}] {label} t_sw {tr.t_sw} t_c {tr.t_c} q0 in A "
                f"{tr.q0_in_A} A better until {tr.better_until}"
            )
            print("\n".join(trap_table(tr, an.st.times)))


def _on_pass(args: argparse.Namespace, cand: Any, rec: dict[str, Any], work: Path) -> None:
    """A verified candidate: print its table, write it (``--write``), run the controllers."""
    ver, i = rec["verify"], rec["index"]
    for row in ver["table"]:
        print("    " + row)
    print(f"    plan sides {ver['plan_sides']}")
    scen_file = work / f"{cand.name}.toml"
    if args.write:
        hdr = (
            f"# Dead-end candidate {i} of benchmarks/deadend_search.py --seed {args.seed}"
            f" (path {cand.path}); see that script for the criterion.\n"
        )
        (ROOT / "scenes" / f"{cand.name}.toml").write_text(scene_text(cand, hdr), "utf-8")
        scen_file = ROOT / "scenarios" / f"{cand.name}.toml"
        scen_file.write_text(scenario_text(cand, rec["guess"], cand.name, hdr), "utf-8")
    if args.controllers_run:
        rec["controllers"] = run_controllers(
            scen_file, work / f"{cand.name}-compare", args.controllers
        )
        summ = rec["controllers"].get("summary")
        text = json.dumps(summ if summ else rec["controllers"], default=_plain)
        print(f"    controllers: {text[:2000]}", flush=True)


def _candidate(
    args: argparse.Namespace, i: int, cand: Any, work: Path, stats: dict[str, Any]
) -> dict[str, Any] | None:
    """Screen candidate i, verify it if it passes; its record (None if it did not pass)."""
    wrap = not args.no_wrap
    stats["scenes"] += 1
    try:
        scen, guess = build(cand, work, np.radians(2.0))
    except ScenarioError:
        stats["infeasible_start"] += 1
        return None
    free = free_twin(cand, guess, work)
    an = analyse(scen, args.coarse, wrap, robust=bool(cand.limits), free=free)
    if not an.st.c0:
        stats["infeasible_start"] += 1
        return None
    _tally(stats, an, i, args.show, f"{cand.path} {cand.boxes}")
    passing = [tr for tr in an.traps if tr.passes]
    if not passing:
        return None
    stats["coarse_pass"] += 1
    tr = passing[0]
    print(f"[{i}] {cand.path} boxes {cand.boxes} limits {cand.limits}: coarse pass "
          f"t_sw {tr.t_sw} t_c {tr.t_c}", flush=True)  # fmt: skip
    ver = verify(scen, args.fine, wrap, an.maps, free)
    rec = {"index": i, "name": cand.name, "path": cand.path, "boxes": cand.boxes,
           "limits_deg": {k: round(float(np.degrees(v)), 1) for k, v in cand.limits.items()},
           "q0_deg": [round(v, 3) for v in guess], "coarse": trap_summary(tr),
           "verify": ver}  # fmt: skip
    print(f"    fine ok {ver['fine_ok']}, plan complete {ver['plan_complete']} "
          f"(end {ver['plan_end']}; default maps: end {ver['plan_default_end']}), "
          f"no way from A after t_sw {ver['no_way_from_A']}", flush=True)  # fmt: skip
    if ver["passes"]:
        stats["fine_pass"] += 1
        _on_pass(args, cand, {**rec, "guess": guess}, work)
    return rec


def main(argv: list[str] | None = None) -> int:
    """Generate, screen, verify, optionally run the controllers; print; last line JSON."""
    args = _arguments(argv)
    paths = args.paths.split(",")
    rng = np.random.default_rng(args.seed)
    work = args.out / f"{args.family}-seed{args.seed}"
    t_start = time.perf_counter()
    stats: dict[str, Any] = {"scenes": 0, "infeasible_start": 0, "live_start": 0,
                             "with_split": 0, "coarse_pass": 0, "fine_pass": 0, "gap_hist": {},
                             "window_ok": [], "window_q0_ok": [], "better_ok": []}  # fmt: skip
    found: list[dict[str, Any]] = []
    for i in range(args.n):
        cand = make_scene(rng, i, paths, args.family)  # every draw, so indices keep scenes
        if args.only and i not in args.only:
            continue
        if i % 100 == 0:
            print(f"  ... {i} scenes, {time.perf_counter() - t_start:.0f} s; window ok "
                  f"{len(stats['window_ok'])}, coarse pass {stats['coarse_pass']}",
                  flush=True)  # fmt: skip
        rec = _candidate(args, i, cand, work, stats)
        if rec is not None:
            found.append(rec)
    stats["seconds"] = round(time.perf_counter() - t_start, 1)
    (args.out / f"{args.family}-seed{args.seed}-found.json").write_text(
        json.dumps(found, indent=1, default=_plain), "utf-8"
    )
    summary = {"family": args.family, "seed": args.seed, "n": args.n, "paths": paths,
               "wrap": not args.no_wrap, **stats,
               "passing": [f["name"] for f in found if f["verify"]["passes"]]}  # fmt: skip
    print(json.dumps(summary, default=_plain))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
