"""numba's on-disk cache of the kernels, one directory per version of the kernel sources.

numba checks a cached kernel against its own file only. A kernel compiled with a
function of another file carries that function's code, and numba does not see that
file change (its documentation says so; numba issue 1833): after an edit, or a
``git pull`` that changes ``distance.py`` but not ``amsip.py``, the evaluator would
load the old distances from the cache.

So the kernels are cached in a directory named after a digest of every kernel
source: ``<base>/multipreview-kernels-<digest>``, ``<base>`` being ``NUMBA_CACHE_DIR`` when set,
else ``kernels/__pycache__`` when writable, else ``$XDG_CACHE_HOME/multipreview``
(``~/.cache``). :func:`located` points numba there while the kernel modules are
decorated (numba picks a kernel's cache directory then; ``multipreview.kernels``
imports them all inside it) and puts numba's setting back after. A process that
still runs older sources keeps writing to the older directory, so it can never put
old code where newer sources look. The files of the other ``multipreview-kernels-*`` directories
are removed (their directories stay, so a process still writing there does not
fail), and so are cache files numba wrote straight into ``<base>`` before.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from multipreview.errors import MultipreviewError

_HERE = Path(__file__).resolve().parent

#: numba's cache files: an index per source file and one data file per signature.
CACHE_SUFFIXES = (".nbi", ".nbc")


def sources_digest(folder: Path = _HERE) -> str:
    """SHA-256 over every source file's (``folder/*.py``) name and bytes, in name order."""
    h = hashlib.sha256()
    for path in sorted(folder.glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _config() -> Any:
    """The configuration module of numba (its settings are set at run time: typed Any)."""
    from numba.core import config

    return config


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(path, os.W_OK)


def base_dir(folder: Path = _HERE) -> Path:
    """Where the ``multipreview-kernels-*`` directories go (see the module docstring)."""
    if _config().CACHE_DIR:
        return Path(_config().CACHE_DIR)
    if _writable(folder / "__pycache__"):
        return folder / "__pycache__"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "multipreview"


def remove_other_versions(base: Path, keep: Path) -> int:
    """Remove numba's cache files under ``base`` but those in ``keep``; returns how many.

    The files of every ``base/multipreview-kernels-*`` directory but ``keep``, and those directly
    in ``base``. Directories stay (a process writing there goes on).

    Raises:
        MultipreviewError: a file could not be removed (it names it).
    """
    paths = [p for p in base.iterdir() if p.is_file()] if base.is_dir() else []
    for other in base.glob("multipreview-kernels-*"):
        if other.is_dir() and other != keep:
            paths += [p for p in other.rglob("*") if p.is_file()]
    removed = 0
    for p in paths:
        if p.suffix in CACHE_SUFFIXES:
            try:
                p.unlink(missing_ok=True)
            except OSError as exc:
                msg = f"cannot remove the stale numba cache file {p}: {exc}"
                raise MultipreviewError(msg) from exc
            removed += 1
    return removed


@contextlib.contextmanager
def located(folder: Path = _HERE, base: Path | None = None) -> Iterator[Path]:
    """Point numba at this version's cache directory while the kernels are decorated.

    Args:
        folder: the kernel sources (default: this package's).
        base: the parent of the ``multipreview-kernels-*`` directories (default: :func:`base_dir`).

    Yields:
        ``base/multipreview-kernels-<digest>``, the directory numba caches the kernels in.
    """
    base = base_dir(folder) if base is None else base
    here = base / f"multipreview-kernels-{sources_digest(folder)[:16]}"
    here.mkdir(parents=True, exist_ok=True)
    remove_other_versions(base, here)
    config = _config()
    previous, config.CACHE_DIR = config.CACHE_DIR, str(here)
    try:
        yield here
    finally:
        config.CACHE_DIR = previous
