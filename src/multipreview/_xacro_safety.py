"""Untrusted xacro expansion: what the ``xacro`` package would run as code, refused.

A xacro file is code. The ``xacro`` package (2.x) evaluates:

- ``${expr}`` with Python's ``eval``, its builtins removed and names starting with
  ``__`` refused; but the ``python`` namespace exposes ``type`` and ``vars``, and
  ``python.vars(python.type)['_' + '_subclasses_' + '_']`` reaches every class
  (and from there ``os.system``): a shell command without a single ``__`` name;
- ``$(eval expr)`` with Python's ``eval`` and the *full* builtins (``exec``,
  ``open``, ``__import__`` through ``exec``); only the text ``__`` is refused;
- ``$(env NAME)`` / ``$(optenv NAME)``: environment variables, copied into the
  URDF (and from there into run files);
- ``xacro.load_yaml(file)`` and ``<xacro:include filename=...>``: any file.

:func:`untrusted_expansion` patches ``xacro`` while a file is expanded so that:

- every ``${...}`` is parsed first and must be a plain expression (see
  :func:`unsafe_reason`): literals, arithmetic, comparisons, ``a if c else b``,
  subscripts, comprehensions, names of properties and of the ``math`` functions,
  calls only of :data:`SAFE_XACRO_CALLS` / ``math.*`` / ``xacro.arg`` and of a few
  string methods; no ``python``, ``xacro.load_yaml``, ``dotify``, ``lambda``,
  f-string, attribute starting with ``_`` or string holding ``__``;
- ``$(eval ...)``, ``$(env ...)`` and ``$(optenv ...)`` are refused.

Not protected: ``<xacro:include>`` of a local file (it is expanded under the same
rules; its XML becomes part of the URDF); resource exhaustion (``${10**10**9}``,
macros that recurse or blow up); Pinocchio's or Coal's parsers. The patch is
process-wide while it lasts and serialised by a lock (xacro keeps global state
and is not thread-safe anyway).
"""

from __future__ import annotations

import ast
import contextlib
import math
import threading
from collections.abc import Callable, Iterator
from typing import Any

#: Functions an untrusted ``${...}`` may call by bare name (besides ``math``'s).
SAFE_XACRO_CALLS = frozenset(
    {"float", "int", "str", "bool", "len", "min", "max", "round", "abs", "sorted", "range",
     "sum", "all", "any", "list", "tuple", "dict", "set", "zip", "enumerate", "reversed",
     "divmod"}
    | {k for k in vars(math) if not k.startswith("_")}
)  # fmt: skip

_BUILTINS = ", ".join(sorted(k for k in SAFE_XACRO_CALLS if not hasattr(math, k)))

#: ``xacro.<name>`` an untrusted expression may use.
_XACRO_ATTRS = frozenset({"arg", "fatal", "message", "warning", "error", "tokenize"})

#: Methods of values (strings, lists, dicts) an untrusted expression may call.
_SAFE_METHODS = frozenset(
    {"split", "strip", "lstrip", "rstrip", "upper", "lower", "replace", "startswith",
     "endswith", "join", "count", "index", "find", "keys", "values", "items"}
)  # fmt: skip

#: Names refused anywhere in an untrusted expression.
_BANNED_NAMES = frozenset({"python", "load_yaml", "abs_filename", "dotify", "vars", "type"})

_ALLOWED_NODES: tuple[type[ast.AST], ...] = (
    ast.Expression, ast.Constant, ast.Name, ast.Load, ast.Store, ast.Attribute,
    ast.Subscript, ast.Slice, ast.Call, ast.keyword, ast.Starred, ast.BinOp, ast.UnaryOp,
    ast.BoolOp, ast.Compare, ast.IfExp, ast.List, ast.Tuple, ast.Dict, ast.Set,
    ast.ListComp, ast.SetComp, ast.DictComp, ast.GeneratorExp, ast.comprehension,
    ast.operator, ast.unaryop, ast.boolop, ast.cmpop,
)  # fmt: skip

_LOCK = threading.Lock()


class RefusedExpression(Exception):
    """Raised inside xacro for a refused construct; the reason is its message."""


def _attribute_reason(node: ast.Attribute) -> str | None:
    if node.attr.startswith("_"):
        return f"attribute {node.attr!r} (starts with '_')"
    base = node.value
    if isinstance(base, ast.Name) and base.id == "xacro":
        return None if node.attr in _XACRO_ATTRS else f"'xacro.{node.attr}'"
    if isinstance(base, ast.Name) and base.id == "math":
        return None if hasattr(math, node.attr) else f"'math.{node.attr}'"
    if node.attr not in _SAFE_METHODS:
        return f"attribute {node.attr!r} (allowed: {', '.join(sorted(_SAFE_METHODS))})"
    return None


def _node_reason(node: ast.AST, parents: dict[ast.AST, ast.AST]) -> str | None:
    if not isinstance(node, _ALLOWED_NODES):
        return f"{type(node).__name__} (not a plain expression)"
    if isinstance(node, ast.Name):
        if node.id.startswith("_") or node.id in _BANNED_NAMES:
            return f"name {node.id!r}"
        if node.id == "xacro" and not isinstance(parents.get(node), ast.Attribute):
            return "the 'xacro' namespace as a value"
    if isinstance(node, ast.Attribute):
        return _attribute_reason(node)
    if isinstance(node, ast.Constant) and isinstance(node.value, str | bytes):
        text = node.value if isinstance(node.value, str) else node.value.decode("latin-1")
        if "__" in text:
            return f"string {node.value!r} (holds '__')"
    if isinstance(node, ast.Call):
        func = node.func
        if isinstance(func, ast.Name) and func.id not in SAFE_XACRO_CALLS:
            return f"call of {func.id!r} (allowed: math functions, xacro.arg, {_BUILTINS})"
        if not isinstance(func, ast.Name | ast.Attribute):
            return "call of a computed function"
    return None


def unsafe_reason(expr: str) -> str | None:
    """Why the ``${expr}`` is refused in untrusted mode, or None if it may run.

    A syntax error gives None: xacro then reports it as usual.
    """
    try:
        tree = ast.parse(expr.strip(), mode="eval")
    except SyntaxError:
        return None
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    rank = {ast.Name: 0, ast.Call: 2}  # the most specific reason first: a name, a call last
    reasons = [(rank.get(type(n), 1), _node_reason(n, parents)) for n in ast.walk(tree)]
    found = sorted(((k, r) for k, r in reasons if r), key=lambda x: x[0])
    return found[0][1] if found else None


@contextlib.contextmanager
def untrusted_expansion() -> Iterator[list[str]]:
    """Patch ``xacro`` for the duration: refused constructs raise :class:`RefusedExpression`.

    Yields:
        A list that receives the reason of each refusal (xacro wraps the exception
        in its own, so the caller looks here first).
    """
    import xacro
    import xacro.substitution_args as sa

    refusals: list[str] = []
    original = (xacro.safe_eval, sa._eval, sa._env, sa._optenv)

    def guarded_eval(expr: str, globals: Any, locals: Any = None) -> Any:
        reason = unsafe_reason(expr)
        if reason:
            refusals.append(f"'${{{expr.strip()}}}' uses {reason}")
            raise RefusedExpression(refusals[-1])
        return original[0](expr, globals, locals)

    def refuse(what: str) -> Callable[..., Any]:
        def refused(*args: Any, **kwargs: Any) -> Any:
            refusals.append(f"{what} is refused")
            raise RefusedExpression(refusals[-1])

        return refused

    with _LOCK:
        xacro.safe_eval = guarded_eval
        sa._eval = refuse("'$(eval ...)'")
        sa._env = refuse("'$(env ...)'")
        sa._optenv = refuse("'$(optenv ...)'")
        try:
            yield refusals
        finally:
            xacro.safe_eval, sa._eval, sa._env, sa._optenv = original


@contextlib.contextmanager
def trusted_expansion() -> Iterator[list[str]]:
    """Expansion as xacro does it (the lock only): for built-in and trusted files."""
    with _LOCK:
        yield []
