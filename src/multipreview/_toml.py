"""Reading the project's TOML files (scenes, scenarios): a shipped name or a path."""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multipreview.errors import MultipreviewError, choices


def read_toml(
    spec: str | os.PathLike[str],
    shipped: dict[str, Path],
    what: str,
    error: type[MultipreviewError],
) -> tuple[dict[str, Any], Path]:
    """Parse ``spec``: a name in ``shipped`` or a file path.

    Args:
        spec: the name or path.
        shipped: the shipped files, by name.
        what: what the file is, for messages ("scene", "scenario").
        error: the exception to raise.

    Returns:
        The parsed table and the file it came from.

    Raises:
        error: unknown name, missing, unreadable or non-UTF-8 file, or bad TOML (the
            message names the file).
    """
    text = os.fspath(spec)
    path = shipped.get(text, Path(text))
    if not path.is_file():
        raise error(f"{what} file not found: {text}; shipped {what}s are: {choices(shipped)}")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error(f"{path}: cannot read the {what} file: {exc.strerror or exc}") from exc
    try:
        return tomllib.loads(raw.decode("utf-8")), path
    except UnicodeDecodeError as exc:
        raise error(
            f"{path}: the {what} file is not UTF-8 text (byte {exc.start}: "
            f"{raw[exc.start : exc.start + 1]!r}); save it as UTF-8"
        ) from exc
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from exc


def check_keys(
    table: Any, allowed: Iterable[str], where: str, error: type[MultipreviewError]
) -> dict[str, Any]:
    """Check that ``table`` is a TOML table holding only ``allowed`` keys.

    Args:
        table: the parsed value.
        allowed: the valid keys.
        where: ``"file: [section]"`` for messages.
        error: the exception to raise.

    Returns:
        The table as a dict.

    Raises:
        error: not a table, or an unknown key (the message lists the valid ones).
    """
    if not isinstance(table, dict):
        raise error(f"{where}: must be a table, got {type(table).__name__} {table!r}")
    valid = sorted(allowed)
    extra = sorted(set(table) - set(valid))
    if extra:
        raise error(f"{where}: unknown key(s) {choices(extra)}; valid keys are: {choices(valid)}")
    return dict(table)


def number(value: Any, where: str, error: type[MultipreviewError]) -> float:
    """A finite real number (not a bool or a string).

    Raises:
        error: anything else; the message names ``where`` and the value.
    """
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise error(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def vector(
    value: Any, size: int, where: str, error: type[MultipreviewError]
) -> NDArray[np.float64]:
    """``size`` finite numbers.

    Raises:
        error: anything else; the message names ``where`` and the value.
    """
    if not isinstance(value, list | tuple) or len(value) != size:
        raise error(f"{where}: expected {size} numbers in a list, got {value!r}")
    return np.array([number(v, f"{where}[{i}]", error) for i, v in enumerate(value)])
