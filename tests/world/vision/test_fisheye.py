import math

import cv2
import numpy as np
import pytest

from kerberos.world import geometry as g
from kerberos.world.vision import fisheye as fe

from .scenes import ball_silhouette


def _pixel_of(robot, p_robot):
    return robot.fisheye_model().project(g.apply(g.invert(robot.T_robot_fisheye()), np.asarray(p_robot))[None])[0]


@pytest.mark.parametrize("x, y", [(0.6, 0.0), (0.0, -1.5), (-2.0, 2.0), (3.0, -4.5), (1.0, 7.5)])
def test_ground_ball_point_is_recovered(robot, x, y):
    R = 0.11
    u, v = _pixel_of(robot, [x, y, R])
    fix = fe.fisheye_fix(robot.fisheye_model(), robot.T_robot_fisheye(), u, v, R, 12.0)
    assert fix.on_ground
    assert math.hypot(fix.x_m - x, fix.y_m - y) < 0.01
    assert fix.range_m == pytest.approx(math.hypot(x, y), abs=0.01)
    assert fix.bearing_rad == pytest.approx(math.atan2(y, x), abs=1e-6)


def test_tilted_mount_is_taken_into_account(robot):
    T = robot.T_robot_fisheye() @ g.transform(g.rot_x(0.05) @ g.rot_y(-0.03), (0.0, 0.0, 0.0))
    model = robot.fisheye_model()
    p = np.array([2.0, -1.0, 0.11])
    u, v = model.project(g.apply(g.invert(T), p)[None])[0]
    fix = fe.fisheye_fix(model, T, u, v, 0.11, 12.0)
    assert math.hypot(fix.x_m - p[0], fix.y_m - p[1]) < 0.01


def test_ball_in_the_air_gives_bearing_but_no_ground_point(robot):
    p = [1.5, 2.0, 0.85]  # above the camera: the ray never reaches the floor
    u, v = _pixel_of(robot, p)
    fix = fe.fisheye_fix(robot.fisheye_model(), robot.T_robot_fisheye(), u, v, 0.11, 12.0)
    assert not fix.on_ground and fix.bearing_rad == pytest.approx(math.atan2(2.0, 1.5), abs=1e-6)
    # just below the horizon the floor point lies beyond the field: not on the ground either
    u, v = _pixel_of(robot, [8.0, 0.0, 0.7])
    assert not fe.fisheye_fix(robot.fisheye_model(), robot.T_robot_fisheye(), u, v, 0.11, 12.0).on_ground


def test_outside_the_lens_circle_is_none(robot):
    assert fe.fisheye_fix(robot.fisheye_model(), robot.T_robot_fisheye(), 0.0, 0.0, 0.11, 12.0) is None


def test_ground_points_vectorised():
    rays = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.2], [1.0, 0.0, -0.01]])
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    xy, hit = fe.ground_points(rays, np.array([0.0, 0.0, 1.0]), 0.0, 10.0)
    assert hit.tolist() == [True, True, False, False, False]
    assert xy[0] == pytest.approx([0.0, 0.0]) and xy[1] == pytest.approx([1.0, 0.0])
    assert np.isnan(xy[2:]).all()


@pytest.mark.parametrize("x, y", [(0.0, -0.8), (2.0, 1.0), (-1.0, -4.0), (6.0, 3.0)])
def test_expected_ball_area_matches_the_projected_silhouette(robot, x, y):
    model, T = robot.fisheye_model(), robot.T_robot_fisheye()
    area = fe.expected_ball_area_px(fe.robot_rays(model.pixel_rays(), T), T[:3, 3], 0.11, 12.0)
    centre_cam = g.apply(g.invert(T), np.array([x, y, 0.11]))
    outline = model.project(ball_silhouette(centre_cam, 0.11)).astype(np.float32)
    u, v = outline.mean(axis=0)
    expected = area[round(float(v)), round(float(u))]
    assert cv2.contourArea(outline) == pytest.approx(expected, rel=0.1)


@pytest.mark.parametrize("x0, y0", [(40, 30), (41, 31), (7, 60)])
def test_robot_footprints_takes_each_blobs_nearest_floor_point_wherever_it_lies(x0, y0):
    h, w = 90, 120
    # a floor seen from above: pixel (u, v) meets the floor at (u / 100, v / 100) m, range from the origin
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    floor_xy = np.dstack([u / 100.0, v / 100.0])
    floor_range = np.hypot(u, v) / 100.0
    dark = np.zeros((h, w), np.uint8)
    dark[y0:y0 + 12, x0:x0 + 9] = 1  # one robot; its nearest pixel is its top-left corner
    found = fe.robot_footprints(dark, floor_xy, floor_range, min_area_px=20, half_size_m=0.2, merge_m=0.3,
                                max_robots=4)
    r = math.hypot(x0, y0) / 100.0
    assert len(found) == 1
    assert found[0] == pytest.approx((x0 / 100.0 * (r + 0.2) / r, y0 / 100.0 * (r + 0.2) / r))
    assert fe.robot_footprints(np.zeros((h, w), np.uint8), floor_xy, floor_range, 20, 0.2, 0.3, 4) == ()
