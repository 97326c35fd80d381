"""numba's on-disk cache of the kernels, one directory per version of the kernel sources.

numba checks a cached kernel against its own file only. A kernel compiled with a
function of another file carries that function's code, and numba does not see that
file change (its documentation says so; numba issue 1833): after an edit, or a
``git pull`` that changes ``distance.py`` but not ``amsip.py``, the evaluator would
load the old distances from the cache.

So the kernels are cached in a directory named after a digest of every kernel
source, ``<base>/multipreview-kernels-<digest>``: :func:`located` points numba
there while the kernel modules are decorated (numba picks a kernel's cache
directory then; ``multipreview.kernels`` imports every module of the package inside
it) and puts numba's setting back after. ``<base>`` is the first writable of
``NUMBA_CACHE_DIR``, ``kernels/__pycache__``, ``$XDG_CACHE_HOME/multipreview``
(``~/.cache``) and the temporary directory. A process that still runs older sources
keeps writing to the older directory, so it can never put old code where newer
sources look. This checkout's files in the other versions' directories, and in
numba's own layout from before, are removed when they can be (their directories
stay, so a process still writing there does not fail); another checkout sharing the
base keeps its own.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

_HERE = Path(os.path.abspath(__file__)).parent  # as numba names the sources (not resolved)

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


def base_dir(folder: Path = _HERE) -> Path | None:
    """Where the ``multipreview-kernels-*`` directories go (None: nowhere writable).

    The first writable of ``NUMBA_CACHE_DIR``, ``folder/__pycache__``,
    ``$XDG_CACHE_HOME/multipreview`` (``~/.cache``) and the temporary directory's.
    """
    xdg = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    bases = [Path(_config().CACHE_DIR)] if _config().CACHE_DIR else []
    bases += [folder / "__pycache__", xdg / "multipreview"]
    bases.append(Path(tempfile.gettempdir()) / "multipreview")
    return next((b for b in bases if _writable(b)), None)


def checkout_subdir(folder: Path = _HERE) -> str:
    """The subdirectory numba gives ``folder``'s kernels in a cache directory.

    One per checkout (a hash of the folder's path): two checkouts that share a base
    neither share nor remove each other's files.
    """
    from numba.core.caching import UserProvidedCacheLocator

    return str(UserProvidedCacheLocator.get_suitable_cache_subpath(str(folder / "_.py")))


def remove_other_versions(base: Path, keep: Path, folder: Path = _HERE) -> int:
    """Remove this checkout's numba cache files under ``base`` but those in ``keep``.

    They are the files of ``base/multipreview-kernels-*/<checkout_subdir>`` but
    ``keep``'s, and those of numba's own layout before the versions (``base`` itself
    for ``folder/__pycache__``, else ``base/<checkout_subdir>``). Directories stay (a
    process writing there goes on). Best effort: a file that cannot go stays (it only
    takes space; no version but its own reads it). Returns how many went.
    """
    sub = checkout_subdir(folder)
    dirs = [base if base == folder / "__pycache__" else base / sub]
    dirs += [d / sub for d in base.glob("multipreview-kernels-*") if d != keep]
    removed = 0
    for d in dirs:
        for p in d.glob("*") if d.is_dir() else ():
            if p.suffix in CACHE_SUFFIXES and p.is_file():
                with contextlib.suppress(OSError):
                    p.unlink()
                    removed += 1
    return removed


@contextlib.contextmanager
def located(folder: Path = _HERE, base: Path | None = None) -> Iterator[Path | None]:
    """Point numba at this version's cache directory while the kernels are decorated.

    numba reads its setting once per process for everything decorated meanwhile: a
    function another thread decorates during this block is cached there too.

    Args:
        folder: the kernel sources (default: this package's).
        base: the parent of the ``multipreview-kernels-*`` directories (default: :func:`base_dir`).

    Yields:
        ``base/multipreview-kernels-<digest>``, the directory numba caches the kernels
        in; None when no base is writable (numba's setting is then left as it is, and
        numba caches nothing it cannot write).
    """
    base = base_dir(folder) if base is None else base
    if base is None:
        yield None
        return
    here = base / f"multipreview-kernels-{sources_digest(folder)[:16]}"
    here.mkdir(parents=True, exist_ok=True)
    remove_other_versions(base, here, folder)
    config = _config()
    previous, config.CACHE_DIR = config.CACHE_DIR, str(here)
    try:
        yield here
    finally:
        config.CACHE_DIR = previous
