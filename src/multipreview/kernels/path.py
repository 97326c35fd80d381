"""A hand path as arrays, and its position at a time, compiled (``HandPath.position``).

:meth:`multipreview.path.HandPath.table` gives the table of a path whose orientation
is constant: a :class:`~multipreview.path.LinePath` (one line at its velocity), or a
:class:`~multipreview.path.SegmentPath` of lines and arcs with no turning segment.
:func:`path_point` computes what the path's ``position`` computes, operation for
operation, so the two agree bit for bit (a test holds them so; an arc's ``cos`` and
``sin`` are libm's on both sides, not numpy's SIMD ones, which depend on the CPU).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from multipreview.kernels import NO_NRT

#: Segment kinds of a :class:`PathTable`.
LINE, ARC = 0, 1


class PathTable(NamedTuple):
    """A constant-orientation hand path as arrays (S segments).

    Attributes:
        velocity_line: the path is ``start + clip(t) * velocity`` (a ``LinePath``);
            the segment arrays are then unused.
        start: ``(3,)`` the position at t = 0 [m].
        velocity: ``(3,)`` [m/s] (a ``LinePath``'s).
        duration: [s].
        speed: path length / duration [m/s] (segments).
        bounds: ``(S + 1,)`` arc length at each segment's start, then the total [m].
        kind: ``(S,)`` :data:`LINE` or :data:`ARC`.
        origin: ``(S, 3)`` a line's start, an arc's centre [m].
        delta: ``(S, 3)`` a line's end minus its start; an arc's start minus its centre [m].
        cross: ``(S, 3)`` an arc's axis cross ``delta`` [m] (unused for a line).
        angle: ``(S,)`` an arc's signed angle [rad] (0 for a line).
        rotation: ``(3, 3)`` the hand orientation (world from hand).
    """

    velocity_line: bool
    start: NDArray[np.float64]
    velocity: NDArray[np.float64]
    duration: float
    speed: float
    bounds: NDArray[np.float64]
    kind: NDArray[np.int64]
    origin: NDArray[np.float64]
    delta: NDArray[np.float64]
    cross: NDArray[np.float64]
    angle: NDArray[np.float64]
    rotation: NDArray[np.float64]


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def _segment_at(pt, s):
    """Segment index and fraction in it at arc length ``s`` (``SegmentPath._locate``)."""
    last = pt.kind.shape[0] - 1
    i = -1
    for b in range(pt.bounds.shape[0]):  # searchsorted(side="right") - 1
        if pt.bounds[b] <= s:
            i = b
    i = min(max(i, 0), last)
    length = max(pt.bounds[i + 1] - pt.bounds[i], 1e-300)
    return i, min(max((s - pt.bounds[i]) / length, 0.0), 1.0)


@njit(cache=True, nogil=True, error_model="numpy", **NO_NRT)
def path_point(pt, t, out):
    """Write the hand position at t [s] into ``out (3,)`` [m] (held at the ends)."""
    tt = min(max(t, 0.0), pt.duration)
    if pt.velocity_line:
        for j in range(3):
            out[j] = pt.start[j] + tt * pt.velocity[j]
        return
    i, u = _segment_at(pt, tt * pt.speed)
    if pt.kind[i] == LINE:
        for j in range(3):
            out[j] = pt.origin[i, j] + u * pt.delta[i, j]
        return
    a = pt.angle[i] * u
    c, s = np.cos(a), np.sin(a)
    for j in range(3):
        out[j] = pt.origin[i, j] + c * pt.delta[i, j] + s * pt.cross[i, j]
