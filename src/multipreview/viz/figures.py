"""Matplotlib figures in the manner of the paper's (Figs. 8-18).

Figures are drawn with the non-interactive Agg backend and written to files, so
they work on a machine without a screen.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.artist import Artist
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch
from numpy.typing import ArrayLike

from multipreview.distribution import COLLISION, IK_FAILED, JOINT_LIMIT_CELL, AMSIPMap

#: Colours of the infeasible causes.
CAUSE_COLORS = {IK_FAILED: "#d9d9d9", JOINT_LIMIT_CELL: "#7f7f7f", COLLISION: "#3b0f0f"}


def map_figure(
    m: AMSIPMap,
    title: str,
    out: str | Path,
    peaks: Sequence[ArrayLike] = (),
    markers: Sequence[tuple[ArrayLike, str, str]] = (),
) -> Path:
    """Draw an AMSIP distribution (Figs. 12-18) and save it.

    Args:
        m: the map.
        title: figure title.
        out: file to write (PNG, SVG, PDF by extension).
        peaks: GA peaks ``(q1, q2)`` [rad], drawn as small triangles.
        markers: extra marks ``((q1, q2) [rad], matplotlib marker, label)``, e.g. the
            current configuration of a controller (white cross, white circle).

    Returns:
        The path written.
    """
    out = Path(out)
    deg1, deg2 = np.degrees(m.q1), np.degrees(m.q2)
    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=110)
    feasible = np.where(np.isfinite(m.S) & (m.S >= 0), m.S, np.nan)
    pc = ax.pcolormesh(deg1, deg2, feasible.T, shading="nearest", cmap="jet")
    fig.colorbar(pc, ax=ax, label="S (AMSIP)")
    cause = m.cause.astype(float)
    shown = []
    for code, color in CAUSE_COLORS.items():
        layer = np.where(cause == code, 1.0, np.nan)
        if np.isfinite(layer).any():
            ax.pcolormesh(deg1, deg2, layer.T, shading="nearest", cmap=ListedColormap([color]))
            shown.append(
                Patch(color=color, label=("IK failed", "joint limit", "collision")[code - 1])
            )
    for p in peaks:
        z = np.degrees(np.asarray(p))
        ax.plot(z[0], z[1], marker="^", color="white", markeredgecolor="black", markersize=7)
    handles: list[Artist] = list(shown)
    for z, marker, label in markers:
        zz = np.degrees(np.asarray(z))
        (h,) = ax.plot(
            zz[0],
            zz[1],
            marker=marker,
            color="white",
            markersize=11,
            markeredgewidth=2.5,
            linestyle="none",
            fillstyle="none",
            label=label,
        )
        handles.append(h)
    if peaks:
        handles.append(
            plt.Line2D(
                [],
                [],
                marker="^",
                color="white",
                markeredgecolor="black",
                linestyle="none",
                label="GA peaks",
            )
        )
    ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.8)
    ax.set_xlabel(f"{m.joints[0]} [deg]")
    ax.set_ylabel(f"{m.joints[1]} [deg]")
    ax.set_title(title)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
