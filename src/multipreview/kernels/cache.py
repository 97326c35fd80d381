"""numba's on-disk cache of the kernels, dropped whole when any kernel source changes.

numba keys a cached kernel on its own file's time stamp and size only. A kernel
compiled with a function from another file carries that function's code, and numba
does not see that file change (its documentation says so; numba issue 1833): after
an edit, or a ``git pull`` that changes ``distance.py`` but not ``amsip.py``, the
evaluator would load the old distances from the cache. So the package keeps a
digest of every kernel source beside numba's cache files; when the digest differs,
the kernels' cache files (``*.nbi``, ``*.nbc``) are removed before any kernel is
loaded, and the kernels compile again.
"""

from __future__ import annotations

import contextlib
import hashlib
from pathlib import Path

#: The file, in the kernels' numba cache directory, that holds the sources' digest.
STAMP = "multipreview-kernels.sha256"

_HERE = Path(__file__).resolve().parent


def _probe() -> None:
    """A function of this package: numba's cache locator is asked where it caches it."""


def cache_dir() -> Path | None:
    """The directory numba caches this package's kernels in (None: numba caches nothing).

    numba picks it per source directory (``__pycache__`` beside the sources, a
    ``NUMBA_CACHE_DIR``, or a per-user directory when the sources are read-only); the
    locator numba would use is asked for it.
    """
    from numba.core.caching import CompileResultCacheImpl  # what a kernel's cache uses

    try:
        impl = CompileResultCacheImpl(_probe)
    except RuntimeError:  # no locator: numba cannot cache here
        return None
    return Path(impl.locator.get_cache_path())


def sources_digest(folder: Path = _HERE) -> str:
    """SHA-256 over every source file's (``folder/*.py``) name and bytes, in name order."""
    h = hashlib.sha256()
    for path in sorted(folder.glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def refresh(directory: Path | None = None, folder: Path = _HERE) -> bool:
    """Remove the kernels' cache files if the sources changed since they were written.

    Args:
        directory: the cache directory (default: :func:`cache_dir`).
        folder: the sources (default: this package's kernels).

    Returns:
        True when cache files were removed (the stamp was missing or differed).
    """
    directory = cache_dir() if directory is None else directory
    if directory is None:
        return False
    digest, stamp = sources_digest(folder), directory / STAMP
    try:
        if stamp.read_text().strip() == digest:
            return False
    except OSError:
        pass  # no stamp yet: files there (if any) are of unknown sources
    removed = False
    for path in [*directory.glob("*.nbi"), *directory.glob("*.nbc")]:
        path.unlink(missing_ok=True)
        removed = True
    with contextlib.suppress(OSError):  # read-only: numba then caches nothing either
        stamp.write_text(digest + "\n")
    return removed
