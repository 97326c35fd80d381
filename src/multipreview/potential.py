"""The potential space around the object (paper Sec. 6, Figs. 7, 9, 11).

Formulation Sec. 3: a link at signed distance d from the object has potential
``phi(d) = 0`` for ``d >= d_s`` and ``phi(d) = -1000 ((d_s - d) / d_s)^2`` inside
the safety distance ``d_s``; ``phi = -1000`` at contact, below -1000 is a
collision. A configuration's potential is its worst link's, ``Phi = min_i phi_i``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multipreview.errors import ShapeError

#: Potential at contact; below it a link penetrates the object.
CONTACT_POTENTIAL = -1000.0


def link_potential(d: ArrayLike, safety_distance: float) -> NDArray[np.float64]:
    """``phi(d)`` for signed distances ``d`` [m], any shape; same shape out."""
    if not safety_distance > 0.0:
        raise ShapeError(f"safety distance d_s must be > 0 [m], got {safety_distance}")
    gap = (
        safety_distance - np.minimum(np.asarray(d, dtype=float), safety_distance)
    ) / safety_distance
    return np.asarray(CONTACT_POTENTIAL * gap * gap + 0.0)  # + 0.0: no negative zero


def configuration_potential(phi: ArrayLike) -> NDArray[np.float64]:
    """``Phi = min_i phi_i`` over the links (last axis): ``(N, L) -> (N,)``."""
    return np.asarray(np.min(np.asarray(phi, dtype=float), axis=-1))


def potential_factor(d_min: ArrayLike, safety_distance: float) -> NDArray[np.float64]:
    """``1 + Phi / 1000`` from the worst link's distance ``d_min`` [m].

    Written as ``(d / d_s) (2 - d / d_s)`` for ``d < d_s`` (1 beyond), which equals
    ``1 + phi(d) / 1000`` but keeps the sign of ``d`` exactly: S < 0 on every
    penetration, however shallow, where ``1 + phi / 1000`` would round to 0.
    """
    x = np.minimum(np.asarray(d_min, dtype=float), safety_distance) / safety_distance
    return np.asarray(x * (2.0 - x))


def evaluation_value(amsi: ArrayLike, factor: ArrayLike) -> NDArray[np.float64]:
    """AMSIP ``S = AMSI * (1 + Phi / 1000)`` (formulation Sec. 3, the paper's ``1S``).

    Args:
        amsi: AMSI values.
        factor: ``1 + Phi / 1000``, from :func:`potential_factor`.
    """
    return np.asarray(np.asarray(amsi) * np.asarray(factor))
