"""numba's cache of the kernels: a directory per version of the sources (kernels/cache.py).

numba checks a cached kernel against its own file only, so a kernel that calls a
changed function of another file would load stale code; the digest's directory
guards that, also against a process still running the old sources.
"""

from __future__ import annotations

import importlib
import os
import pkgutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from numba.core.dispatcher import Dispatcher

import multipreview.kernels as K
from multipreview.kernels import cache
from multipreview.kernels.clearing import clearing


def _version(base: Path, folder: Path = Path(cache.__file__).parent) -> Path:
    return base / f"multipreview-kernels-{cache.sources_digest(folder)[:16]}"


def test_every_kernel_is_cached_in_the_sources_version_directory():
    """Every cached dispatcher of every kernel module (all imported by the package)."""
    base = cache.base_dir()
    assert base is not None
    here = _version(base) / cache.checkout_subdir()
    kernels = [
        (f"{m.name}.{k}", d)
        for m in pkgutil.iter_modules(K.__path__)
        for k, d in vars(importlib.import_module(f"multipreview.kernels.{m.name}")).items()
        if isinstance(d, Dispatcher) and d.stats.cache_path is not None
    ]
    assert len(kernels) > 100
    assert [n for n, d in kernels if Path(d.stats.cache_path) != here] == []
    Z = np.random.default_rng(0).random((6, 2))
    clearing(Z, np.arange(6.0), 0.1, 1)  # compiled or loaded: numba's index is there
    assert any(here.glob("clearing.clearing_kernel-*.nbi"))


def test_other_versions_files_of_this_checkout_go_and_the_rest_stays(tmp_path):
    folder, base = tmp_path / "src", tmp_path / "base"
    folder.mkdir()
    sub, keep = cache.checkout_subdir(folder), base / "multipreview-kernels-new"
    old = base / "multipreview-kernels-old"
    files = [keep / sub / "f.nbi", old / sub / "f.nbi", old / sub / "f.1.nbc",
             base / sub / "legacy.nbi", old / "kernels_another_checkout" / "f.nbi",
             old / sub / "f.pyc", base / "other_project" / "g.nbi"]  # fmt: skip
    for f in files:
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text("x")
    assert cache.remove_other_versions(base, keep, folder) == 3
    assert [f.exists() for f in files] == [True, False, False, False, True, True, True]
    assert (old / sub).is_dir()  # a process still writing there goes on


def test_in_the_source_tree_numba_s_old_files_beside_the_sources_go(tmp_path):
    folder = tmp_path / "src"
    (folder / "__pycache__").mkdir(parents=True)
    legacy, pyc = folder / "__pycache__" / "a.f-1.py311.nbi", folder / "__pycache__" / "a.pyc"
    legacy.write_text("x")
    pyc.write_text("x")
    assert cache.remove_other_versions(folder / "__pycache__", tmp_path / "k", folder) == 1
    assert not legacy.exists() and pyc.exists()


def test_a_file_that_cannot_go_stays_and_nothing_fails(tmp_path, monkeypatch):
    folder, base = tmp_path / "src", tmp_path / "base"
    folder.mkdir()
    stuck = base / "multipreview-kernels-old" / cache.checkout_subdir(folder) / "f.nbi"
    stuck.parent.mkdir(parents=True)
    stuck.write_text("x")

    def refuse(self: Path, missing_ok: bool = False) -> None:
        raise PermissionError("read-only")

    monkeypatch.setattr(Path, "unlink", refuse)
    assert cache.remove_other_versions(base, base / "multipreview-kernels-new", folder) == 0
    assert stuck.exists()


def test_an_unwritable_numba_cache_dir_falls_back_to_the_source_tree(tmp_path, monkeypatch):
    from numba.core import config

    (tmp_path / "file").write_text("x")
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "file" / "cache"))
    assert cache.base_dir(tmp_path) == tmp_path / "__pycache__"


def test_numba_s_setting_is_restored_after_the_kernels(tmp_path):
    from numba.core import config

    before = config.CACHE_DIR
    with cache.located(tmp_path, tmp_path / "c") as here:
        assert config.CACHE_DIR == str(here) and here == _version(tmp_path / "c", tmp_path)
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
    """``python -c code`` in ``root``: numba's settings none but a cache of the test's
    (the package's kernels are cached there, not in the source tree)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["NUMBA_CACHE_DIR"] = str(root / "numba-cache")
    cmd = [sys.executable, "-c", code]
    return subprocess.Popen(cmd, cwd=root, env=env, text=True, stdout=subprocess.PIPE, **kw)  # type: ignore[call-overload]


def _g(root: Path) -> str:
    run = _python(root, "from pkg.b import g; print(g())")
    out, _ = run.communicate(timeout=300)
    assert run.returncode == 0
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
    try:
        assert old.stdout is not None and old.stdout.readline().strip() == "ready"
        (pkg / "a.py").write_text(CALLEE.format(2))
        assert _g(tmp_path) == "2"
        out, _ = old.communicate("go\n", timeout=300)
    finally:
        old.kill()
    assert old.returncode == 0 and out.strip() == "1"  # its f is the one it imported
    assert _g(tmp_path) == "2"
