from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from helpers import EXACT_TOL, assert_close
from multipreview import MultipreviewError, ShapeError, load_robot
from multipreview.evaluator import make_evaluator
from multipreview.kernels import distance as K
from multipreview.paper import PA10_PAPER
from multipreview.scene import load_scene, parse_scene

BACKENDS = ["fast", "reference"]


@pytest.fixture(scope="module")
def paper_robot():
    return PA10_PAPER.robot()


@pytest.fixture(scope="module")
def paper_scene():
    return load_scene("pa10-paper")


def _scene(*shapes: dict, d_s: float = 0.1):
    return parse_scene({"safety_distance": d_s, "shapes": list(shapes)}, Path("inline.toml"))


def _compare(a, b, what):
    assert_close(a.volumes, b.volumes, EXACT_TOL, f"{what} volumes")
    assert_close(a.amsi, b.amsi, EXACT_TOL, f"{what} AMSI")
    assert a.ranks.tolist() == b.ranks.tolist()
    clear = b.distances > 1e-9
    assert_close(a.distances[clear], b.distances[clear], 1e-6, f"{what} distances where clear")
    assert np.array_equal(np.sign(a.distances), np.sign(b.distances)), f"{what} distance signs"
    assert np.array_equal(np.sign(a.S), np.sign(b.S)), f"{what} sign of S"
    ok = b.potential > -1000.0
    assert_close(a.S[ok], b.S[ok], 1e-6, f"{what} S where clear")


def test_fast_agrees_with_reference_pa10(paper_robot, paper_scene):
    Q = paper_robot.random_configurations(400, np.random.default_rng(20))
    fast = make_evaluator(paper_robot, PA10_PAPER.task, paper_scene, "fast")
    ref = make_evaluator(paper_robot, PA10_PAPER.task, paper_scene, "reference")
    a, b = fast.evaluate(Q), ref.evaluate(Q)
    assert (b.distances < 0).any() and (b.distances > 0).any()  # both cases are exercised
    _compare(a, b, "pa10")


def test_fast_agrees_with_reference_planar(planar4):
    scene = load_scene("planar4")
    Q = planar4.random_configurations(400, np.random.default_rng(21))
    a = make_evaluator(planar4, "x y", scene, "fast").evaluate(Q)
    b = make_evaluator(planar4, "x y", scene, "reference").evaluate(Q)
    _compare(a, b, "planar4")


def _cylinder(name: str, radius: float, length: float, xyz: list, rpy=(0.0, 0.0, 0.0)) -> dict:
    return {"name": name, "type": "cylinder", "radius": radius, "length": length,
            "xyz": xyz, "rpy": list(rpy)}  # fmt: skip


def _agree(robot, scene, seed: int, what: str, n: int = 300):
    """Fast and reference on n random configurations, compared: (fast evaluator, reference's)."""
    fast = make_evaluator(robot, "x y z wy wz", scene, "fast")
    Q = robot.random_configurations(n, np.random.default_rng(seed))
    a, b = fast.evaluate(Q), make_evaluator(robot, "x y z wy wz", scene, "reference").evaluate(Q)
    _compare(a, b, what)
    return fast, b


def test_cylinders_in_the_kernel_agree_with_coal():
    """panda_collision's capsules and spheres against cylinders: no Coal pair is left."""
    scene = _scene(
        _cylinder("pillar", 0.08, 0.9, [0.45, 0.1, 0.45], (0.3, -0.2, 0.5)),
        _cylinder("bar", 0.04, 0.4, [0.1, -0.35, 0.7], (1.4, 0.2, 0.0)),
    )
    fast, ref = _agree(load_robot("panda_collision"), scene, 24, "panda_collision")
    assert not fast.coal_pairs
    assert (ref.distances < 0).any() and (ref.distances > 0).any()  # both cases are exercised


def test_panda_loads_its_primitive_collision_model(panda):
    """``panda`` is example-robot-data's panda_collision: spheres and cylinders, no mesh."""
    from multipreview.robot import collision_summary

    assert panda.source is not None and panda.source.name == "panda_collision.urdf"
    assert set(collision_summary(panda)) == {"sphere", "cylinder"}


def test_fast_falls_back_to_coal_for_meshes():
    from multipreview.robot import erd_robot_names

    # the file itself, its meshes kept as meshes (as hulls they are in the kernel: test_hull)
    panda = load_robot(str(erd_robot_names()["panda"]), meshes="meshes")
    scene = _scene(
        _cylinder("pillar", 0.1, 1.0, [0.5, 0.2, 0.5]),
        {"name": "ball", "type": "sphere", "radius": 0.1, "xyz": [0.4, -0.3, 0.6]},
    )
    fast, _ = _agree(panda, scene, 22, "panda", n=30)
    assert fast.coal_pairs  # panda links are meshes: every pair goes to Coal


def test_mesh_links_become_their_convex_hulls():
    """A hull contains its mesh: no link distance is above the mesh's, some are below.

    On the UR5 (non-convex link meshes, no primitive model in example-robot-data).
    """
    from multipreview.robot import collision_model, collision_summary

    hulls, meshes = load_robot("ur5"), load_robot("ur5", meshes="meshes")
    assert hulls.meshes == "hulls" and meshes.meshes == "meshes"
    kinds, raw = collision_summary(hulls), collision_summary(meshes)
    assert "mesh" not in kinds and kinds["convex"] == raw["mesh"] and "convex" not in raw
    assert collision_model(hulls) == "convex hulls of the meshes and primitive shapes"
    assert collision_model(meshes) == "meshes and primitive shapes"
    scene = _scene(
        _cylinder("pillar", 0.1, 1.0, [0.3, 0.2, 0.3]),
        {"name": "ball", "type": "sphere", "radius": 0.1, "xyz": [0.3, -0.3, 0.4]},
    )
    Q = hulls.random_configurations(40, np.random.default_rng(5))
    a = make_evaluator(hulls, "x y z", scene, "reference").evaluate(Q).distances
    b = make_evaluator(meshes, "x y z", scene, "reference").evaluate(Q).distances
    apart = b > 0
    assert apart.sum() > 100
    assert np.all(a[apart] <= b[apart] + 1e-9)
    assert np.any(a[apart] < b[apart] - 1e-3) and np.all(a[apart] > b[apart] - 0.05)


def test_the_mesh_mode_reaches_the_robot_from_the_command_line_and_a_scenario(capsys, tmp_path):
    import json

    from multipreview.cli import main
    from multipreview.scenario import load_scenario

    for flags, kind, model in (
        ([], "convex", "convex hulls"),
        (["--meshes", "meshes"], "mesh", "meshes"),
    ):
        assert main(["info", "ur5", "--json", *flags]) == 0
        info = json.loads(capsys.readouterr().out)
        assert kind in info["collision"] and info["collision_model"].startswith(model)
    text = (Path(__file__).resolve().parents[1] / "scenarios" / "planar4.toml").read_text()
    path = tmp_path / "s.toml"
    path.write_text(text.replace('model = "planar4"', 'model = "planar4"\nmeshes = "meshes"'))
    assert load_scenario(path).robot.meshes == "meshes"


def test_unknown_mesh_mode_is_refused():
    with pytest.raises(MultipreviewError, match="'hulls', 'meshes'"):
        load_robot("planar4", meshes="bvh")


def test_all_cores_equal_one_thread(paper_robot, paper_scene):
    Q = paper_robot.random_configurations(300, np.random.default_rng(23))
    one = make_evaluator(paper_robot, PA10_PAPER.task, paper_scene, "fast", threads=1).evaluate(Q)
    every = make_evaluator(
        paper_robot, PA10_PAPER.task, paper_scene, "fast", threads=None
    ).evaluate(Q)
    for name in ("volumes", "distances", "S"):
        assert np.array_equal(getattr(one, name), getattr(every, name)), name


def test_singular_hand_goes_to_reference(paper_robot, paper_scene):
    """The stretched arm is a hand singularity: the kernel flags it, the reference decides."""
    fast = make_evaluator(paper_robot, PA10_PAPER.task, paper_scene, "fast")
    a = fast.evaluate(np.zeros(7))
    assert fast.last_flagged == 1
    b = make_evaluator(paper_robot, PA10_PAPER.task, paper_scene, "reference").evaluate(np.zeros(7))
    _compare(a, b, "singular")


# --- distances against closed forms ---------------------------------------------------

# planar4 at q = 0: link 1 is the capsule from (0, 0, 0) to (0.4, 0, 0), radius 0.03
# (its URDF cylinder read as a capsule), links 2-3 continue along x to 1.1 m.
R = 0.03


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    ("shape", "expected"),
    [
        ({"type": "sphere", "radius": 0.1, "xyz": [0.2, 0.5, 0.0]}, 0.5 - 0.1 - R),
        (
            {"type": "sphere", "radius": 0.1, "xyz": [-0.3, 0.0, 0.4]},
            0.5 - 0.1 - R,
        ),  # beyond the end
        ({"type": "box", "size": [0.1, 0.2, 0.1], "xyz": [0.2, -0.3, 0.0]}, 0.3 - 0.1 - R),
        (
            {
                "type": "box",
                "size": [0.1, 0.1, 0.1],
                "xyz": [0.2, 0.5, 0.0],
                "rpy": [0, 0, np.pi / 4],
            },
            0.5 - 0.05 * np.sqrt(2) - R,
        ),  # a corner points at the link
        ({"type": "box", "size": [0.2, 0.2, 0.2], "xyz": [-0.4, 0.3, 0.0]}, np.hypot(0.3, 0.2) - R),
        (
            {"type": "capsule", "radius": 0.02, "length": 0.4, "xyz": [0.1, 0.0, 0.5]},
            0.5 - 0.2 - 0.02 - R,
        ),
        (
            {
                "type": "capsule",
                "radius": 0.02,
                "length": 0.4,
                "xyz": [0.1, 0.3, 0.0],
                "rpy": [np.pi / 2, 0, 0],
            },
            0.1 - 0.02 - R,
        ),  # perpendicular, in the plane
    ],
)
def test_analytic_distances(planar4, backend, shape, expected):
    scene = _scene({"name": "o", **shape}, d_s=0.05)
    ev = make_evaluator(planar4, "x y", scene, backend)
    d = ev.evaluate(np.zeros(4)).distances[0, 0]
    assert d == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_penetration_is_negative(planar4, backend):
    sphere = _scene({"name": "s", "type": "sphere", "radius": 0.1, "xyz": [0.2, 0.01, 0.0]})
    d = make_evaluator(planar4, "x y", sphere, backend).evaluate(np.zeros(4)).distances[0]
    assert d[0] == pytest.approx(0.01 - 0.1 - R, abs=1e-9)  # sphere-capsule depth is exact
    box = _scene({"name": "b", "type": "box", "size": [0.1, 0.1, 0.1], "xyz": [0.2, 0.0, 0.0]})
    assert make_evaluator(planar4, "x y", box, backend).evaluate(np.zeros(4)).distances[0, 0] < 0


seg = st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6)


@settings(max_examples=200, deadline=None)
@given(p=seg, half=st.lists(st.floats(0.05, 0.6), min_size=3, max_size=3))
def test_segment_box_against_brute_force(p, half):
    a, b, h = np.array(p[:3]), np.array(p[3:]), np.array(half)
    t = np.linspace(0, 1, 20001)[:, None]
    pts = a + t * (b - a)
    q = np.abs(pts) - h
    sdf = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)
    brute = sdf.min()
    got = K.segment_box_sdf(a, b, h, np.empty(8))
    step = np.linalg.norm(b - a) / 20000
    assert brute - step - 1e-12 <= got <= brute + 1e-12  # never above the sampled minimum


@settings(max_examples=200, deadline=None)
@given(p=seg, r=st.floats(0.02, 0.5), hl=st.floats(0.02, 0.6))
@example(p=[0.0, 1.0, 1.0, 0.0, 1.0, 1.0], r=0.125, hl=0.02)  # found by a random run
def test_segment_cylinder_against_brute_force(p, r, hl):
    a, b = np.array(p[:3]), np.array(p[3:])
    t = np.linspace(0, 1, 20001)[:, None]
    pts = a + t * (b - a)
    dr = np.hypot(pts[:, 0], pts[:, 1]) - r
    dz = np.abs(pts[:, 2]) - hl
    outside = np.hypot(np.maximum(dr, 0), np.maximum(dz, 0))
    sdf = np.where((dr <= 0) & (dz <= 0), np.maximum(dr, dz), outside)
    brute = sdf.min()
    got = K.segment_cylinder_sdf(a, b, r, hl)
    step = np.linalg.norm(b - a) / 20000
    # 1e-12 below too: a point segment's distance, summed in another order, can be an
    # ulp lower than the sampled one (a = b = (0, 1, 1), r = 0.125, hl = 0.02 was)
    assert brute - step - 1e-12 <= got <= brute + 1e-12


@settings(max_examples=200, deadline=None)
@given(p=seg, r=seg)
@example(p=[0.0, 0.0, 0.0, 1.0, 0.0, -1e-09], r=[0.0, 0.0, -5.960464477539063e-08, 1.0, 0.0, 0.0])
def test_segment_segment_against_brute_force(p, r):
    """Crossing at 6e-8 rad (the example): a e - b^2 cancelled, and the kernel said 1e-9 m."""
    p1, q1, p2, q2 = np.array(p[:3]), np.array(p[3:]), np.array(r[:3]), np.array(r[3:])
    t = np.linspace(0, 1, 801)
    A = p1 + t[:, None] * (q1 - p1)
    B = p2 + t[:, None] * (q2 - p2)
    brute = np.min(np.linalg.norm(A[:, None] - B[None], axis=2))
    got = K.segment_segment(p1, q1, p2, q2)
    assert got <= brute + 1e-12
    assert got >= brute - 2 * (np.linalg.norm(q1 - p1) + np.linalg.norm(q2 - p2)) / 800


# --- S, potential and feasibility ----------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
def test_S_negative_exactly_on_penetration(paper_robot, paper_scene, backend):
    ev = make_evaluator(paper_robot, PA10_PAPER.task, paper_scene, backend)
    out = ev.evaluate(paper_robot.random_configurations(200, np.random.default_rng(24)))
    penetrating = out.distances.min(axis=1) < 0
    assert penetrating.any() and (~penetrating).any()
    assert np.all(out.amsi > 0)
    assert np.array_equal(out.S < 0, penetrating)
    assert np.all(out.amsi + 1e-15 >= out.S)
    far = out.distances.min(axis=1) >= paper_scene.safety_distance
    assert far.any()
    assert_close(out.S[far], out.amsi[far], 0.0, "S = AMSI far from the object")
    assert np.array_equal(out.potential, out.potentials.min(axis=1))
    assert_close(out.amsi, out.volumes.sum(axis=1), 1e-15, "AMSI sums the n - 1 links")
    assert out.volumes.shape == (200, 6)


@pytest.mark.parametrize("backend", BACKENDS)
def test_outside_limits_is_minus_inf(paper_robot, paper_scene, backend):
    ev = make_evaluator(paper_robot, PA10_PAPER.task, paper_scene, backend)
    q = PA10_PAPER.chart(paper_robot).home.copy()
    q[1] = np.radians(95)
    out = ev.evaluate(np.stack([PA10_PAPER.chart(paper_robot).home, q]))
    assert np.isfinite(out.S[0]) and out.S[1] == -np.inf
    assert out.feasible.tolist() == [True, False] and out.reason.tolist() == ["", "joint_limit"]
    rec = out.record(1)
    assert rec["S"] is None and rec["reason"] == "joint_limit"


def test_batch_of_one_equals_row_of_batch(paper_robot, paper_scene):
    ev = make_evaluator(paper_robot, PA10_PAPER.task, paper_scene, "fast")
    Q = paper_robot.random_configurations(1000, np.random.default_rng(25))
    big = ev.evaluate(Q)
    for k in (0, 417, 999):
        one = ev.evaluate(Q[k])
        for name in ("volumes", "distances", "potentials", "S", "ranks"):
            assert np.array_equal(getattr(one, name)[0], getattr(big, name)[k]), name


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "Q",
    [np.full((2, 7), np.nan), np.array([[0.0] * 6 + [np.inf]]), np.zeros((3, 6)), np.zeros((0, 7))],
)
def test_bad_batches_raise_shape_error(paper_robot, paper_scene, backend, Q):
    ev = make_evaluator(paper_robot, PA10_PAPER.task, paper_scene, backend)
    with pytest.raises(ShapeError):
        ev.evaluate(Q)


def test_unknown_backend_and_non_redundant_task(paper_robot, paper_scene):
    with pytest.raises(MultipreviewError, match=r"unknown backend 'gpu'.*'fast'.*'reference'"):
        make_evaluator(paper_robot, PA10_PAPER.task, paper_scene, "gpu")
    with pytest.raises(MultipreviewError, match="not redundant"):
        make_evaluator(load_robot("planar4"), "x y wz wx wy", paper_scene)


def test_kinds_follow_ranks(paper_robot, paper_scene):
    out = make_evaluator(paper_robot, PA10_PAPER.task, paper_scene).evaluate(
        paper_robot.random_configurations(5, np.random.default_rng(26))
    )
    assert set(out.kinds.ravel()) <= {"partial", "none"}  # k = 2 < m = 5
    assert out.kinds[0, 0] == "partial"
