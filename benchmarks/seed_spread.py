"""How far the suite's numbers move with the GA's seed: two sweeps of the same scenes compared.

For each controller in both sweeps (on the scenes labelled feasible in both): the
completed count and the mean of ``mean_S_full`` in each, their difference, and how
many scenes went higher, lower or stayed the same run; then, in each sweep,
MultiPreview's mean S (full) minus SinglePreview's, with its wins, ties and losses.
A difference between controllers smaller than the move between seeds is not told
apart by the suite.

Usage: ``python benchmarks/seed_spread.py docs/suite-full docs/suite-seed1``
(run from the folder the sweeps ran in: their ``sweep.json`` paths are relative to it)
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from _common import emit, print_table
from multipreview.suite.report import results_with_labels


def by_controller(sweep: Path) -> dict[str, dict[str, dict[str, str]]]:
    """``{controller: {scene: row}}`` of a sweep's feasible scenes (the labels stored now)."""
    out: dict[str, dict[str, dict[str, str]]] = {}
    for r in results_with_labels(sweep):
        if r["feasible"] == "feasible":
            out.setdefault(r["controller"], {})[r["scenario"]] = r
    return out


def compare(a: dict[str, dict[str, str]], b: dict[str, dict[str, str]]) -> dict[str, Any]:
    """One controller's runs in two sweeps, on the scenes both hold."""
    scenes = sorted(set(a) & set(b))
    A = np.array([float(a[s]["mean_S_full"]) for s in scenes])
    B = np.array([float(b[s]["mean_S_full"]) for s in scenes])
    return {
        "scenes": len(scenes),
        "completed": [sum(x[s]["completed"] == "True" for s in scenes) for x in (a, b)],
        "mean_S_full": [float(A.mean()), float(B.mean())],
        "difference": float(B.mean() - A.mean()),
        "higher_same_lower": [int((B > A).sum()), int((B == A).sum()), int((B < A).sum())],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("first", type=Path)
    parser.add_argument("second", type=Path)
    args = parser.parse_args()
    one, two = by_controller(args.first), by_controller(args.second)
    names = sorted(set(one) & set(two))
    result = {n: compare(one[n], two[n]) for n in names}
    print_table(
        f"{args.first} -> {args.second}",
        ["controller", "scenes", "completed", "mean S (full)", "difference", "higher/same/lower"],
        [[n, str(r["scenes"]), "{} -> {}".format(*r["completed"]),
          "{:.4f} -> {:.4f}".format(*r["mean_S_full"]), f"{r['difference']:+.4f}",
          "{} / {} / {}".format(*r["higher_same_lower"])] for n, r in result.items()],
    )  # fmt: skip
    multi = {}
    if {"MultiPreview", "SinglePreview"} <= set(names):
        for label, sweep in ((str(args.first), one), (str(args.second), two)):
            multi[label] = compare(sweep["SinglePreview"], sweep["MultiPreview"])
        print_table(
            "MultiPreview against SinglePreview in each sweep",
            ["sweep", "difference", "higher/same/lower"],
            [[k, f"{r['difference']:+.4f}", "{} / {} / {}".format(*r["higher_same_lower"])]
             for k, r in multi.items()],
        )  # fmt: skip
    emit({"bench": "seed_spread", "controllers": result, "multi_minus_single": multi})


if __name__ == "__main__":
    main()
