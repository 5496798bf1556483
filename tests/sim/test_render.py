"""The simulator's camera renderer: objects land where the camera models say, depth order holds,
the camera effects behave, and the output is reproducible per seed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kerberos.sim.field_cast import FieldCaster
from kerberos.sim.light import Light
from kerberos.sim.render import Renderer
from kerberos.sim.scene import RobotBox, Scene
from kerberos.world import geometry as g
from kerberos.world.field import NOMINAL_BGR, Color, FieldConfig
from kerberos.world.robot import RobotConfig

FIELD = FieldConfig()
ROBOT = RobotConfig()
KEEPER = (-4.1, 0.3, math.pi / 2)  # on its base line, right side to the field
HOME = ROBOT.pan_home_rad
STILL = (0.0, 0.0, 0.0)
NO_BALL = (0.0, 0.0, -5.0)  # under the floor, which hides it


@pytest.fixture(scope="module")
def renderer() -> Renderer:
    return Renderer(FIELD, ROBOT, seed=7)


@pytest.fixture(scope="module")
def clean() -> Renderer:
    """No sensor noise: rendering is a pure function of the scene."""
    return Renderer(FIELD, ROBOT, seed=7, noise_sigma=0.0)


def stereo(r: Renderer, scene: Scene, cam: str = "left", pan: float = HOME, rate: float = 0.0) -> np.ndarray:
    out = np.zeros((ROBOT.stereo_height_px, ROBOT.stereo_width_px, 3), np.uint8)
    r.render_stereo(cam, scene, pan, rate, out)
    return out


def fisheye(r: Renderer, scene: Scene) -> np.ndarray:
    out = np.zeros((ROBOT.fisheye_size_px, ROBOT.fisheye_size_px, 3), np.uint8)
    r.render_fisheye(scene, out)
    return out


def orange(img: np.ndarray) -> np.ndarray:
    b, gr, rd = (img[..., k].astype(int) for k in range(3))
    return (rd > 140) & (b < 70) & (gr > 40) & (gr < 160) & (rd - gr > 70)


def project(cam: str, point, keeper=KEEPER, pan: float = HOME) -> np.ndarray:
    """Pixel of a field point by the camera models alone (independent of the renderer's code)."""
    T = g.field_from_robot(*keeper)
    if cam == "fisheye":
        T, model = T @ ROBOT.T_robot_fisheye(), ROBOT.fisheye_model()
    else:
        rig = ROBOT.stereo_rig()
        T = T @ ROBOT.T_robot_head(pan) @ (rig.T_head_left() if cam == "left" else rig.T_head_right())
        model = rig.left if cam == "left" else rig.right
    return model.project(g.apply(g.invert(T), np.asarray([point], float)))[0]


def centroid(mask: np.ndarray) -> np.ndarray:
    v, u = np.nonzero(mask)
    return np.array([u.mean(), v.mean()])


@pytest.mark.parametrize("cam", ["left", "right", "fisheye"])
def test_ball_appears_where_the_camera_model_projects_it(renderer, cam):
    ball = (-2.6, -0.4, FIELD.ball_radius_m) if cam == "fisheye" else (-1.0, 0.1, FIELD.ball_radius_m)
    scene = Scene(ball, STILL, KEEPER)
    img = fisheye(renderer, scene) if cam == "fisheye" else stereo(renderer, scene, cam)
    mask = orange(img)
    expected = project(cam, ball)
    assert mask.sum() > 20
    assert np.linalg.norm(centroid(mask) - expected) < 2.0
    if cam != "fisheye":  # disc area matches the ball's angular size (pinhole, near the axis)
        dist = math.dist(ball, renderer.camera_pose(cam, KEEPER, HOME)[:3, 3])
        r_px = ROBOT.stereo_rig().left.fx_px * FIELD.ball_radius_m / dist
        assert mask.sum() == pytest.approx(math.pi * r_px**2, rel=0.25)


def test_robot_between_camera_and_ball_hides_it(renderer):
    ball = (-2.0, 0.0, FIELD.ball_radius_m)
    cam_xy = renderer.camera_pose("left", KEEPER, HOME)[:2, 3]
    mid = (cam_xy + np.array(ball[:2])) / 2
    blocker = RobotBox(float(mid[0]), float(mid[1]), 0.0)
    assert orange(stereo(renderer, Scene(ball, STILL, KEEPER))).sum() > 50
    assert orange(stereo(renderer, Scene(ball, STILL, KEEPER, (blocker,)))).sum() == 0
    assert orange(fisheye(renderer, Scene(ball, STILL, KEEPER, (blocker,)))).sum() == 0
    # the same robot behind the ball hides nothing
    behind = RobotBox(ball[0] + 0.8, ball[1], 0.0)
    assert orange(stereo(renderer, Scene(ball, STILL, KEEPER, (behind,)))).sum() > 50


def test_ball_behind_the_camera_is_not_drawn(renderer):
    ball = (KEEPER[0] - 0.35, KEEPER[1], FIELD.ball_radius_m)  # behind the head, which looks to +x
    assert orange(stereo(renderer, Scene(ball, STILL, KEEPER))).sum() == 0


def test_stereo_view_of_the_field_is_mostly_green(renderer):
    img = stereo(renderer, Scene(NO_BALL, STILL, KEEPER)).astype(int)
    lower = img[img.shape[0] // 2:]
    green = (lower[..., 1] > 100) & (lower[..., 1] - lower[..., 2] > 50) & (lower[..., 1] - lower[..., 0] > 50)
    assert green.mean() > 0.85


def test_goals_have_their_colours_where_they_project(renderer):
    centre = (0.0, 0.0, 0.0)
    looking_at = {+1: (centre, 0.0), -1: (centre, math.pi)}
    for s, color in ((+1, FIELD.their_goal_color_class()), (-1, FIELD.our_goal_color_class())):
        keeper, pan = looking_at[s]
        img = stereo(renderer, Scene((0.0, 2.0, 0.11), STILL, keeper), pan=pan)
        back = (s * (FIELD.half_length_m + FIELD.goal_depth_m), 0.0, 0.5)
        u, v = np.round(project("left", back, keeper, pan)).astype(int)
        patch = img[v - 2:v + 3, u - 2:u + 3].reshape(-1, 3).mean(axis=0)
        # shading scales the colour, so compare directions in BGR space
        cos = {c: patch @ NOMINAL_BGR[c] / np.linalg.norm(patch) / np.linalg.norm(NOMINAL_BGR[c])
               for c in (Color.BLUE, Color.YELLOW, Color.WHITE, Color.GREEN)}
        assert max(cos, key=cos.get) == color and cos[color] > 0.99, (color, patch)
        assert 0.7 * np.linalg.norm(NOMINAL_BGR[color]) < np.linalg.norm(patch)


def test_centre_line_is_white_in_the_fisheye(clean):
    img = fisheye(clean, Scene((3.0, 2.0, 0.11), STILL, (0.0, 0.0, 0.0))).astype(int)
    for x, y, white in ((0.0, 1.3, True), (0.0, -1.6, True), (1.4, 0.3, False), (-1.6, -0.3, False)):
        u, v = np.round(project("fisheye", (x, y, 0.0), (0.0, 0.0, 0.0))).astype(int)
        px = img[v - 1:v + 2, u - 1:u + 2].reshape(-1, 3)
        assert (px.min(axis=1) > 170).any() == white, (x, y, px)


def test_own_body_covers_the_fisheye_centre_and_outside_the_lens_is_black(renderer):
    img = fisheye(renderer, Scene((-3.9, 0.3, 0.11), STILL, KEEPER))  # ball right under the camera
    c = ROBOT.fisheye_size_px // 2
    centre = img[c - 40:c + 40, c - 40:c + 40]
    assert centre.max(axis=2).mean() < 45 and orange(img).sum() == 0
    assert img[:5, :5].max() == 0 and img[-5:, -5:].max() == 0


def test_same_seed_same_images_other_seed_other_noise():
    scene = Scene((-2.6, -0.4, 0.11), (-2.0, 1.0, 0.0), KEEPER, (RobotBox(-1.0, 0.8, 0.3),))
    a, b, c = (Renderer(FIELD, ROBOT, seed=s) for s in (3, 3, 4))
    img_a, img_b, img_c = (stereo(r, scene) for r in (a, b, c))
    assert np.array_equal(img_a, img_b)
    assert np.array_equal(fisheye(a, scene), fisheye(b, scene))
    diff = np.abs(img_a.astype(int) - img_c)
    assert diff.mean() > 1.0 and np.median(diff) < 15  # noise, not a different picture
    assert not np.array_equal(stereo(a, scene), img_a)  # a new noise window every frame


def test_fast_pan_smears_the_stereo_image_slow_pan_does_not(clean):
    scene = Scene((-2.6, -0.4, 0.11), STILL, KEEPER, (RobotBox(-1.0, 0.8, 0.3),))
    still = stereo(clean, scene).astype(float)
    slow = stereo(clean, scene, rate=0.2).astype(float)  # 0.55 px over the exposure
    fast = stereo(clean, scene, rate=4.0).astype(float)  # about 11 px

    def edge(img, axis):  # the sharpest steps between neighbours along an axis
        return np.percentile(np.abs(np.diff(img, axis=axis)).max(axis=2), 99.9)

    assert np.array_equal(still, slow)
    assert edge(fast, 1) < 0.3 * edge(still, 1)  # vertical edges smeared sideways
    assert edge(fast, 0) > 0.7 * edge(still, 0)  # horizontal edges stay sharp


def test_fast_ball_is_blurred_along_its_motion(clean):
    ball = (-2.6, 0.3, FIELD.ball_radius_m)
    still = orange(stereo(clean, Scene(ball, STILL, KEEPER)))
    moving = stereo(clean, Scene(ball, (0.0, 12.0, 0.0), KEEPER))  # sideways across the image
    empty = stereo(clean, Scene(NO_BALL, STILL, KEEPER))
    streak = np.abs(moving.astype(int) - empty).sum(axis=2) > 40  # wherever the ball left a trace

    def extent(mask, axis):
        return np.ptp(np.nonzero(mask)[axis])

    assert extent(streak, 1) > extent(still, 1) + 6
    assert abs(extent(streak, 0) - extent(still, 0)) <= 3
    assert orange(moving).sum() < still.sum()  # smeared: fewer pixels keep the full ball colour


def test_fast_field_cast_matches_brute_force():
    caster = FieldCaster(FIELD, np.random.default_rng(0))
    rays = ROBOT.fisheye_model().pixel_rays().reshape(-1, 3)
    rays = rays[np.isfinite(rays).all(axis=1)].T.astype(np.float32)
    for keeper in (KEEPER, (4.2, -1.9, 2.0), (0.5, 2.3, -0.4)):
        T = g.field_from_robot(*keeper) @ ROBOT.T_robot_fisheye()
        d = T[:3, :3].astype(np.float32) @ rays
        out = []
        for brute in (False, True):
            col, depth = np.empty(d.shape[1], np.uint32), np.empty(d.shape[1], np.float32)
            caster.cast(T[:3, 3], d, 0.008, col, depth, brute_force=brute)
            out.append((col.view(np.uint8).reshape(-1, 4)[:, :3].astype(int), depth))
        (c_fast, d_fast), (c_ref, d_ref) = out
        same = np.abs(c_fast - c_ref).max(axis=1) < 30
        assert same.mean() > 0.995
        finite = np.isfinite(d_ref)
        assert np.array_equal(finite, np.isfinite(d_fast))
        assert (np.abs(d_fast[finite] - d_ref[finite]) < 1e-3 * d_ref[finite] + 1e-4).mean() > 0.995


def test_writes_into_a_view_and_rejects_bad_arguments(renderer):
    shared = np.zeros((2, ROBOT.stereo_height_px, ROBOT.stereo_width_px, 3), np.uint8)
    renderer.render_stereo("right", Scene((-2.6, -0.4, 0.11), STILL, KEEPER), HOME, 0.0, shared[1])
    assert shared[0].max() == 0 and shared[1].mean() > 40
    with pytest.raises(ValueError):
        renderer.render_stereo("middle", Scene((0, 0, 0.11), STILL, KEEPER), HOME, 0.0, shared[0])
    with pytest.raises(ValueError):
        renderer.render_fisheye(Scene((0, 0, 0.11), STILL, KEEPER), shared[0])


def test_a_camera_standing_still_renders_as_if_cast_anew():
    """While a pose repeats the renderer reuses its static field (kerberos.sim.render._Still):
    every frame must come out exactly as from a renderer that casts every frame, under an
    uneven hall light, with a ball moving past a robot and blurred, on both camera kinds."""
    light = Light.draw(5)
    cached, fresh = (Renderer(FIELD, ROBOT, seed=7, noise_sigma=0.0, light=light) for _ in range(2))
    elsewhere = Scene(NO_BALL, STILL, (-3.0, -1.0, 0.4))
    for k in range(6):  # the ball crosses in front of and behind the robot, fast enough to blur
        ball = (-2.9 + 0.25 * k, -0.9 + 0.3 * k, 0.11 if k % 2 else 0.3)
        scene = Scene(ball, (6.0, 7.0, 0.0), KEEPER, (RobotBox(-2.2, -0.1, 0.3 * k),))
        for render in (lambda r, s: stereo(r, s, "right"), fisheye):
            got = render(cached, scene)
            want = render(fresh, scene)
            render(fresh, elsewhere)  # the reference never sees one pose twice in a row
            assert np.array_equal(got, want), f"frame {k}"
    views = cached._views
    assert views["right"].still is not None and views["fisheye"].still is not None  # the cache was used
    assert fresh._views["right"].still is None
