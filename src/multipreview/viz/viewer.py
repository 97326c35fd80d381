"""meshcat in the browser: the actual arm, the imaginary arms, the object, the path.

The actual arm is drawn by Pinocchio's :class:`~pinocchio.visualize.MeshcatVisualizer`;
each imaginary manipulator is a second copy of the robot, translucent. The scene's
shapes are drawn with their potential shell (the shape grown by ``d_s``,
translucent) and the hand path as a line. A run is replayed with meshcat's
animation (play, pause and scrub in the browser's controls), and
:meth:`RunViewer.html` gives a self-contained page that needs no server.

A run file is viewed from what it embeds (:func:`run_parts`): the robot from its
URDF text (no xacro), the scene from its TOML text, the path from the scenario
text's ``[path]`` table; no file a run file names is opened.
"""

from __future__ import annotations

import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import meshcat
import meshcat.geometry as g
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation
from numpy.typing import ArrayLike, NDArray
from pinocchio.visualize import MeshcatVisualizer

from multipreview.errors import MultipreviewError
from multipreview.kinematics import Configuration, TaskSpace
from multipreview.manipulability import avoidance_ellipsoids
from multipreview.path import parse_path
from multipreview.robot import Robot, robot_from_urdf
from multipreview.scenario import Scenario
from multipreview.scene import Scene, SceneError, Shape, scene_from_text
from multipreview.simulation import Run

#: Colours of the imaginary manipulators (RGBA), nearest future first.
GHOST_COLORS = ([0.95, 0.55, 0.1, 0.3], [0.6, 0.3, 0.9, 0.25], [0.1, 0.7, 0.7, 0.2])


def _rgb(rgba: Sequence[float]) -> int:
    r, gg, b = (round(255 * c) for c in rgba[:3])
    return (r << 16) | (gg << 8) | b


def _geometry(shape: Shape, grow: float = 0.0) -> g.Geometry:
    p = shape.params
    if shape.kind == "box":
        return g.Box(list(p + 2 * grow))
    if shape.kind == "sphere":
        return g.Sphere(float(p[0] + grow))
    if shape.kind in ("cylinder", "capsule"):  # meshcat's cylinder runs along y
        return g.Cylinder(
            float(p[1] + (2 * p[0] if shape.kind == "capsule" else 0.0) + 2 * grow),
            float(p[0] + grow),
        )
    return g.Box([0.01, 0.01, 0.01])


def _placement(shape: Shape) -> NDArray[np.float64]:
    T = shape.placement.homogeneous
    if shape.kind in ("cylinder", "capsule"):  # our axis is z, meshcat's is y
        T = T @ pin.SE3(pin.utils.rotate("x", np.pi / 2), np.zeros(3)).homogeneous
    return np.asarray(T)


def draw_scene(vis: meshcat.Visualizer, scene: Scene, shell: bool = True) -> None:
    """The scene's shapes under ``/scene``, with the potential shell at ``d_s``."""
    for shape in scene.shapes:
        node = vis["scene"][shape.name]
        mat = g.MeshLambertMaterial(
            color=_rgb(shape.color), opacity=shape.color[3], transparent=shape.color[3] < 1
        )
        node.set_object(_geometry(shape), mat)
        node.set_transform(_placement(shape))
        if shell:
            sh = vis["potential_shell"][shape.name]
            sh.set_object(
                _geometry(shape, scene.safety_distance),
                g.MeshLambertMaterial(color=0xFFCC33, opacity=0.12, transparent=True),
            )
            sh.set_transform(_placement(shape))


def _robot_visualizer(
    robot: Robot, vis: meshcat.Visualizer, name: str, color: Sequence[float] | None = None
) -> MeshcatVisualizer:
    viz = MeshcatVisualizer(robot.model, robot.collision_model, robot.visual_model)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=name, visual_color=None if color is None else list(color))
    return viz


def show_robot(
    robot: Robot, q: ArrayLike, scene: Scene | None = None, vis: meshcat.Visualizer | None = None
) -> MeshcatVisualizer:
    """Show ``robot`` at ``q`` [rad] (and ``scene``) in meshcat; returns the visualizer."""
    vis = vis or meshcat.Visualizer()
    viz = _robot_visualizer(robot, vis, "actual")
    if scene is not None:
        draw_scene(vis, scene)
    viz.display(robot.check_q(q))
    return viz


def draw_avoidance_ellipsoids(
    vis: meshcat.Visualizer, conf: Configuration, task: TaskSpace, scale: float = 0.2
) -> int:
    """The avoidance ellipsoids (Eq. 26) at the link tips, their position part, scaled [m per m/s].

    Returns:
        How many were drawn (links whose position part is not degenerate).
    """
    drawn = 0
    for i, e in enumerate(avoidance_ellipsoids(conf, task)):
        A = e.position_axes() * scale
        U, s, _ = np.linalg.svd(A)
        if s[0] <= 1e-9:
            continue
        radii = np.maximum(s, 1e-3)
        if np.linalg.det(U) < 0:
            U[:, 2] *= -1
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = U, e.center
        node = vis["ellipsoids"][f"link{i + 1}"]
        node.set_object(
            g.Ellipsoid(list(radii)),
            g.MeshLambertMaterial(color=0x33AA55, opacity=0.45, transparent=True),
        )
        node.set_transform(T)
        drawn += 1
    return drawn


@dataclass(frozen=True)
class ViewParts:
    """What a view draws.

    Attributes:
        name: the scenario's name.
        robot: the arm.
        scene: the object and obstacles (None: not drawn).
        path: ``(K, 3)`` points of the hand path [m].
        start: ``(nq,)`` the configuration shown first [rad].
    """

    name: str
    robot: Robot
    scene: Scene | None
    path: NDArray[np.float64]
    start: NDArray[np.float64]


def scenario_parts(scenario: Scenario) -> ViewParts:
    """The parts of a scenario (its robot, scene, path and q(0))."""
    path = scenario.path.position(np.linspace(0.0, scenario.duration, 200))
    return ViewParts(
        scenario.name, scenario.robot, scenario.scene, path, scenario.initial_configuration
    )


def _embedded_scene(text: str) -> Scene | None:
    """The scene of a run file's TOML text; a mesh shape (a file) is refused."""
    if not text:
        return None
    try:
        shapes = tomllib.loads(text).get("shapes", [])
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"the run file's scene: not valid TOML: {exc}") from exc
    if isinstance(shapes, list) and any(isinstance(s, dict) and "file" in s for s in shapes):
        raise SceneError("the run file's scene names a mesh file; run files embed no files")
    return scene_from_text(text, "<the run file's scene>")


def _embedded_path(run: Run, robot: Robot) -> NDArray[np.float64]:
    """The hand path of the scenario text's ``[path]``, else the hand's recorded positions."""
    try:
        table = tomllib.loads(run.embedded.scenario_text).get("path", {})
        line = parse_path(table, "the run file's scenario: [path]")
        return line.position(np.linspace(0.0, line.duration, 200))
    except (tomllib.TOMLDecodeError, MultipreviewError):
        return np.array([Configuration(robot, q).tip_positions()[-1] for q in run.q])


def run_parts(run: Run) -> ViewParts:
    """The parts of a run rebuilt from the texts it embeds (nothing it names is opened).

    Raises:
        MultipreviewError: the run embeds no robot (an older run file: give a
            scenario), or its URDF or scene text is invalid or does not fit the run.
    """
    emb = run.embedded
    if not emb.urdf:
        raise MultipreviewError(
            "the run file embeds no robot (written by an older multipreview); "
            "give the scenario with --scenario NAME|FILE"
        )
    robot = robot_from_urdf(emb.urdf, hand=emb.hand or None, meshes=emb.meshes or "hulls")
    if robot.nq != run.q.shape[1]:
        raise MultipreviewError(
            f"the embedded robot has {robot.nq} joints, the run's q has {run.q.shape[1]}"
        )
    return ViewParts(
        run.scenario, robot, _embedded_scene(emb.scene_text), _embedded_path(run, robot), run.q[0]
    )


class RunViewer:
    """A run in meshcat: actual arm, imaginary arms, scene, path; animated."""

    def __init__(
        self,
        scenario: Scenario | ViewParts,
        previews: int = 3,
        vis: meshcat.Visualizer | None = None,
    ):
        """Set up the scene.

        Args:
            scenario: the run's scenario (robot, scene, path), or the parts of a run
                file (:func:`run_parts`).
            previews: how many imaginary manipulators to prepare.
            vis: a meshcat visualizer (default: a new one, with its own local server).
        """
        parts = scenario if isinstance(scenario, ViewParts) else scenario_parts(scenario)
        self.parts = parts
        self.vis = vis or meshcat.Visualizer()
        robot = parts.robot
        self.actual = _robot_visualizer(robot, self.vis, "actual")
        self.ghosts = [
            _robot_visualizer(robot, self.vis, f"imaginary_{i + 1}", GHOST_COLORS[i % 3])
            for i in range(previews)
        ]
        if parts.scene is not None:
            draw_scene(self.vis, parts.scene)
        self.vis["path"].set_object(
            g.Line(
                g.PointsGeometry(parts.path.T.astype(np.float32)),
                g.LineBasicMaterial(color=0x000000, linewidth=2),
            )
        )
        self.show(parts.start)

    def show(self, q: ArrayLike, imaginary: ArrayLike | None = None) -> None:
        """The actual arm at ``q``; imaginary arms at the rows of ``imaginary`` (NaN: hidden)."""
        self.actual.display(np.asarray(q, dtype=float))
        ims = np.zeros((0, 0)) if imaginary is None else np.atleast_2d(np.asarray(imaginary, float))
        for i, ghost in enumerate(self.ghosts):
            visible = i < len(ims) and np.all(np.isfinite(ims[i]))
            self.vis[f"imaginary_{i + 1}"].set_property("visible", bool(visible))
            if visible:
                ghost.display(ims[i])

    def animate(self, run: Run, fps: float = 25.0) -> int:
        """Load ``run`` as a meshcat animation (at ``fps`` frames per second of run time).

        Returns:
            The number of frames.
        """
        anim = Animation(default_framerate=fps)
        dt = run.period if run.t.size > 1 and run.period > 0 else 1.0 / fps
        step = max(1, round(1.0 / (fps * max(dt, 1e-9))))
        frames = range(0, run.t.size, step)
        for f, k in enumerate(frames):
            with anim.at_frame(self.vis, f) as frame:
                for viz, q in (
                    (self.actual, run.q[k]),
                    *zip(self.ghosts, run.imaginary[k], strict=False),
                ):
                    if np.all(np.isfinite(q)):
                        viz.viewer = frame
                        try:
                            viz.display(q)
                        finally:
                            viz.viewer = self.vis
        self.vis.set_animation(anim, play=False)
        return len(frames)

    def set_camera(self, position: ArrayLike, target: ArrayLike) -> None:
        """Place the browser camera at ``position`` looking at ``target`` [m]."""
        t = np.asarray(target, dtype=float)
        d = np.asarray(position, dtype=float) - t
        T = np.eye(4)
        T[:3, 3] = t
        self.vis["/Cameras/default"].set_transform(T)
        # the camera node lives in three.js's y-up frame, rotated from ours
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(d[0]), float(d[2]), float(-d[1])]
        )

    def html(self) -> str:
        """A self-contained page of the current scene and animation (no server needed)."""
        return str(self.vis.static_html())


#: Headless Chromium flags that work on a machine without a screen or network.
CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--virtual-time-budget=5000",
)  # fmt: skip


def screenshot(page: str | Path, out: str | Path, size: tuple[int, int] = (800, 600)) -> Path:
    """Render an HTML page (a replay from :meth:`RunViewer.html`) to PNG with headless Chromium.

    The page is served from its folder on a localhost port for the duration.

    Raises:
        MultipreviewError: Chromium is not installed, or wrote no image.
    """
    import functools
    import http.server
    import shutil
    import subprocess
    import tempfile
    import threading

    page, out = Path(page).resolve(), Path(out).resolve()
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        raise MultipreviewError("headless Chromium is needed: apt-get install chromium")

    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, format: str, *args: object) -> None:
            pass

    handler = functools.partial(Quiet, directory=str(page.parent))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    out.parent.mkdir(parents=True, exist_ok=True)
    out.unlink(missing_ok=True)
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/{page.name}"
        with tempfile.TemporaryDirectory() as profile:
            cmd = [exe, *CHROMIUM_FLAGS, f"--window-size={size[0]},{size[1]}",
                   f"--user-data-dir={profile}", f"--screenshot={out}", url]  # fmt: skip
            subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    finally:
        server.shutdown()
        server.server_close()
    if not out.is_file():
        raise MultipreviewError(f"Chromium wrote no screenshot of {page}")
    return out
