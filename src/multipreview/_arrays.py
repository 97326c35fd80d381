"""Shared checks for the arrays that enter the public API."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multipreview.errors import ShapeError


def _as_float(x: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} must be an array of numbers, got {x!r:.80}: {exc}") from exc


def as_vector(x: ArrayLike, size: int, name: str = "q") -> NDArray[np.float64]:
    """Return ``x`` as a finite float vector of length ``size``.

    Raises:
        ShapeError: not numbers, wrong shape, NaN or inf.
    """
    arr = _as_float(x, name)
    if arr.shape != (size,):
        raise ShapeError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr)).tolist()
        raise ShapeError(f"{name} holds NaN or inf at index {bad}: {arr.tolist()}")
    return arr


def as_batch(x: ArrayLike, width: int, name: str = "Q") -> NDArray[np.float64]:
    """Return ``x`` as a finite float array of shape ``(N, width)``; a vector becomes N = 1.

    Raises:
        ShapeError: not numbers, wrong shape, empty batch, NaN or inf.
    """
    arr = _as_float(x, name)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] == 0:
        raise ShapeError(f"{name} must have shape (N, {width}) with N >= 1, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        rows = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[:5].tolist()
        raise ShapeError(f"{name} holds NaN or inf in rows {rows}")
    return np.ascontiguousarray(arr)


def kernel_array(x: ArrayLike) -> NDArray[np.float64]:
    """Return ``x`` as a contiguous, writeable float64 array: the one array type a kernel sees.

    numba types a read-only array apart from a writeable one, so a read-only ``q`` (a
    control state's, a robot's) would compile each kernel it reaches a second time:
    tens of seconds for the control law or the transition check. A read-only ``x`` is
    copied; any other contiguous float64 array is returned as is.
    """
    arr = np.ascontiguousarray(x, dtype=float)
    return arr if arr.flags.writeable else arr.copy()


def readonly(x: ArrayLike) -> NDArray[np.float64]:
    """Return a read-only float copy of ``x``."""
    arr = np.array(x, dtype=float)
    arr.flags.writeable = False
    return arr
