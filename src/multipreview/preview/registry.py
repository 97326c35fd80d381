"""Every controller a scenario can build: ours, and the peers when the extra is installed.

The peers import :mod:`multipreview.preview.base`, so they are looked up here,
lazily, rather than in ``multipreview.preview`` itself.
"""

from __future__ import annotations

from collections.abc import Sequence

from multipreview.preview.base import Controller


def available_controllers() -> dict[str, type[Controller]]:
    """Our controllers (``CONTROLLERS``, ``VARIANT_CONTROLLERS``) and the importable peers."""
    from multipreview.peers import peer_controllers
    from multipreview.preview import CONTROLLERS, VARIANT_CONTROLLERS

    return {**CONTROLLERS, **VARIANT_CONTROLLERS, **peer_controllers()}


#: Marks a controller variant: ``NAME@table.key=value``, one ``@`` per setting, e.g.
#: ``MultiPreview@preview.blend=mean`` (see :meth:`multipreview.scenario.Scenario.controller`).
VARIANT_MARK = "@"


def split_variant(name: str) -> tuple[str, list[str]]:
    """``"MultiPreview@preview.blend=mean"`` -> ``("MultiPreview", ["preview.blend=mean"])``."""
    base, *settings = name.split(VARIANT_MARK)
    return base, settings


def split_names(text: str) -> list[str]:
    """Comma-separated controller names; commas inside ``[...]`` (a variant's list) kept.

    ``"NoPreview,MultiPreview@preview.weights=[0.2,0.3,0.5]"`` gives two names.
    """
    names, depth, start = [], 0, 0
    for k, ch in enumerate(text):
        depth += (ch == "[") - (ch == "]")
        if ch == "," and depth == 0:
            names.append(text[start:k])
            start = k + 1
    names.append(text[start:])
    return [n.strip() for n in names if n.strip()]


def unknown_controllers(names: Sequence[str]) -> list[str]:
    """The names (variants by their base name) that are no available controller."""
    known = available_controllers()
    return [n for n in names if split_variant(n)[0] not in known]


def missing_hint(names: Sequence[str]) -> str:
    """``"; PinkBarrier needs ... pip install 'multipreview[peers]'"`` for uninstalled peers."""
    from multipreview.peers import missing_peers

    missing = [n for n in names if n in missing_peers()]
    if not missing:
        return ""
    return f"; {', '.join(missing)} needs the peers extra: pip install 'multipreview[peers]'"
