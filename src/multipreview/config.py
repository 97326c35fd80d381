"""Validated settings dataclasses and reading them from TOML tables.

Every settings dataclass of the toolkit (``GAConfig``, ``Gains``, ``PreviewConfig``,
``SimulationConfig``, ...) checks its fields with :func:`check_fields` (types from
the defaults, finite numbers) and its own ranges; :func:`from_table` builds one
from a scenario's table, so that an unknown key or a bad value is an error naming
the file, the table and the key, never a silent default.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, TypeVar

from multipreview.errors import MultipreviewError, choices


class ConfigError(MultipreviewError):
    """A settings value has the wrong type or is out of its range."""


T = TypeVar("T")


def _kind(default: Any) -> str:
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, float):
        return "float"
    if isinstance(default, str):
        return "str"
    return "any"


def _check(name: str, kind: str, value: Any, owner: str) -> None:
    where = f"{owner}.{name}"
    if kind == "bool" and not isinstance(value, bool):
        raise ConfigError(f"{where}: expected true or false, got {value!r}")
    if kind == "int" and (isinstance(value, bool) or not isinstance(value, int)):
        raise ConfigError(f"{where}: expected an integer, got {value!r}")
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    if kind == "str" and not isinstance(value, str):
        raise ConfigError(f"{where}: expected a string, got {value!r}")


def check_fields(obj: Any) -> None:
    """Check each field of a dataclass instance against the type of its default.

    Numbers must be finite; an int field takes no bool or float; a float field takes
    an int (converted). Call it first in ``__post_init__``.

    Raises:
        ConfigError: naming the class, the field and the value.
    """
    owner = type(obj).__name__
    for f in dataclasses.fields(obj):
        if f.default is dataclasses.MISSING:
            continue
        kind = _kind(f.default)
        value = getattr(obj, f.name)
        _check(f.name, kind, value, owner)
        if kind == "float":
            object.__setattr__(obj, f.name, float(value))


def require(ok: bool, owner: Any, name: str, expected: str, value: Any) -> None:
    """Raise a :class:`ConfigError` ``"Owner.name: must be EXPECTED, got VALUE"`` unless ``ok``."""
    if not ok:
        raise ConfigError(f"{type(owner).__name__}.{name}: must be {expected}, got {value!r}")


def from_table(cls: type[T], table: Any, where: str, **fixed: Any) -> T:
    """Build the settings dataclass ``cls`` from a TOML table.

    Args:
        cls: a settings dataclass.
        table: the parsed table (a mapping of field names to values).
        where: ``"file: [section]"`` for messages.
        fixed: values that override the table (not settable from the file).

    Raises:
        ConfigError: not a table, an unknown key (the valid ones listed), or an
            invalid value (the message names ``where`` and the key).
    """
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where}: must be a table, got {table!r}")
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    settable = [n for n in names if n not in fixed]
    extra = sorted(set(table) - set(settable))
    if extra:
        raise ConfigError(
            f"{where}: unknown key(s) {choices(extra)}; valid keys are: {choices(settable)}"
        )
    values = {k: (tuple(v) if isinstance(v, list) else v) for k, v in table.items()}
    try:
        return cls(**values, **fixed)
    except MultipreviewError as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    except (TypeError, ValueError) as exc:  # a value of the wrong kind deep in a check
        raise ConfigError(f"{where}: a value of the wrong kind in {dict(table)!r}: {exc}") from exc
