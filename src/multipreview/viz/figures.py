"""Matplotlib figures in the manner of the paper's (Figs. 8-18).

Figures are drawn with the non-interactive Agg backend and written to files, so
they work on a machine without a screen.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle
from numpy.typing import ArrayLike, NDArray

from multipreview.distribution import COLLISION, IK_FAILED, JOINT_LIMIT_CELL, AMSIPMap
from multipreview.kinematics import Configuration
from multipreview.robot import Robot
from multipreview.scenario import Scenario
from multipreview.scene import Shape
from multipreview.simulation import Run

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


CONTROLLER_COLORS = {
    "NoPreview": "#7f7f7f",
    "SinglePreview": "#1f77b4",
    "MultiPreview": "#d62728",
    "GlobalReference": "#2ca02c",
}


def _save(fig: Figure, out: str | Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    return out


def potential_figure(runs: Mapping[str, Run], out: str | Path, names: Sequence[str]) -> Path:
    """Potential Phi against time, one panel per controller (Figs. 9, 11)."""
    shown = [n for n in names if n in runs]
    fig, axes = plt.subplots(
        len(shown), 1, figsize=(6.4, 2.4 * len(shown)), dpi=110, sharex=True, squeeze=False
    )
    for ax, name in zip(axes[:, 0], shown, strict=True):
        r = runs[name]
        ax.plot(r.t, r.potential, color=CONTROLLER_COLORS.get(name, "k"))
        ax.axhline(-1000.0, color="k", linestyle="--", linewidth=0.8, label="contact (-1000)")
        ax.set_ylabel("potential")
        ax.set_title(f"{name}: distance to the object as potential")
        ax.set_ylim(min(-1100.0, float(r.potential.min()) * 1.05), 50.0)
        ax.legend(loc="lower left", fontsize=7)
    axes[-1, 0].set_xlabel("t [s]")
    return _save(fig, out)


def amsip_time_figure(runs: Mapping[str, Run], out: str | Path) -> Path:
    """S (AMSIP) against time for every controller."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=110)
    for name, r in runs.items():
        ax.plot(r.t, r.S, label=name, color=CONTROLLER_COLORS.get(name))
    ax.axhline(0.0, color="k", linewidth=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("S (AMSIP)")
    ax.legend(fontsize=8)
    ax.set_title("AMSIP of the actual manipulator")
    return _save(fig, out)


def _arm_points(robot: Robot, q: NDArray[np.float64]) -> NDArray[np.float64]:
    conf = Configuration(robot, q)
    base = conf.data.oMi[1].translation
    return np.vstack([base, conf.tip_positions()])


def snapshots_figure(run: Run, scenario: Scenario, out: str | Path, every: float = 3.0) -> Path:
    """Configurations every ``every`` s, top view and side view (Figs. 5, 8, 10)."""
    robot = scenario.robot
    times = np.arange(0.0, run.t[-1] + 1e-9, every)
    planar = float(np.ptp(_arm_points(robot, run.q[0])[:, 2])) < 1e-9
    views = (
        [(0, 1, "x [m]", "y [m]", "top view")]
        if planar
        else [(0, 1, "x [m]", "y [m]", "top view"), (1, 2, "y [m]", "z [m]", "side view (from -x)")]
    )
    fig, axes = plt.subplots(1, len(views), figsize=(5.2 * len(views), 4.6), dpi=110, squeeze=False)
    cmap = plt.get_cmap("viridis")
    for ax, (a, b, la, lb, title) in zip(axes[0], views, strict=True):
        for shape in scenario.scene.shapes:
            _draw_shape(ax, shape, a, b)
        for i, t in enumerate(times):
            k = int(np.argmin(np.abs(run.t - t)))
            pts = _arm_points(robot, run.q[k])
            color = cmap(i / max(1, len(times) - 1))
            ax.plot(
                pts[:, a],
                pts[:, b],
                "-o",
                color=color,
                markersize=3,
                linewidth=2,
                label=f"t = {t:g} s",
            )
        path = scenario.path.position(run.t)
        ax.plot(path[:, a], path[:, b], "k--", linewidth=1)
        ax.set_xlabel(la)
        ax.set_ylabel(lb)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{run.controller}: {title}")
    axes[0, -1].legend(fontsize=7, loc="best")
    return _save(fig, out)


def _draw_shape(ax: Axes, shape: Shape, a: int, b: int) -> None:
    """Outline of a scene shape projected on axes (a, b): its bounding box there."""
    if shape.kind == "box":
        half = shape.params / 2
    elif shape.kind == "sphere":
        half = np.full(3, shape.params[0])
    elif shape.kind in ("cylinder", "capsule"):
        r, length = shape.params
        half = np.array([r, r, length / 2 + (r if shape.kind == "capsule" else 0.0)])
    else:
        return
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    world = corners @ shape.rotation.T + shape.translation
    lo, hi = world.min(axis=0), world.max(axis=0)
    ax.add_patch(
        Rectangle(
            (lo[a], lo[b]),
            hi[a] - lo[a],
            hi[b] - lo[b],
            facecolor=shape.color,
            alpha=0.35,
            edgecolor="k",
            linewidth=0.8,
        )
    )
