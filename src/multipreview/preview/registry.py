"""Every controller a scenario can build: ours, and the peers when the extra is installed.

The peers import :mod:`multipreview.preview.base`, so they are looked up here,
lazily, rather than in ``multipreview.preview`` itself.
"""

from __future__ import annotations

from collections.abc import Sequence

from multipreview.preview.base import Controller


def available_controllers() -> dict[str, type[Controller]]:
    """Our controllers (:data:`multipreview.preview.CONTROLLERS`) and the importable peers."""
    from multipreview.peers import peer_controllers
    from multipreview.preview import CONTROLLERS

    return {**CONTROLLERS, **peer_controllers()}


def missing_hint(names: Sequence[str]) -> str:
    """``"; PinkBarrier needs ... pip install 'multipreview[peers]'"`` for uninstalled peers."""
    from multipreview.peers import missing_peers

    missing = [n for n in names if n in missing_peers()]
    if not missing:
        return ""
    return f"; {', '.join(missing)} needs the peers extra: pip install 'multipreview[peers]'"
