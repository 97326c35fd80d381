"""numba's cache of the kernels is dropped when a kernel source changes (kernels/cache.py).

numba keys a cached kernel on its own file only, so a kernel that calls a changed
function of another file would load stale code; the package's digest guards that.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

from multipreview.kernels import cache
from multipreview.kernels.clearing import clearing


def test_the_cache_directory_is_where_numba_caches_the_kernels():
    Z = np.random.default_rng(0).random((6, 2))
    clearing(Z, np.arange(6.0), 0.1, 1)  # compiled or loaded: numba's index is there
    where = cache.cache_dir()
    assert where is not None and any(where.glob("clearing.*.nbi"))
    assert (where / cache.STAMP).read_text().strip() == cache.sources_digest()


def _files(tmp: Path) -> list[Path]:
    names = ["amsip.f-1.py311.nbi", "amsip.f-1.py311.1.nbc", "other.txt"]
    for n in names:
        (tmp / n).write_text("x")
    return [tmp / n for n in names]


def test_a_cache_of_other_sources_is_removed_and_one_of_these_kept(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    (src / "a.py").write_text("x = 1\n")
    nbi, nbc, other = _files(tmp_path)
    assert cache.refresh(tmp_path, src)  # no stamp: sources unknown
    assert not nbi.exists() and not nbc.exists() and other.exists()
    nbi, nbc, other = _files(tmp_path)
    assert not cache.refresh(tmp_path, src) and nbi.exists() and nbc.exists()
    (src / "a.py").write_text("x = 2\n")  # same size: a time stamp and size would not see it
    assert cache.refresh(tmp_path, src) and not nbi.exists() and not nbc.exists()
    assert (tmp_path / cache.STAMP).read_text().strip() == cache.sources_digest(src)


CALLEE = "from numba import njit\n\n@njit(cache=True)\ndef f():\n    return {}\n"
CALLER = """
from numba import njit
from pkg.a import f

@njit(cache=True)
def g():
    return f()
"""


def _run(root: Path) -> str:
    code = "from pkg.b import g; print(g())"
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}  # in the tree
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                         text=True, check=True, timeout=300, env=env)  # fmt: skip
    return out.stdout.strip()


def _package(root: Path, guarded: bool) -> Path:
    pkg = root / "pkg"
    pkg.mkdir(parents=True)
    init = "from pathlib import Path\nfrom multipreview.kernels.cache import refresh\n"
    here = "Path(__file__).parent"
    init += f"refresh({here} / '__pycache__', {here})\n" if guarded else ""
    (pkg / "__init__.py").write_text(init)
    (pkg / "a.py").write_text(CALLEE.format(1))
    (pkg / "b.py").write_text(textwrap.dedent(CALLER))
    return pkg


def test_an_edited_callee_in_another_file_is_compiled_again(tmp_path):
    """g (b.py) calls f (a.py); a.py changes. numba alone keeps g's cached old f;
    with the digest the caches go and g returns the new f."""
    for guarded, after in ((False, "1"), (True, "2")):
        root = tmp_path / str(guarded)
        pkg = _package(root, guarded)
        assert _run(root) == "1"
        (pkg / "a.py").write_text(CALLEE.format(2))
        assert _run(root) == after, "numba's own cache: stale g" if not guarded else ""
