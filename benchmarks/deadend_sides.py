r"""Where each controller's arm was on a dead-end candidate's maps, per 1 s stage.

For a scenario of ``deadend_search.py`` (with joint limits: its ``-free.toml`` twin
beside it, as the search writes it; or give ``--free``) and the ``runs/`` folder of a
``multipreview compare`` on it, prints one letter per stage and controller: ``A`` the
arm's cell is on the passing dead line's side, ``B`` on the live side, ``.`` a safe cell
of neither, ``x`` a cell the maps call unsafe or barred (S <= 0 or -inf). The maps are
those of the search's re-check (1-degree by default, helped by 2-degree ones).

Usage::

    D=out/deadend/traplimit-seed0
    python benchmarks/deadend_sides.py $D/planar4-deadend-s0049.toml \
        $D/planar4-deadend-s0049-compare/runs
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from multipreview.scenario import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
import deadend_search as ds

CONTROLLERS = ("NoPreview", "SinglePreview", "MultiPreview", "GlobalReference")


def main(argv: list[str] | None = None) -> int:
    """Print the sides; 1 if no dead line passes the criterion on these maps."""
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("scenario", type=Path)
    p.add_argument("runs", type=Path, help="the runs/ folder of multipreview compare")
    p.add_argument("--free", type=Path, help="the scenario without limits (default: -free.toml)")
    p.add_argument("--fine", type=float, default=1.0, help="grid [deg]")
    args = p.parse_args(argv)
    scen = load_scenario(args.scenario)
    free_path = args.free or args.scenario.with_name(args.scenario.stem + "-free.toml")
    free = load_scenario(free_path) if free_path.is_file() else None
    coarse = ds.analyse(scen, 2.0, True, robust=True, free=free)
    an = ds.analyse(scen, args.fine, True, helpers=coarse.maps, free=free)
    passing = [t for t in an.traps if t.passes]
    if not passing:
        print("no dead line passes the criterion on these maps")
        return 1
    tr = passing[0]
    print(f"t_sw {tr.t_sw} s, t_c {tr.t_c} s")
    for name in CONTROLLERS:
        f = args.runs / f"{name}.npz"
        if not f.is_file():
            continue
        d = np.load(f)
        t, q = d["t"], d["q"]
        row = []
        for k, tk in enumerate(an.st.times):
            if tk > t[-1] + 1e-9:
                break
            i = int(np.argmin(np.abs(t - tk)))
            a, b = an.maps[0].cell(q[i])  # every stage map has the same grid
            side = int(tr.sides[k][a, b])
            row.append("-AB"[side] if side else ("." if an.maps[k].S[a, b] > 0 else "x"))
        print(f"{name:16s} {''.join(row)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
