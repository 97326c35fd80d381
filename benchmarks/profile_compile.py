"""Seconds numba spends compiling each kernel on a cold cache: what a first run waits for.

The kernels compile at their first call and are cached on disk (README, "The first
run compiles"). This runs a workload on an empty cache (a new ``NUMBA_CACHE_DIR``,
set before numba is imported) with a listener on numba's compile events, and prints
each entry kernel's compile time (its callees' included) and its signatures: a
kernel compiled for two signatures (before ``kernel_array``, a read-only ``q``) shows
twice.

Workloads: ``controller`` runs ``bench_controller.py --quick`` in this process (its
output discarded), ``law`` one step of the compiled control law on pa10-paper, and
``--quick`` the clearing kernel alone (a smoke test).

Usage: ``python benchmarks/profile_compile.py [--quick] [--workload controller|law]``
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import runpy
import shutil
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="multipreview-compile-")

from numba.core import event  # after the cache directory is chosen

from _common import finish, print_table

HERE = Path(__file__).resolve().parent


class Compiles(event.Listener):
    """numba's compile events: the outermost ones (a kernel called from Python) timed."""

    def __init__(self) -> None:
        self.started: list[float] = []  # the compiles in progress, outermost first
        self.top: list[tuple[str, float]] = []

    def on_start(self, ev: event.Event) -> None:
        """A compile starts (nested in its caller's, if any)."""
        self.started.append(time.perf_counter())

    def on_end(self, ev: event.Event) -> None:
        """A compile ends: an outermost one is recorded with its seconds."""
        seconds = time.perf_counter() - self.started.pop()
        if not self.started:
            func = ev.data["dispatcher"].py_func
            self.top.append((f"{func.__module__}.{func.__qualname__}", seconds))


def run_workload(name: str) -> None:
    """Run the workload ``name`` (see the module docstring)."""
    if name == "controller":
        sys.path.insert(0, str(HERE))
        argv, sys.argv = sys.argv, [str(HERE / "bench_controller.py"), "--quick"]
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                runpy.run_path(sys.argv[0], run_name="__main__")
        finally:
            sys.argv = argv
    elif name == "law":
        from multipreview.preview.compiled import CompiledLaw
        from multipreview.scenario import load_scenario

        scen = load_scenario("pa10-paper")
        ctrl = scen.controller("NoPreview")
        law = CompiledLaw(ctrl.field, ctrl.gains, scen.path.table())
        law.step(scen.initial_configuration, scen.initial_configuration + 0.1, 0.3, 0.01)
    else:
        import numpy as np

        from multipreview.kernels.clearing import clearing

        clearing(np.random.default_rng(0).random((8, 2)), np.arange(8.0), 0.1, 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the clearing kernel alone")
    parser.add_argument("--workload", choices=["controller", "law"], default="controller")
    parser.add_argument("--baseline", type=Path, help="A/B: a JSON line saved from an earlier run")
    args = parser.parse_args(sys.argv[1:])
    workload = "clearing" if args.quick else args.workload
    listener = Compiles()
    start = time.perf_counter()
    try:
        with event.install_listener("numba:compile", listener):
            run_workload(workload)
    finally:  # the compiled kernels of this run are not kept
        shutil.rmtree(os.environ["NUMBA_CACHE_DIR"], ignore_errors=True)
    wall = time.perf_counter() - start
    seconds: dict[str, float] = defaultdict(float)
    signatures: dict[str, int] = defaultdict(int)
    for name, s in listener.top:
        seconds[name] += s
        signatures[name] += 1
    rows = [
        [f"{s:.2f}", str(signatures[k]), k]
        for k, s in sorted(seconds.items(), key=lambda kv: -kv[1])
    ]
    total = sum(seconds.values())
    print_table(
        f"numba compiles, workload {workload} (cold cache)", ["s", "signatures", "kernel"], rows
    )
    print(f"compiling {total:.1f} s of {wall:.1f} s")
    result: dict[str, Any] = {"bench": "compile", "workload": workload, "compile_s": total,
                              "wall_s": wall, "kernels_s": dict(seconds),
                              "signatures": dict(signatures)}  # fmt: skip
    finish(result, args.baseline)


if __name__ == "__main__":
    main()
