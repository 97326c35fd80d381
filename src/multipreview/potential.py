"""The potential space around the object (paper Sec. 6, Figs. 7, 9, 11).

Formulation Sec. 3: a link at signed distance d from the object has potential
``phi(d) = 0`` for ``d >= d_s`` and ``phi(d) = -1000 ((d_s - d) / d_s)^2`` inside
the safety distance ``d_s``; ``phi = -1000`` at contact, below -1000 is a
collision. A configuration's potential is its worst link's, ``Phi = min_i phi_i``.

Non-finite distances: Coal's EPA sometimes fails on a deep penetration (of a
cylinder, for one) and returns ``-DBL_MAX``. Every distance entering the
potential, and every distance Coal returns to the evaluator, is therefore
clamped by :func:`clamp_distance`: a penetration deeper than
:data:`MAX_PENETRATION` (or a NaN, which only a failed computation gives) counts
as a penetration of exactly ``MAX_PENETRATION``. S is then finite (and < 0) for
every configuration inside the joint limits; ``+inf`` (a link with no collision
shape) stays and means "far".
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multipreview.errors import ShapeError

#: Potential at contact; below it a link penetrates the object.
CONTACT_POTENTIAL = -1000.0

#: Deepest penetration [m] a distance reports: ``d < -MAX_PENETRATION``, ``-inf`` and NaN
#: become ``-MAX_PENETRATION`` (Coal returns -1.8e308 when its EPA fails).
MAX_PENETRATION = 1.0


def clamp_distance(d: ArrayLike) -> NDArray[np.float64]:
    """Signed distances [m] with NaN and penetrations beyond :data:`MAX_PENETRATION` clamped.

    ``+inf`` (no shape) is kept; the result is never NaN and never below
    ``-MAX_PENETRATION``.
    """
    try:
        arr = np.asarray(d, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"distances must be numbers [m], got {d!r:.80}: {exc}") from exc
    return np.asarray(np.where(np.isnan(arr), -MAX_PENETRATION, np.maximum(arr, -MAX_PENETRATION)))


def _check_safety_distance(safety_distance: float) -> float:
    if isinstance(safety_distance, bool) or not isinstance(
        safety_distance, int | float | np.number
    ):
        raise ShapeError(f"safety distance d_s must be a number [m], got {safety_distance!r}")
    value = float(safety_distance)
    if not (np.isfinite(value) and value > 0.0):
        raise ShapeError(f"safety distance d_s must be > 0 and finite [m], got {safety_distance}")
    return value


def link_potential(d: ArrayLike, safety_distance: float) -> NDArray[np.float64]:
    """``phi(d)`` for signed distances ``d`` [m], any shape; same shape out.

    ``d`` is clamped by :func:`clamp_distance` first, so phi is finite.

    Raises:
        ShapeError: ``d_s`` not finite and > 0.
    """
    d_s = _check_safety_distance(safety_distance)
    gap = (d_s - np.minimum(clamp_distance(d), d_s)) / d_s
    return np.asarray(CONTACT_POTENTIAL * gap * gap + 0.0)  # + 0.0: no negative zero


def configuration_potential(phi: ArrayLike) -> NDArray[np.float64]:
    """``Phi = min_i phi_i`` over the links (last axis): ``(N, L) -> (N,)``."""
    return np.asarray(np.min(np.asarray(phi, dtype=float), axis=-1))


def potential_factor(d_min: ArrayLike, safety_distance: float) -> NDArray[np.float64]:
    """``1 + Phi / 1000`` from the worst link's distance ``d_min`` [m].

    Written as ``(d / d_s) (2 - d / d_s)`` for ``d < d_s`` (1 beyond), which equals
    ``1 + phi(d) / 1000`` but keeps the sign of ``d`` exactly: S < 0 on every
    penetration, however shallow, where ``1 + phi / 1000`` would round to 0.
    ``d_min`` is clamped by :func:`clamp_distance` first, so the factor is finite.

    Raises:
        ShapeError: ``d_s`` not finite and > 0.
    """
    d_s = _check_safety_distance(safety_distance)
    x = np.minimum(clamp_distance(d_min), d_s) / d_s
    return np.asarray(x * (2.0 - x))


def evaluation_value(amsi: ArrayLike, factor: ArrayLike) -> NDArray[np.float64]:
    """AMSIP ``S = AMSI * (1 + Phi / 1000)`` (formulation Sec. 3, the paper's ``1S``).

    Args:
        amsi: AMSI values.
        factor: ``1 + Phi / 1000``, from :func:`potential_factor`.
    """
    return np.asarray(np.asarray(amsi) * np.asarray(factor))
