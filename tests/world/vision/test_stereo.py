import math

import cv2
import numpy as np
import pytest

from kerberos.world import geometry as g
from kerberos.world.cameras import PinholeModel, StereoRig
from kerberos.world.vision import stereo as st
from kerberos.world.vision.blobs import Blob, find_blobs
from kerberos.config import VisionConfig


PERIOD_NS = VisionConfig().frame_period_ns
GAP = 2 * PERIOD_NS

def _point_blob(u, v, half=3):
    return Blob(50, float(u), float(v), int(u) - half, int(v) - half, int(u) + half, int(v) + half, 90.0)


def _rectified_pair(rig, p_head):
    rect = rig.rectification()
    out = []
    for cam, t_head_cam, R, P in ((rig.left, rig.T_head_left(), rect["R1"], rect["P1"]),
                                  (rig.right, rig.T_head_right(), rect["R2"], rect["P2"])):
        uv = cam.project(g.apply(g.invert(t_head_cam), p_head)[None])[0]
        if not (0 <= uv[0] < cam.width_px and 0 <= uv[1] < cam.height_px):
            return None
        out.append(st.rectify_blob(_point_blob(*uv), cam, R, P))
    return out


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (0.01, -0.02, 0.015)])
def test_triangulation_recovers_points_projected_through_the_rig(robot, rpy):
    base = robot.stereo_rig()
    rig = StereoRig(base.left, base.right, base.baseline_m, right_rpy_rad=rpy)
    rect = rig.rectification()
    rng = np.random.default_rng(5)
    checked = 0
    for p_head in rng.uniform([0.5, -3.0, -1.5], [9.0, 3.0, 1.5], (400, 3)):
        pair = _rectified_pair(rig, p_head)
        if pair is None:
            continue
        fix = st.stereo_fix(*pair, rect["P1"], rect["P2"])
        est = st.head_point_from_rectified(fix.p_rect, rig)
        assert np.linalg.norm(est - p_head) < 1e-4 * np.linalg.norm(p_head)
        assert fix.occlusion == "none" and fix.disparity_px > 0
        checked += 1
    assert checked > 50


def test_equation_8_and_non_positive_disparity(robot):
    rect = robot.stereo_rig().rectification()
    P1, P2 = rect["P1"], rect["P2"]
    f, b = P1[0, 0], -P2[0, 3] / P2[0, 0]
    p, d = st.triangulate(P1[0, 2] + 10.0, P1[1, 2], P1[0, 2] + 2.0, P1, P2)
    assert d == pytest.approx(8.0) and p[2] == pytest.approx(f * b / 8.0)
    assert p[0] == pytest.approx(10.0 * p[2] / f) and p[1] == pytest.approx(0.0)
    p, d = st.triangulate(100.0, 100.0, 101.0, P1, P2)
    assert d < 0 and np.isnan(p).all()


def test_quantisation_error_model_matches_the_seed(robot):
    rect = robot.stereo_rig().rectification()
    f, b = rect["P1"][0, 0], -rect["P2"][0, 3] / rect["P2"][0, 0]
    # seed 4.3.2: half a pixel is ~1 cm at 50 cm and ~1 m at 8 m
    assert 0.002 < st.disparity_sigma_m(0.5, f, b, 0.5) < 0.02
    assert 0.5 < st.disparity_sigma_m(8.0, f, b, 0.5) < 2.0
    assert st.disparity_sigma_m(8.0, f, b) == pytest.approx(4 * st.disparity_sigma_m(4.0, f, b))


def test_interpolate_ray_moves_the_right_ray_to_the_left_capture_time():
    o = np.zeros(3)
    d0, d1 = np.array([1.0, 0.0, 0.0]), np.array([1.0, 0.1, 0.0]) / math.hypot(1.0, 0.1)
    prev, cur = (0, o, d0), (40_000_000, o + [0.0, 0.01, 0.0], d1)
    oo, dd = st.interpolate_ray(20_000_000, prev, cur, GAP)
    assert oo == pytest.approx([0.0, 0.005, 0.0]) and np.linalg.norm(dd) == pytest.approx(1.0)
    assert math.atan2(dd[1], dd[0]) == pytest.approx(math.atan2(0.05, 1.0), abs=2e-3)
    # never more than one frame interval away from the newest ray
    far, _ = st.interpolate_ray(400_000_000, prev, cur, GAP)
    assert far == pytest.approx([0.0, 0.02, 0.0])
    assert st.interpolate_ray(20_000_000, None, cur, GAP)[0] is cur[1]
    assert st.interpolate_ray(20_000_000, (-50_000_000, o, d0), cur, GAP)[0] is cur[1]  # too old


def test_closest_point_of_two_rays_and_rays_that_do_not_meet():
    p, gap = st.closest_point(np.array([0.0, 0.06, 0.0]), np.array([1.0, -0.06, 0.0]) / math.hypot(1, 0.06),
                              np.array([0.0, -0.06, 0.0]), np.array([1.0, 0.06, 0.0]) / math.hypot(1, 0.06))
    assert p == pytest.approx([1.0, 0.0, 0.0]) and gap == pytest.approx(0.0, abs=1e-12)
    parallel = np.array([1.0, 0.0, 0.0])
    assert st.closest_point(np.zeros(3), parallel, np.ones(3), parallel) == (None, math.inf)
    behind = st.closest_point(np.zeros(3), parallel, np.array([-2.0, 1.0, 0.0]), np.array([0.0, -1.0, 0.0]))
    assert behind == (None, math.inf)


def test_ray_intersection_agrees_with_the_seeds_rectified_equation_8(robot):
    from kerberos.world.vision.locate import StereoBallLocator
    from kerberos.world.vision.colors import ColorTable
    from kerberos.world.field import FieldConfig
    loc = StereoBallLocator(robot, FieldConfig(), ColorTable.from_hsv(), frame_period_ns=PERIOD_NS)
    rig, rect = loc.rig, loc.rig.rectification()
    p_head = np.array([3.0, 0.4, -0.3])
    pix = [m.project(g.apply(g.invert(T), p_head[None])) for m, T in
           ((rig.left, rig.T_head_left()), (rig.right, rig.T_head_right()))]
    rl, rr = (st.rectify_blob(_blob_at(u), cam, R, P) for u, cam, R, P in
              ((pix[0][0], rig.left, rect["R1"], rect["P1"]), (pix[1][0], rig.right, rect["R2"], rect["P2"])))
    seed = st.head_point_from_rectified(st.stereo_fix(rl, rr, rect["P1"], rect["P2"]).p_rect, rig)
    pan = 0.0
    o_l, d_l = loc._ray(rl.u_px, rl.v_px, loc._Pinv1, loc._R1, loc._T_head_left, pan)
    o_r, d_r = loc._ray(rr.u_px, rr.v_px, loc._Pinv2, loc._R2, loc._T_head_right, pan)
    ray, _ = st.closest_point(o_l, d_l, o_r, d_r)
    assert g.apply(g.invert(robot.T_robot_head(pan)), ray[None])[0] == pytest.approx(seed, abs=1e-6)
    assert seed == pytest.approx(p_head, abs=1e-6)


def _blob_at(uv):
    from kerberos.world.vision.blobs import Blob
    u, v = float(uv[0]), float(uv[1])
    return Blob(100, u, v, int(u) - 5, int(v) - 5, int(u) + 5, int(v) + 5, 90.0)


def _rb(u, left, right, touches_left=False, touches_right=False):
    return st.RectifiedBlob(u, 100.0, left, right, touches_left, touches_right)


def test_occlusion_side_rules():
    ball_l = _rb(100.0, 90.0, 110.0)
    assert st.occlusion_side(ball_l, _rb(90.5, 80.0, 101.0)) == "none"
    # nearer occluder: the hidden edge has the larger disparity
    assert st.occlusion_side(ball_l, _rb(85.0, 80.0, 90.0)) == "right"  # W_l > W_r
    assert st.occlusion_side(_rb(105.0, 100.0, 110.0), _rb(90.0, 80.0, 100.0)) == "left"  # W_r > W_l
    # the image border clips the right image's ball on the left, though W_l > W_r
    assert st.occlusion_side(ball_l, _rb(95.0, 90.0, 100.0, touches_left=True)) == "left"
    assert st.occlusion_side(_rb(100.0, 95.0, 105.0, touches_right=True), _rb(90.0, 80.0, 100.0)) == "right"


def test_equation_10_shifts_the_right_centre_by_half_the_width_difference():
    left, right = _rb(100.0, 90.0, 110.0), _rb(85.0, 80.0, 90.0)
    assert st.corrected_right_u(left, right, "right") == pytest.approx(90.0)
    assert st.corrected_right_u(left, right, "left") == pytest.approx(80.0)
    assert st.corrected_right_u(left, right, "none") == 85.0


# --- drawn discs on an ideal rig (no distortion): a nearer box hides part of the ball ------

_RIG = StereoRig(PinholeModel.from_fov(320, 240, 60.0), PinholeModel.from_fov(320, 240, 60.0), 0.12)


def _project(p_left, right: bool):
    cam = _RIG.right if right else _RIG.left
    p = g.apply(_RIG.T_right_left(), p_left) if right else p_left
    return cam.project(np.asarray(p)[None])[0]


def _ball_masks(ball_left_cam, radius_m, occluder_x_m=None, occluder_z_m=None, hide_right_of=True):
    masks = []
    for right in (False, True):
        m = np.zeros((240, 320), np.uint8)
        u, v = _project(ball_left_cam, right)
        r_px = _RIG.left.fx_px * radius_m / ball_left_cam[2]
        cv2.circle(m, (round(u * 16), round(v * 16)), round(r_px * 16), 1, -1, cv2.LINE_8, shift=4)
        if occluder_x_m is not None:
            edge = _project([occluder_x_m, ball_left_cam[1], occluder_z_m], right)[0]
            if hide_right_of:
                m[:, max(0, int(math.ceil(edge))):] = 0
            else:
                m[:, :max(0, int(math.ceil(edge)))] = 0
        masks.append(m)
    return masks


def _z_errors(masks, z_true):
    rect = _RIG.rectification()
    blobs = [find_blobs(m)[0] for m in masks]
    rl = st.rectify_blob(blobs[0], _RIG.left, rect["R1"], rect["P1"])
    rr = st.rectify_blob(blobs[1], _RIG.right, rect["R2"], rect["P2"])
    fixed = st.stereo_fix(rl, rr, rect["P1"], rect["P2"])
    raw = st.stereo_fix(rl, rr, rect["P1"], rect["P2"], min_diff_px=math.inf)
    return abs(fixed.p_rect[2] - z_true), abs(raw.p_rect[2] - z_true), fixed.occlusion


# ball 2 m away, 30 px wide, disparity 17 px; box edge 1.5 m away, 5 px off the ball centre
@pytest.mark.parametrize("occluder_x_m, hide_right_of, side", [(0.0644, True, "right"), (0.0103, False, "left")])
def test_occlusion_correction_on_drawn_discs(occluder_x_m, hide_right_of, side):
    ball = np.array([0.05, 0.0, 2.0])
    masks = _ball_masks(ball, 0.11, occluder_x_m, 1.5, hide_right_of)
    widths = [find_blobs(m)[0].width_px for m in masks]
    assert (widths[0] > widths[1]) == (side == "right")
    fixed_err, raw_err, found = _z_errors(masks, ball[2])
    assert found == side
    assert raw_err > 0.1 and fixed_err < 0.5 * raw_err


def test_occlusion_correction_at_the_image_border():
    # far left in the view: the right camera sees the ball cut by its image's left border
    ball = np.array([-1.108, 0.0, 2.2])
    masks = _ball_masks(ball, 0.11)
    assert find_blobs(masks[1])[0].x0 == 0 and find_blobs(masks[0])[0].x0 > 0
    fixed_err, raw_err, found = _z_errors(masks, ball[2])
    assert found == "left" and raw_err > 0.1 and fixed_err < 0.5 * raw_err


def test_expected_diameter():
    assert st.expected_diameter_px(2.0, 300.0, 0.11) == pytest.approx(2 * 300 * math.tan(math.asin(0.055)))
    assert st.expected_diameter_px(0.1, 300.0, 0.11) == math.inf


def test_the_clock_offset_is_the_slope_of_row_difference_against_row_rate():
    """Rows of a moving ball: the right image's row, moved to the left capture on the right's
    own stamps, differs from the left's by rate x offset; a constant difference (what the
    rectification leaves) does not move the slope, slow rows are no evidence."""
    rng = np.random.default_rng(4)
    est = st.ClockOffsetEstimator(min_pairs=20)
    for _ in range(5):
        est.add(10.0, 3.0)  # under min_rate_pxps: ignored
    assert est.pairs == 0 and est.offset_ns == 0
    for i in range(19):
        rate = rng.uniform(-400.0, 400.0)
        est.add(rate, 0.3 + rate * 0.002 + rng.normal(0.0, 0.1))
    assert est.offset_ns == 0  # not before min_pairs
    for i in range(200):
        rate = rng.uniform(-400.0, 400.0)
        est.add(rate, 0.3 + rate * 0.002 + rng.normal(0.0, 0.1))
    assert est.offset_ns == pytest.approx(2_000_000, abs=150_000)
    for i in range(2000):  # the clock drifts: followed
        rate = rng.uniform(-400.0, 400.0)
        est.add(rate, rate * -0.001 + rng.normal(0.0, 0.1))
    assert est.offset_ns == pytest.approx(-1_000_000, abs=150_000)
    for i in range(100):  # never beyond the limit
        est.add(100.0 * (1 + i % 3), 100.0 * (1 + i % 3) * 0.05)
    assert est.offset_ns == est.limit_ns
