"""SegmentPath: line and arc segments at constant speed, and their TOML form."""

from __future__ import annotations

import numpy as np
import pytest

from multipreview.path import PathError, SegmentPath, arc_segment, line_segment, parse_path

TABLE = {
    "start": [0.5, 0.0, 0.3],
    "duration": 4.0,
    "rpy": [np.pi, 0.0, 0.0],
    "segments": [
        {"type": "line", "to": [0.5, 0.2, 0.3]},
        {"type": "arc", "center": [0.4, 0.2, 0.3], "angle_deg": 90.0},
    ],
}


def test_positions_match_the_formulas():
    path = parse_path(TABLE, "t.toml: [path]")
    assert isinstance(path, SegmentPath)
    length = 0.2 + 0.1 * np.pi / 2
    assert path.speed == pytest.approx(length / 4.0)
    t_line = 0.1 / path.speed  # half-way along the line
    assert np.allclose(path.position(t_line), [0.5, 0.1, 0.3])
    for frac in (0.0, 0.3, 1.0):  # the arc: centre + 0.1 (cos a, sin a) with a = frac * 90 deg
        t = (0.2 + frac * 0.1 * np.pi / 2) / path.speed
        a = frac * np.pi / 2
        assert np.allclose(path.position(t), [0.4 + 0.1 * np.cos(a), 0.2 + 0.1 * np.sin(a), 0.3])
    assert np.allclose(path.position(99.0), [0.4, 0.3, 0.3])  # held at the end
    T = np.linspace(0, 4, 9)
    assert np.allclose(path.position(T), [path.position(t) for t in T])
    assert np.allclose(path.rotation_at(1.0), np.diag([1.0, -1.0, -1.0]), atol=1e-12)


def test_velocity_matches_finite_differences():
    path = parse_path(TABLE, "t.toml: [path]")
    h = 1e-6
    for t in (0.3, 1.7, 2.5, 3.9):
        fd = (path.position(t + h) - path.position(t - h)) / (2 * h)
        assert np.allclose(path.velocity_at(t), fd, atol=1e-6)
        assert np.linalg.norm(path.velocity_at(t)) == pytest.approx(path.speed)
    assert np.all(path.velocity_at(4.0) == 0)


def test_arc_about_another_axis_and_negative_angle():
    seg = arc_segment([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], -np.pi / 2, axis=[1.0, 0.0, 0.0])
    assert np.allclose(seg.end, [0.0, 1.0, 0.0])  # -90 deg about +x takes +z to +y
    path = SegmentPath((seg, line_segment(seg.end, [0.0, 1.0, 1.0])), 2.0, np.eye(3))
    assert path.speed == pytest.approx((np.pi / 2 + 1.0) / 2.0)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda t: t.pop("segments"), r"missing key 'velocity'"),  # then it is a line
        (lambda t: t.__setitem__("segments", []), r"\.segments: expected a non-empty"),
        (lambda t: t["segments"][0].__setitem__("type", "spline"), r"segments\[0\]\.type"),
        (lambda t: t["segments"][1].pop("center"), r"segments\[1\]: missing key 'center'"),
        (lambda t: t["segments"][1].__setitem__("radius", 1), r"segments\[1\]: unknown key"),
        (lambda t: t["segments"][1].__setitem__("angle_deg", 0), r"angle_deg: must be non-zero"),
        (
            lambda t: t["segments"][1].__setitem__("center", [0.4, 0.2, 0.5]),
            r"segments\[1\]: arc start .* not in the plane",
        ),
        (lambda t: t["segments"][0].__setitem__("to", [1, 2]), r"segments\[0\]\.to: expected 3"),
    ],
)
def test_errors_name_the_key(edit, match):
    import copy

    table = copy.deepcopy(TABLE)
    edit(table)
    with pytest.raises(PathError, match=match):
        parse_path(table, "t.toml: [path]")


def test_line_form_unchanged():
    path = parse_path({"start": [0, 0, 0], "velocity": [0.1, 0, 0], "duration": 2.0}, "w")
    assert np.allclose(path.position(1.0), [0.1, 0, 0])


def test_orientation_turns_along_a_segment_that_gives_one():
    # an arc around a vertical cylinder with the tool pointing at its axis: the tool
    # turns with the radius, so it stays normal to the surface
    import pinocchio as pin

    R0 = pin.rpy.rpyToMatrix(0.0, np.pi / 2, np.pi)  # tool z along -x: towards the axis
    table = {
        "start": [0.3, 0.0, 0.5],
        "duration": 3.0,
        "rpy": [0.0, np.pi / 2, np.pi],
        "segments": [
            {"type": "arc", "center": [0.0, 0.0, 0.5], "angle_deg": 90.0,
             "rpy": [0.0, np.pi / 2, np.pi + np.pi / 2]},
            {"type": "line", "to": [0.0, 0.3, 0.8]},
        ],
    }  # fmt: skip
    path = parse_path(table, "t.toml: [path]")
    t_arc = (0.3 * np.pi / 2) / path.speed
    for frac in (0.0, 0.25, 0.5, 1.0):
        R = path.rotation_at(frac * t_arc)
        Rz = pin.rpy.rpyToMatrix(0.0, 0.0, frac * np.pi / 2)
        assert np.allclose(R, Rz @ R0, atol=1e-9)
        radial = path.position(frac * t_arc) - np.array([0.0, 0.0, 0.5])
        assert np.allclose(R[:, 2], -radial / np.linalg.norm(radial), atol=1e-9)
    # one batched call gives what the analytic turn gives, point by point
    fracs = np.array([0.0, 0.25, 0.5, 1.0, 1.3])
    batch = path.rotations(fracs * t_arc)
    for frac, R in zip(fracs, batch, strict=True):
        Rz = pin.rpy.rpyToMatrix(0.0, 0.0, min(frac, 1.0) * np.pi / 2)
        assert np.allclose(R, Rz @ R0, atol=1e-9)
    # the line keeps the arc's end orientation; held after the end
    assert np.allclose(path.rotation_at(t_arc + 0.3), path.rotation_at(t_arc), atol=1e-12)
    assert np.allclose(path.rotation_at(99.0), path.rotation_at(t_arc), atol=1e-12)
    with pytest.raises(PathError, match=r"segments\[0\]\.rpy: expected 3"):
        parse_path({**table, "segments": [{**table["segments"][0], "rpy": [0, 1]}]}, "t")


def _kernel_positions(path, T):
    from multipreview.kernels.path import path_point

    table, out = path.table(), np.empty((T.size, 3))
    for k, t in enumerate(T):
        path_point(table, float(t), out[k])
    return table, out


@pytest.mark.parametrize(
    "path",
    [
        parse_path(TABLE, "t.toml: [path]"),
        parse_path({"start": [0.1, 0.2, 0.3], "velocity": [0.05, -0.02, 0], "duration": 6.0}, "l"),
        SegmentPath(  # a clockwise arc about a slanted axis between two lines
            (
                line_segment([0.5, 0.0, 0.3], [0.5, 0.2, 0.3]),
                arc_segment([0.5, 0.2, 0.3], [0.4, 0.2, 0.3], np.radians(-120.0), [0.0, 0.6, 0.8]),
            ),
            5.0,
            np.eye(3),
        ),
    ],
    ids=["line-arc", "line-path", "slanted-arc"],
)
def test_kernel_table_gives_the_path_s_positions_bit_for_bit(path):
    """The compiled checks' path (``kernels.path.path_point``) is ``position``, to the bit."""
    T = np.concatenate([[-1.0, 0.0], np.random.default_rng(3).uniform(0, path.duration, 300)])
    T = np.concatenate([T, [path.duration, path.duration + 2.0]])
    table, got = _kernel_positions(path, T)
    assert np.array_equal(got, path.position(T))
    assert np.array_equal(path.rotations(T), np.broadcast_to(table.rotation, (T.size, 3, 3)))


def test_no_kernel_table_for_a_turning_hand_or_a_function():
    from multipreview.path import FunctionPath

    turning = parse_path(TABLE | {"segments": [TABLE["segments"][0] | {"rpy": [np.pi, 0, 1]}]}, "t")
    assert turning.table() is None
    assert FunctionPath(lambda t: np.array([t, 0.0, 0.0]), np.eye(3), 1.0).table() is None
