"""The README's "Against pink and mink" figure: S and the closest link over time.

Also writes the table of :func:`peers_table` beside the figure (``OUT.md``). Reads
the runs that ``multipreview compare`` wrote (``DIR/runs/NAME.npz``) for one
or more scenarios and draws, per scenario, S(t) and the smallest link-object
distance d(t) of every controller, with the scene's ``d_s`` and the peers' 2 cm
margin marked::

    python -m multipreview.peers.figure docs/peers/peers.png out/pa10-paper out/planar4 \
        out/pa10-box=docs/peers/pa10-box_scene.toml

A folder is named after its scene (``out/planar4``: scene ``planar4``) unless
``=SCENE`` gives it.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from multipreview.errors import MultipreviewError
from multipreview.peers.config import PinkConfig
from multipreview.scene import load_scene
from multipreview.simulation import Run

#: line styles: ours solid; the peers dashed (pink) and dotted and wider (mink), so that
#: where they coincide both stay visible
_STYLES = {"PinkBarrier": ("--", 1.4), "MinkAvoid": (":", 3.0)}


def _runs(folder: Path) -> dict[str, Run]:
    """Every run of a compare output folder, by controller name (``summary.json``'s order).

    Raises:
        MultipreviewError: the folder has no runs.
    """
    files = {f.stem: f for f in (folder / "runs").glob("*.npz")}
    if not files:
        raise MultipreviewError(f"{folder}: no runs/*.npz (run multipreview compare first)")
    summary = folder / "summary.json"
    order = list(json.loads(summary.read_text())["controllers"]) if summary.is_file() else []
    names = [n for n in order if n in files] + sorted(set(files) - set(order))
    return {n: Run.load(files[n]) for n in names}


def peers_figure(folders: Sequence[Path], out: Path, scenes: Sequence[str]) -> Path:
    """Draw S(t) and min d(t) per scenario (one column each) to ``out`` (PNG).

    Args:
        folders: compare output folders, one per scenario.
        out: the PNG file.
        scenes: the scene of each folder (for ``d_s``).
    """
    fig, axes = plt.subplots(2, len(folders), figsize=(6.0 * len(folders), 6.5), squeeze=False)
    for col, (folder, scene) in enumerate(zip(folders, scenes, strict=True)):
        runs = _runs(folder)
        d_s = load_scene(scene).safety_distance
        ax_s, ax_d = axes[0, col], axes[1, col]
        for name, run in runs.items():
            style, width = _STYLES.get(name, ("-", 1.4))
            ax_s.plot(run.t, run.S, style, label=name, lw=width)
            ax_d.plot(run.t, run.distances.min(axis=1), style, label=name, lw=width)
        ax_d.axhline(d_s, color="k", lw=0.8, ls=":", label=f"d_s = {d_s:g} m")
        ax_d.axhline(PinkConfig().d_min, color="r", lw=0.8, ls=":", label="peers' margin 0.02 m")
        ax_s.set_title(f"{runs[next(iter(runs))].scenario}: S(t)")
        ax_s.set_ylabel("S")
        ax_d.set_title("closest link to the scene")
        ax_d.set_ylabel("min distance [m]")
        ax_d.set_xlabel("t [s]")
        ax_d.set_ylim(bottom=0.0)
        for ax in (ax_s, ax_d):
            ax.grid(alpha=0.3)
        ax_s.legend(fontsize=8)
        ax_d.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def peers_table(folders: Sequence[Path]) -> str:
    """The README's table: per scenario and controller, completion, mean S (full), d, errors.

    Columns: completed, end time [s], mean S over the whole path (``mean_S_full``, S = 0
    after an early end), the smallest link-object distance of the run [m], the largest
    hand error [mm] and the median step time [ms].
    """
    rows = [
        "| scenario | controller | completed | end [s] | mean S (full) | min distance [m] "
        "| max hand error [mm] | step median [ms] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for folder in folders:
        for name, run in _runs(folder).items():
            s = run.summary()
            rows.append(
                f"| {run.scenario} | {name} | {s['completed']} | {s['end_time_s']:.2f} "
                f"| {s['mean_S_full']:.4f} | {float(run.distances.min()):.4f} "
                f"| {s['max_hand_error_m'] * 1e3:.4f} | {s['step_time_median_s'] * 1e3:.3f} |"
            )
    return "\n".join(rows)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m multipreview.peers.figure OUT.png DIR[=SCENE] ...``."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) < 2:
        print("usage: python -m multipreview.peers.figure OUT.png DIR[=SCENE] ...", file=sys.stderr)
        return 2
    folders, scenes = [], []
    for arg in args[1:]:
        folder, _, scene = arg.partition("=")
        folders.append(Path(folder))
        scenes.append(scene or Path(folder).name)
    out = peers_figure(folders, Path(args[0]), scenes)
    table = peers_table(folders)
    out.with_suffix(".md").write_text(table + "\n")
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
