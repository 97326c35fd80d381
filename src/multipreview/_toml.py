"""Reading the project's TOML files (scenes, scenarios): a shipped name or a path."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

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
        error: unknown name, missing file, or bad TOML (the message names the file).
    """
    text = os.fspath(spec)
    path = shipped.get(text, Path(text))
    if not path.is_file():
        raise error(f"{what} file not found: {text}; shipped {what}s are: {choices(shipped)}")
    try:
        return tomllib.loads(path.read_text()), path
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from exc
