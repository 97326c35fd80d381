"""numba's cache of the kernels: a directory per version of the sources (kernels/cache.py).

numba checks a cached kernel against its own file only, so a kernel that calls a
changed function of another file would load stale code; the digest's directory
guards that, also against a process still running the old sources.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from multipreview.errors import MultipreviewError
from multipreview.kernels import cache
from multipreview.kernels.clearing import clearing, clearing_kernel


def test_the_kernels_are_cached_in_the_sources_version_directory():
    Z = np.random.default_rng(0).random((6, 2))
    clearing(Z, np.arange(6.0), 0.1, 1)  # compiled or loaded: numba's index is there
    here = cache.base_dir() / f"multipreview-kernels-{cache.sources_digest()[:16]}"
    assert Path(clearing_kernel.stats.cache_path).is_relative_to(here)
    assert any(here.rglob("clearing.clearing_kernel-*.nbi"))


def test_other_versions_files_go_and_this_versions_and_other_files_stay(tmp_path):
    keep, old = tmp_path / "multipreview-kernels-new", tmp_path / "multipreview-kernels-old"
    files = [keep / "a" / "f.nbi", old / "a" / "f.nbi", old / "a" / "f.1.nbc",
             tmp_path / "legacy.nbi", tmp_path / "m.pyc",
             tmp_path / "other_x" / "g.nbi"]  # fmt: skip
    for f in files:
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text("x")
    assert cache.remove_other_versions(tmp_path, keep) == 3
    assert [f.exists() for f in files] == [True, False, False, False, True, True]
    assert old.is_dir()  # a process still writing there goes on


def test_a_cache_file_that_cannot_go_is_an_error_naming_it(tmp_path, monkeypatch):
    (tmp_path / "legacy.nbi").write_text("x")

    def refuse(self: Path, missing_ok: bool = False) -> None:
        raise PermissionError("read-only")

    monkeypatch.setattr(Path, "unlink", refuse)
    with pytest.raises(MultipreviewError, match=r"legacy\.nbi"):
        cache.remove_other_versions(tmp_path, tmp_path / "multipreview-kernels-x")


def test_numba_s_setting_is_restored_after_the_kernels(tmp_path):
    from numba.core import config

    before = config.CACHE_DIR
    with cache.located(tmp_path, tmp_path / "c") as here:
        assert config.CACHE_DIR == str(here) and here.parent == tmp_path / "c"
    assert config.CACHE_DIR == before


CALLEE = "from numba import njit\n\n@njit(cache=True)\ndef f():\n    return {}\n"
CALLER = (
    "from numba import njit\nfrom pkg.a import f\n\n@njit(cache=True)\ndef g():\n    return f()\n"
)
GUARDED = """
from pathlib import Path
from multipreview.kernels.cache import located
with located(Path(__file__).parent, Path(__file__).parent / "__pycache__"):
    from pkg import a, b
"""


def _package(root: Path, guarded: bool) -> Path:
    """``pkg``: ``g`` (b.py) calls ``f`` (a.py); guarded, its modules are cached by version."""
    pkg = root / "pkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(textwrap.dedent(GUARDED) if guarded else "")
    (pkg / "a.py").write_text(CALLEE.format(1))
    (pkg / "b.py").write_text(CALLER)
    return pkg


def _python(root: Path, code: str, **kw: object) -> subprocess.Popen[str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}  # in the tree
    cmd = [sys.executable, "-c", code]
    return subprocess.Popen(cmd, cwd=root, env=env, text=True, stdout=subprocess.PIPE, **kw)  # type: ignore[call-overload]


def _g(root: Path) -> str:
    out, _ = _python(root, "from pkg.b import g; print(g())").communicate(timeout=300)
    return out.strip()


@pytest.mark.parametrize("guarded", [False, True])
def test_an_edited_callee_in_another_file_is_compiled_again(tmp_path, guarded):
    """a.py changes; numba alone keeps g's cached old f, the version's directory does not."""
    pkg = _package(tmp_path, guarded)
    assert _g(tmp_path) == "1"
    (pkg / "a.py").write_text(CALLEE.format(2))
    assert _g(tmp_path) == ("2" if guarded else "1")  # unguarded: numba's stale g


def test_a_process_on_the_old_sources_cannot_give_the_new_ones_stale_code(tmp_path):
    """A process that imported a.py's f = 1 compiles and caches g after a.py became
    f = 2 and a newer process cached its g: the newer sources still load their own g
    (with one directory for both, the old process's g replaced the newer one's)."""
    pkg = _package(tmp_path, guarded=True)
    code = "import pkg.b, sys; print('ready', flush=True); sys.stdin.readline(); print(pkg.b.g())"
    old = _python(tmp_path, code, stdin=subprocess.PIPE)
    assert old.stdout is not None and old.stdout.readline().strip() == "ready"
    (pkg / "a.py").write_text(CALLEE.format(2))
    assert _g(tmp_path) == "2"
    out, _ = old.communicate("go\n", timeout=300)
    assert out.strip() == "1"  # its f is the one it imported
    assert _g(tmp_path) == "2"
