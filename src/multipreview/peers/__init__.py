"""Peer controllers from other libraries, behind our ``Controller`` interface (extra ``peers``).

``PinkBarrier`` (pink: collision barriers) and ``MinkAvoid`` (mink: MuJoCo collision
avoidance limits) run in our simulation like our controllers. Install them with
``pip install 'multipreview[peers]'``. :func:`peer_controllers` returns those whose
libraries import; :data:`PEERS` is the same dict, built on first access so that
importing this package (for its settings) costs nothing.
"""

from __future__ import annotations

import importlib
from functools import cache
from typing import TYPE_CHECKING, Any

from multipreview.peers.config import PEER_OPTION_TABLES, MinkConfig, PinkConfig

if TYPE_CHECKING:
    from multipreview.preview.base import Controller

#: controller name -> (module, class) of each peer
_PEER_MODULES = {
    "PinkBarrier": ("multipreview.peers.pink_barrier", "PinkBarrier"),
    "MinkAvoid": ("multipreview.peers.mink_avoid", "MinkAvoid"),
}


@cache
def peer_controllers() -> dict[str, type[Controller]]:
    """The peer controllers whose libraries import, by name (empty without the extra)."""
    found: dict[str, type[Controller]] = {}
    for name, (module, cls) in _PEER_MODULES.items():
        try:
            found[name] = getattr(importlib.import_module(module), cls)
        except ImportError:
            continue
    return found


def missing_peers() -> list[str]:
    """Peer names whose libraries are not installed."""
    return [n for n in _PEER_MODULES if n not in peer_controllers()]


def __getattr__(name: str) -> Any:
    if name == "PEERS":
        return peer_controllers()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "PEERS",
    "PEER_OPTION_TABLES",
    "MinkConfig",
    "PinkConfig",
    "missing_peers",
    "peer_controllers",
]
