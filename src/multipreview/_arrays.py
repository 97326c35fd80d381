"""Shared checks for the arrays that enter the public API."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multipreview.errors import ShapeError


def as_vector(x: ArrayLike, size: int, name: str = "q") -> NDArray[np.float64]:
    """Return ``x`` as a finite float vector of length ``size``.

    Raises:
        ShapeError: wrong shape, NaN or inf.
    """
    arr = np.asarray(x, dtype=float)
    if arr.shape != (size,):
        raise ShapeError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr)).tolist()
        raise ShapeError(f"{name} holds NaN or inf at index {bad}: {arr.tolist()}")
    return arr


def as_batch(x: ArrayLike, width: int, name: str = "Q") -> NDArray[np.float64]:
    """Return ``x`` as a finite float array of shape ``(N, width)``; a vector becomes N = 1.

    Raises:
        ShapeError: wrong shape, empty batch, NaN or inf.
    """
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] == 0:
        raise ShapeError(f"{name} must have shape (N, {width}) with N >= 1, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        rows = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))[:5].tolist()
        raise ShapeError(f"{name} holds NaN or inf in rows {rows}")
    return np.ascontiguousarray(arr)


def readonly(x: ArrayLike) -> NDArray[np.float64]:
    """Return a read-only float copy of ``x``."""
    arr = np.array(x, dtype=float)
    arr.flags.writeable = False
    return arr
