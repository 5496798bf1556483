import math

import cv2
import numpy as np
import pytest

from kerberos.world import geometry as g
from kerberos.world.field import NOMINAL_BGR, Color
from kerberos.world.vision.locate import FisheyeBallLocator, StereoBallLocator
from kerberos.config import VisionConfig

from .scenes import draw_ball, field_image, fisheye_image, stereo_pair

PERIOD_NS = VisionConfig().frame_period_ns

MS = 1_000_000


@pytest.fixture()
def stereo(robot, field, table):
    return StereoBallLocator(robot, field, table, frame_period_ns=PERIOD_NS)


@pytest.fixture(scope="module")
def fisheye(robot, field, table):
    return FisheyeBallLocator(robot, field, table)


def _err(obs, p):
    return math.dist((obs.x_m, obs.y_m, obs.z_m), p)


@pytest.mark.parametrize("p", [(0.3, -1.5, 0.11), (0.5, -3.0, 0.11), (-0.8, -5.0, 0.5), (0.2, -1.2, 0.3)])
def test_stereo_locates_a_drawn_ball(robot, stereo, p):
    left, right = stereo_pair(robot, p, robot.pan_home_rad)
    obs = stereo.locate(left, 5 * MS, right, 5 * MS, robot.pan_home_rad, robot.pan_home_rad, seq=7)
    assert obs.seen and obs.source == "stereo" and obs.frame_seq == 7 and obs.t_ns == 5 * MS
    d = math.dist(p, (0.0, 0.0, robot.head_height_m))
    tol = 0.05 if d > 4 else 0.02  # at 5 m the disparity is ~6 px: a quarter pixel is 4%
    assert _err(obs, p) < tol * d
    assert obs.bearing_rad == pytest.approx(math.atan2(p[1], p[0]), abs=0.01)
    head = g.apply(g.invert(robot.T_robot_head(robot.pan_home_rad)), np.asarray(p))
    assert obs.distance_m == pytest.approx(np.linalg.norm(head), rel=tol)
    assert obs.disparity_px == pytest.approx(stereo.f_px * stereo.baseline_m / head[0], rel=tol + 0.01)
    assert 0 < obs.sigma_m < 0.1 * obs.distance_m and obs.blob_area_px > 0
    assert all(type(getattr(obs, k)) is float for k in ("x_m", "y_m", "z_m", "sigma_m", "disparity_px"))


def test_stereo_follows_the_pan_angle(robot, stereo):
    p = (2.5, 0.4, 0.11)  # in front of the robot: the head is turned to pan 0
    left, right = stereo_pair(robot, p, 0.0)
    obs = stereo.locate(left, 0, right, 0, 0.0, 0.0, seq=1)
    assert obs.seen and _err(obs, p) < 0.05
    assert not stereo.locate(left, 0, right, 0, robot.pan_home_rad, robot.pan_home_rad, seq=2).x_m == pytest.approx(p[0], abs=0.5)


def test_stereo_no_ball_or_ball_in_one_image_only(robot, stereo):
    left, right = stereo_pair(robot, (0.3, -2.0, 0.11), robot.pan_home_rad)
    empty = field_image(240, 320)
    for l_img, r_img in ((empty, empty), (left, empty), (empty, right)):
        obs = stereo.locate(l_img, 0, r_img, 0, robot.pan_home_rad, robot.pan_home_rad, seq=3)
        assert not obs.seen and (obs.x_m, obs.y_m, obs.z_m, obs.distance_m) == (0.0, 0.0, 0.0, 0.0)


def test_stereo_rejects_rays_that_do_not_meet(robot, stereo):
    left, _ = stereo_pair(robot, (0.3, -2.0, 0.11), robot.pan_home_rad)
    _, right = stereo_pair(robot, (0.3, -2.0, 0.60), robot.pan_home_rad)
    assert not stereo.locate(left, 0, right, 0, robot.pan_home_rad, robot.pan_home_rad, seq=1).seen


def test_stereo_uses_each_camera_s_own_pan_angle(robot, stereo):
    # the head turns 3 degrees between the left and the right capture (a fast pan)
    p = (0.4, -2.5, 0.11)
    pan_l, pan_r = robot.pan_home_rad, robot.pan_home_rad + math.radians(3.0)
    left, _ = stereo_pair(robot, p, pan_l)
    _, right = stereo_pair(robot, p, pan_r)
    good = stereo.locate(left, 0, right, 0, pan_l, pan_r, seq=1)
    assert good.seen and _err(good, p) < 0.02 * 2.6
    naive = StereoBallLocator(robot, stereo.field, stereo_table(stereo), frame_period_ns=PERIOD_NS).locate(left, 0, right, 0, pan_l, pan_l, seq=1)
    assert not naive.seen or _err(naive, p) > 5 * _err(good, p)


def test_stereo_refuses_a_pair_taken_while_the_head_turns_fast(robot, stereo):
    left, right = stereo_pair(robot, (0.4, -2.5, 0.11), robot.pan_home_rad)
    pan = robot.pan_home_rad
    assert stereo.locate(left, 0, right, 0, pan, pan, seq=1, pan_rate_radps=0.5).seen
    assert not stereo.locate(left, 0, right, 0, pan, pan, seq=2, pan_rate_radps=5.0).seen


def stereo_table(locator):
    from kerberos.world.vision.colors import ColorTable
    return ColorTable.from_hsv()


def test_stereo_rejects_a_blob_too_big_for_its_distance(robot, stereo):
    # a big orange disc whose disparity says 5 m: a ball there would be 6x smaller
    left, right = field_image(240, 320), field_image(240, 320)
    cv2.circle(left, (170, 120), 40, NOMINAL_BGR[Color.ORANGE], -1)
    cv2.circle(right, (163, 120), 40, NOMINAL_BGR[Color.ORANGE], -1)
    assert not stereo.locate(left, 0, right, 0, robot.pan_home_rad, robot.pan_home_rad, seq=1).seen


def test_stereo_synchronises_the_right_image_to_the_left_capture(robot, field, table):
    # a ball rolling across the view at 1.5 m/s; the right camera captures 20 ms before the left
    pan = robot.pan_home_rad
    def at(t_s):
        return (-0.5 + 1.5 * t_s, -2.5, 0.11)
    synced = StereoBallLocator(robot, field, table, frame_period_ns=PERIOD_NS)
    unsynced = StereoBallLocator(robot, field, table, frame_period_ns=PERIOD_NS)
    for k in range(3):
        t_left, t_right = 0.02 + 0.04 * k, 0.04 * k
        left, _ = stereo_pair(robot, at(t_left), pan)
        _, right = stereo_pair(robot, at(t_right), pan)
        a = synced.locate(left, round(t_left * 1e9), right, round(t_right * 1e9), pan, pan, seq=k)
        b = unsynced.locate(left, round(t_left * 1e9), right, round(t_right * 1e9), pan, pan, seq=k)
        unsynced._prev_right = None  # forget the motion: every frame as if the first
    assert a.seen and a.t_ns == round(t_left * 1e9)
    assert _err(a, at(t_left)) < 0.03 * 2.5
    # a first sighting 20 ms apart cannot be synchronised: refused rather than 0.2 m off
    assert not b.seen


@pytest.mark.parametrize("p", [(0.6, 0.0), (0.0, -1.5), (-2.0, 2.0), (3.0, -4.5), (0.3, 6.0)])
def test_fisheye_locates_a_drawn_ball(robot, fisheye, p):
    obs = fisheye.locate(fisheye_image(robot, (*p, 0.11)), 9 * MS, seq=4)
    assert obs.seen and obs.source == "fisheye" and obs.t_ns == 9 * MS and obs.frame_seq == 4
    r = math.hypot(*p)
    assert math.hypot(obs.x_m - p[0], obs.y_m - p[1]) < 0.01 * r + 0.02
    assert obs.z_m == pytest.approx(0.11) and obs.distance_m == pytest.approx(r, rel=0.02)
    assert obs.bearing_rad == pytest.approx(math.atan2(p[1], p[0]), abs=0.01)
    assert 0 < obs.sigma_m < 0.1 * r


@pytest.mark.parametrize("p", [(1.5, 2.0, 0.85), (1.0, -1.0, 0.4), (-2.0, 0.5, 0.6), (2.5, 0.0, 0.3)])
def test_fisheye_places_a_ball_in_the_air_along_its_ray_by_its_size(robot, fisheye, p):
    """Its floor point would be far out (at 0.85 m high, beyond the horizon): the blob is larger
    than a floor ball's there, so the distance comes from its size, the direction from its ray."""
    obs = fisheye.locate(fisheye_image(robot, p), 0, seq=1)
    assert obs.seen and obs.bearing_rad == pytest.approx(math.atan2(p[1], p[0]), abs=0.02)
    err = math.dist((obs.x_m, obs.y_m, obs.z_m), p)
    assert err < 2 * obs.sigma_m and err < 0.1 * math.hypot(*p)  # drawn discs are half a pixel large
    assert obs.z_m > 0.25


def test_fisheye_with_the_seeds_polar_model_gives_the_bearing_only_beyond_its_curve(robot, field, table):
    """The seed's polar model has no ray: beyond its measured curve (here 3 m) only the bearing."""
    from kerberos.world.vision.fisheye_calib import FisheyeCalibration, PolarModel

    drawing = FisheyeBallLocator(robot, field, table)
    uv, xy = [], []
    for k in range(24):
        a, d = k * 2 * math.pi / 24, 0.8 + 2.2 * k / 23
        blob = drawing.ball_blob(fisheye_image(robot, (d * math.cos(a), d * math.sin(a), 0.11)))
        uv.append((blob.cx_px, blob.cy_px))
        xy.append((d * math.cos(a), d * math.sin(a)))
    m = robot.fisheye_model()
    polar = PolarModel.fit(np.array(uv), np.array(xy), (m.cx_px, m.cy_px))
    loc = FisheyeBallLocator(robot, field, table, calibration=FisheyeCalibration("polar", polar=polar))
    near = loc.locate(fisheye_image(robot, (1.5, 1.0, 0.11)), 0, seq=1)
    assert near.seen and math.hypot(near.x_m - 1.5, near.y_m - 1.0) < 0.1
    far = loc.locate(fisheye_image(robot, (1.5, 2.0, 0.85)), 0, seq=2)
    assert not far.seen and far.miss == "in_air"
    assert far.bearing_rad == pytest.approx(math.atan2(2.0, 1.5), abs=0.03)


def test_fisheye_ignores_noise_and_its_own_body(robot, fisheye):
    img = fisheye_image(robot, (1.5, 1.0, 0.11))
    rng = np.random.default_rng(2)
    specks = rng.integers(0, 400, (40, 2))
    img[specks[:, 1], specks[:, 0]] = NOMINAL_BGR[Color.ORANGE]
    obs = fisheye.locate(img, 0, seq=1)
    assert obs.seen and math.hypot(obs.x_m - 1.5, obs.y_m - 1.0) < 0.05
    # an orange patch right under the camera is part of the robot, never the ball
    body = fisheye_image(robot, (0.1, 0.05, 0.11))
    assert not fisheye.locate(body, 0, seq=2).seen
    assert fisheye.valid[200, 200] == 0 and fisheye.valid[200, 360] == 1 and fisheye.valid[0, 0] == 0


def test_fisheye_rejects_a_blob_far_too_small_for_where_it_is(robot, fisheye):
    img = field_image(400, 400)
    img[150:152, 250:252] = NOMINAL_BGR[Color.ORANGE]  # 4 px where a ball would be ~300 px
    assert fisheye.locate(img, 0, seq=1).blob_area_px == 0
    img = field_image(400, 400)
    draw_ball(img, robot.fisheye_model(), g.apply(g.invert(robot.T_robot_fisheye()), np.array([1.0, 0.6, 0.11])))
    assert fisheye.locate(img, 0, seq=1).seen


def test_stereo_and_fisheye_on_rendered_frames(robot, field, table, fisheye):
    # the simulator's renderer: shaded ball, carpet texture, lines, walls, goals, sensor noise
    from kerberos.sim.render import Renderer
    from kerberos.sim.scene import Scene

    renderer = Renderer(field, robot, seed=5)
    stereo = StereoBallLocator(robot, field, table, frame_period_ns=PERIOD_NS)
    keeper, pan = (-4.2, 0.3, math.pi / 2), robot.pan_home_rad
    T_robot_field = g.invert(g.field_from_robot(*keeper))
    left, right = np.empty((240, 320, 3), np.uint8), np.empty((240, 320, 3), np.uint8)
    fish = np.empty((400, 400, 3), np.uint8)
    for k, (dist, lateral) in enumerate([(1.5, 0.2), (3.0, -0.3), (5.0, 0.4)]):
        ball = (keeper[0] + dist, keeper[1] + lateral, 0.11)
        scene = Scene(ball, (0.0, 0.0, 0.0), keeper)
        renderer.render_stereo("left", scene, pan, 0.0, left)
        renderer.render_stereo("right", scene, pan, 0.0, right)
        renderer.render_fisheye(scene, fish)
        p = g.apply(T_robot_field, np.asarray(ball))
        obs = stereo.locate(left, k * 40 * MS, right, k * 40 * MS, pan, pan, seq=k)
        assert obs.seen and _err(obs, p) < 0.1 * obs.distance_m, dist
        f_obs = fisheye.locate(fish, k * 40 * MS, seq=k)
        assert f_obs.seen and math.hypot(f_obs.x_m - p[0], f_obs.y_m - p[1]) < 0.1 * math.hypot(p[0], p[1])


@pytest.mark.parametrize("offset_ms", [3.0, -2.0])
def test_stereo_learns_the_right_cameras_clock_offset_from_a_moving_ball(robot, field, table, offset_ms):
    """The right camera's stamps run ``offset_ms`` off the left's (no board shows that): from
    the rows of a ball moving about the view the locator learns the offset, and its fixes of
    the moving ball get better for it."""
    pan = robot.pan_home_rad

    def at(t):
        return (0.4 * math.sin(2 * math.pi * t / 1.6), -3.0 + 1.2 * math.sin(2 * math.pi * t / 1.1),
                0.11 + 0.3 * abs(math.sin(2 * math.pi * t / 0.9)))

    loc = StereoBallLocator(robot, field, table, frame_period_ns=PERIOD_NS)
    errs = {}
    for k in range(80):
        t_left, t_right = 0.04 * k, 0.04 * k + 0.015
        left, _ = stereo_pair(robot, at(t_left), pan)
        _, right = stereo_pair(robot, at(t_right), pan)
        obs = loc.locate(left, round(t_left * 1e9), right, round((t_right + offset_ms / 1e3) * 1e9), pan, pan, seq=k)
        if obs.seen:
            errs[k] = _err(obs, at(t_left))
    assert loc.clock.offset_ns == pytest.approx(offset_ms * 1e6, abs=300_000)
    first = [e for k, e in errs.items() if k < 20]
    last = [e for k, e in errs.items() if k >= 60]
    assert len(first) >= 15 and len(last) >= 15
    assert sum(last) / len(last) < 0.6 * sum(first) / len(first)


def test_fisheye_finds_the_other_robots_on_rendered_frames(robot, field, table, fisheye):
    from kerberos.sim.render import Renderer
    from kerberos.sim.scene import RobotBox, Scene

    renderer = Renderer(field, robot, seed=7)
    keeper = (-4.15, 0.2, math.pi / 2)
    T_field_robot = g.field_from_robot(*keeper)
    fish = np.empty((400, 400, 3), np.uint8)

    def on_field(local):
        pts = [g.apply(T_field_robot, np.array([x, y, 0.0]))[:2] for x, y in local]
        return [p for p in pts if abs(p[0]) <= field.half_length_m and abs(p[1]) <= field.half_width_m]

    renderer.render_fisheye(Scene((-2.0, -0.5, 0.11), (0.0, 0.0, 0.0), keeper), fish)
    assert on_field(fisheye.locate(fish, 0, seq=1).obstacles_xy_m) == []  # no robot, not even the keeper itself
    placements = [((-2.9, 0.5, 0.4), (-1.6, -1.4, 1.2)), ((-3.4, -0.9, 0.0), (-0.8, 1.3, 2.0), (-2.2, 2.0, 0.7))]
    for k, boxes in enumerate(placements):
        robots = tuple(RobotBox(x, y, th, marker=Color.CYAN if i % 2 else Color.MAGENTA) for i, (x, y, th) in enumerate(boxes))
        renderer.render_fisheye(Scene((-2.0, -0.5, 0.11), (0.0, 0.0, 0.0), keeper, robots), fish)
        obs = fisheye.locate(fish, k, seq=k)
        assert obs.seen  # the ball is found as before
        found = on_field(obs.obstacles_xy_m)
        for x, y, _ in boxes:  # each robot once, its centre within 0.25 m
            assert sum(math.hypot(p[0] - x, p[1] - y) < 0.25 for p in found) == 1, (x, y, found)
        assert len(found) == len(boxes)
    off = FisheyeBallLocator(robot, field, table, robots=False)
    assert off.locate(fish, 9, seq=9).obstacles_xy_m == ()


def test_fisheye_lines_place_the_keeper_on_rendered_frames(robot, field, table, fisheye):
    """The white lines' floor points of rendered fisheye frames, fitted to the field's lines
    (kerberos.world.localization), give the keeper's pose from a prior 10-20 cm and degrees off."""
    from kerberos.sim.render import Renderer
    from kerberos.sim.scene import Scene
    from kerberos.world.localization import FieldLineMap, LocalizationConfig, fit_pose

    renderer = Renderer(field, robot, seed=5)
    lines, cfg = FieldLineMap(field), LocalizationConfig()
    fish = np.empty((400, 400, 3), np.uint8)
    rng = np.random.default_rng(1)
    for _ in range(5):
        keeper = (-4.15 + rng.uniform(-0.1, 0.4), rng.uniform(-1.0, 1.0), math.pi / 2 + rng.uniform(-0.3, 0.3))
        renderer.render_fisheye(Scene((-2.0, -0.5, 0.11), (0.0, 0.0, 0.0), keeper), fish)
        pts = fisheye.line_points(fish)
        assert 40 <= len(pts) <= 160
        prior = (keeper[0] + 0.15 * rng.choice((-1, 1)), keeper[1] + 0.1 * rng.choice((-1, 1)),
                 keeper[2] + math.radians(2.0))
        fit = fit_pose(lines, pts.astype(np.float64), prior, cfg)
        assert fit is not None
        assert math.hypot(fit.x_m - keeper[0], fit.y_m - keeper[1]) < 0.03, (keeper, fit)
        assert abs(math.degrees(fit.theta_rad - keeper[2])) < 1.0
    assert FisheyeBallLocator(robot, field, table, lines=False).line_points(fish).shape == (0, 2)
