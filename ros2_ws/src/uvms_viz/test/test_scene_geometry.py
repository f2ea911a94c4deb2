"""Marker geometry of the task scene (pure numpy) and its messages: the wall lies on the contact plane,
the desired path and the position-bound box are what the task errors say, the force arrows are the
forces scaled; the MarkerArray carries them in world_ned."""

import numpy as np
import pytest

from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import load_scenario
from uvms_viz.scene_geometry import SceneConfig, TaskScene, bound_rectangle, force_arrow, scene_state
from uvms_viz.scene_messages import scene_markers

CONFIG = SceneConfig(force_scale=0.1, wall_size=0.6, wall_thickness=0.01, path_step=0.5)


@pytest.fixture(scope="module")
def task():
    scenario = load_scenario("paper")
    a = assemble(scenario)
    return scenario, TaskScene.of(
        a.plane, a.reference, scenario.bounds.M_lo, scenario.bounds.M_hi, 40.0, CONFIG
    )


def test_wall_box_on_the_plane(task):
    _, ts = task
    plane, wall = ts.plane, ts.wall
    assert np.allclose(wall.R_IX.T @ wall.R_IX, np.eye(3)) and np.linalg.det(wall.R_IX) == pytest.approx(1.0)
    assert np.allclose(wall.R_IX[:, 2], plane.n_s_I)
    face = wall.centre_I - 0.5 * wall.size[2] * wall.R_IX[:, 2]  # the face towards the tool
    assert np.allclose(face, plane.p_s_I)
    assert wall.size.tolist() == [0.6, 0.6, 0.01]


def test_path_is_the_reference_on_the_plane(task):
    _, ts = task
    plane = ts.plane
    assert ts.path_I.shape == (81, 3)
    for k in (0, 10, 40, 80):
        x = ts.path_I[k]
        assert plane.n_s_I @ (x - plane.p_s_I) == pytest.approx(0.0, abs=1e-12)
        assert np.allclose(plane.T_I.T @ (x - plane.p_s_I), ts.reference.at(0.5 * k).p_d_t, atol=1e-12)


def test_bound_rectangle_corners_are_the_error_bounds(task):
    scenario, ts = task
    plane = ts.plane
    p_d = np.array([0.01, -0.02])
    rect = bound_rectangle(plane, p_d, ts.M_lo_p, ts.M_hi_p)
    assert rect.shape == (5, 3) and np.allclose(rect[0], rect[-1])
    e = np.array([plane.T_I.T @ (x - plane.p_s_I) - p_d for x in rect[:4]])
    lo, hi = scenario.bounds.M_lo[1:3], scenario.bounds.M_hi[1:3]
    assert np.allclose(e, [[-lo[0], -lo[1]], [hi[0], -lo[1]], [hi[0], hi[1]], [-lo[0], hi[1]]])
    assert np.allclose((rect - plane.p_s_I) @ plane.n_s_I, 0.0)


def test_force_arrows(task):
    _, ts = task
    arrow = force_arrow([1.0, 2.0, 3.0], [0.5, 0.0, -1.0], 0.2)
    assert np.allclose(arrow, [[1.0, 2.0, 3.0], [1.1, 2.0, 2.8]])
    R_IS = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    wrench_S = np.array([1.0, 0.0, 0.0, 0.3, 0.2, 0.1])
    lam = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    s = scene_state(ts, 3.0, [0.1, 0.0, 0.0], R_IS, wrench_S, [0.2, 0.0, 0.0], lam)
    assert np.allclose(s.force_measured_I, [[0.1, 0.0, 0.0], [0.1, 0.1, 0.0]])  # R_IS f_S, 0.1 m/N
    assert np.allclose(s.force_true_I, [[0.2, 0.0, 0.0], [0.2, 0.0, 0.2]])
    assert np.allclose(s.desired_I, ts.plane.p_s_I + ts.plane.T_I @ ts.reference.at(3.0).p_d_t)
    none = scene_state(ts, 3.0, [0.1, 0.0, 0.0], R_IS, None, None, None)
    assert none.force_measured_I is None and none.force_true_I is None


def test_marker_array(task):
    from visualization_msgs.msg import Marker

    _, ts = task
    R_IS = np.eye(3)
    state = scene_state(ts, 1.5, ts.plane.p_s_I, R_IS, np.ones(6), ts.plane.p_s_I, np.ones(6))
    msg = scene_markers(ts, state, "world_ned", 1_500_000_000)
    by_ns = {m.ns: m for m in msg.markers}
    assert set(by_ns) == {
        "wall",
        "desired_path",
        "desired_point",
        "position_bounds",
        "force_measured",
        "force_true",
    }
    assert all(m.header.frame_id == "world_ned" and m.action == Marker.ADD for m in msg.markers)
    assert all((m.header.stamp.sec, m.header.stamp.nanosec) == (1, 500_000_000) for m in msg.markers)
    assert by_ns["wall"].type == Marker.CUBE and by_ns["force_true"].type == Marker.ARROW
    assert len(by_ns["desired_path"].points) == len(ts.path_I)
    end = by_ns["force_true"].points[1]
    assert np.allclose([end.x, end.y, end.z], ts.plane.p_s_I + 0.1 * np.ones(3))
    q = by_ns["wall"].pose.orientation
    assert q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w == pytest.approx(1.0)
    without = scene_markers(ts, scene_state(ts, 1.5, ts.plane.p_s_I, R_IS, None, None, None), "world_ned", 0)
    assert {m.ns for m in without.markers} == {"wall", "desired_path", "desired_point", "position_bounds"}


def test_reused_static_markers_give_the_same_array_restamped(task):
    from uvms_viz.scene_messages import static_markers

    _, ts = task
    state = scene_state(ts, 1.5, ts.plane.p_s_I, np.eye(3), np.ones(6), ts.plane.p_s_I, np.ones(6))
    static = static_markers(ts, "world_ned")
    first = scene_markers(ts, state, "world_ned", 1_000_000_000, static)
    assert first == scene_markers(ts, state, "world_ned", 1_000_000_000)  # built anew: equal
    later = scene_markers(ts, state, "world_ned", 2_500_000_000, static)
    assert all((m.header.stamp.sec, m.header.stamp.nanosec) == (2, 500_000_000) for m in later.markers)
