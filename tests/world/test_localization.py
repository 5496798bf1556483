"""Self-localisation from the field's lines (seed 4.4.1, 7.2.1): the map, the fit, the correction,
and the RPS and planner that use it."""

import math

import numpy as np
import pytest

from kerberos.world.field import FieldConfig
from kerberos.world.localization import (FieldLineMap, LocalizationConfig, OdometryFix, PoseFit, fit_pose,
                                         line_segments, search_pose)
from kerberos.world.messages import BallObservation, Odometry, WorldState, pack_points_mm, unpack_points_mm
from kerberos.world.planner import Planner, PlannerConfig, base_pose
from kerberos.world.robot import RobotConfig
from kerberos.world.rps import RPS, RPSConfig

FIELD, ROBOT = FieldConfig(), RobotConfig()
CFG = LocalizationConfig()
_BASE = base_pose(FIELD, PlannerConfig())
HOME = (_BASE.x_m, _BASE.y_m, _BASE.theta_rad)
MS = 1_000_000


@pytest.fixture(scope="module")
def lines():
    return FieldLineMap(FIELD)


def seen_points(pose, rng, spacing_m=0.03, reach_m=3.0, noise_m=0.01, outliers=0):
    """Robot-local points on the field's lines within ``reach_m`` of a keeper at ``pose`` (what
    the fisheye would give), with noise and ``outliers`` anywhere around."""
    pts = []
    for (x0, y0), (x1, y1) in line_segments(FIELD):
        n = max(2, int(math.hypot(x1 - x0, y1 - y0) / spacing_m))
        t = np.linspace(0.0, 1.0, n)
        pts.append(np.c_[x0 + t * (x1 - x0), y0 + t * (y1 - y0)])
    a = np.linspace(0, 2 * math.pi, 200)
    r = FIELD.centre_circle_radius_m - FIELD.line_width_m / 2
    pts.append(np.c_[r * np.cos(a), r * np.sin(a)])
    p = np.vstack(pts)
    p = p[np.hypot(p[:, 0] - pose[0], p[:, 1] - pose[1]) < reach_m]
    p = p + rng.normal(0.0, noise_m, p.shape)
    if outliers:
        p = np.vstack([p, np.c_[pose[0] + rng.uniform(-2, 2, outliers), pose[1] + rng.uniform(-2, 2, outliers)]])
    return to_local(pose, p)


def to_local(pose, field_xy):
    x, y, th = pose
    dx, dy = field_xy[:, 0] - x, field_xy[:, 1] - y
    c, s = math.cos(th), math.sin(th)
    return np.c_[c * dx + s * dy, -s * dx + c * dy]


def test_the_map_holds_the_distance_to_the_nearest_line(lines):
    front_x = FIELD.our_goal_line_x_m + FIELD.penalty_area_depth_m - FIELD.line_width_m / 2
    d, gx, gy = lines.lookup(np.array([front_x, front_x + 0.3, front_x - 0.2]), np.array([0.0, 0.0, 0.0]))
    assert d == pytest.approx([0.0, 0.3, 0.2], abs=0.011)
    assert gx[1] == pytest.approx(1.0, abs=0.05) and gx[2] == pytest.approx(-1.0, abs=0.05)  # away from the line
    # the centre circle is a line too
    r = FIELD.centre_circle_radius_m - FIELD.line_width_m / 2 + 0.1
    d, _, _ = lines.lookup(np.array([r * math.cos(0.8)]), np.array([r * math.sin(0.8)]))
    assert d[0] == pytest.approx(0.1, abs=0.011)


@pytest.mark.parametrize("offset", [(0.12, -0.08, 3.0), (-0.15, 0.1, -4.0), (0.05, 0.2, 1.0)])
def test_the_fit_finds_the_pose_the_lines_were_seen_from(lines, offset):
    rng = np.random.default_rng(3)
    truth = (HOME[0] + 0.2, 0.4, HOME[2] + 0.1)
    pts = seen_points(truth, rng, outliers=15)
    prior = (truth[0] + offset[0], truth[1] + offset[1], truth[2] + math.radians(offset[2]))
    fit = fit_pose(lines, pts, prior, CFG)
    assert fit is not None and fit.inliers >= 0.7 * fit.points
    assert math.hypot(fit.x_m - truth[0], fit.y_m - truth[1]) < 0.015
    assert abs(math.degrees(fit.theta_rad - truth[2])) < 0.5
    assert np.all(np.sqrt(np.diag(fit.cov)[:2]) < 0.03)


def test_a_direction_no_line_fixes_is_left_open(lines):
    """Only the penalty area's front line in view: x and the heading are fixed, y is not."""
    rng = np.random.default_rng(4)
    truth = (HOME[0] + 0.4, 0.0, HOME[2])
    front_x = FIELD.our_goal_line_x_m + FIELD.penalty_area_depth_m - FIELD.line_width_m / 2
    ys = np.linspace(-0.8, 0.8, 60)
    pts = to_local(truth, np.c_[front_x + rng.normal(0, 0.01, ys.size), ys])
    fit = fit_pose(lines, pts, (truth[0] + 0.1, truth[1] + 0.1, truth[2]), CFG)
    assert fit is not None
    assert abs(fit.x_m - truth[0]) < 0.015
    sd = np.sqrt(np.diag(fit.cov))
    assert sd[1] > 20 * sd[0]  # y unconstrained


def test_too_few_points_on_lines_give_no_fit(lines):
    rng = np.random.default_rng(5)
    assert fit_pose(lines, seen_points(HOME, rng)[:10], HOME, CFG) is None
    noise = np.c_[rng.uniform(-2, 2, 80), rng.uniform(-2, 2, 80)]  # nothing on a line
    assert fit_pose(lines, noise, HOME, CFG) is None


def test_the_correction_turns_odometry_into_the_field_and_back():
    c, pivot = (0.05, -0.03, math.radians(2.0)), HOME[:2]
    pose = (HOME[0] + 0.3, 0.8, 1.4)
    on_field = OdometryFix.apply(c, pivot, pose)
    assert OdometryFix.invert(c, pivot, on_field) == pytest.approx(pose, abs=1e-12)
    assert OdometryFix.apply(c, pivot, (*pivot, 0.3)) == pytest.approx((pivot[0] + 0.05, pivot[1] - 0.03, 0.3 + c[2]))


def _fit_at(pose, sd=0.01, sd_rad=0.005):
    return PoseFit(*pose, np.diag([sd ** 2, sd ** 2, sd_rad ** 2]), 100, 90, 0.01)


def test_the_correction_follows_the_fits_a_few_millimetres_at_a_time():
    """Odometry 12 cm and 2 degrees off: the correction gets there, never faster than its step limit."""
    fix = OdometryFix(HOME[:2], CFG)
    truth_c = (0.12, -0.05, math.radians(2.0))
    odo = (HOME[0] + 0.2, 0.5, HOME[2])
    fix.drove(5.0, 0.0)  # five metres of driving since the start: the drift may be this much
    last = fix.correction
    for _ in range(200):
        assert fix.update(odo, _fit_at(OdometryFix.apply(truth_c, HOME[:2], odo)))
        c = fix.correction
        assert math.hypot(c[0] - last[0], c[1] - last[1]) <= CFG.max_step_m + 1e-9
        assert abs(c[2] - last[2]) <= math.radians(CFG.max_step_deg) + 1e-9
        last = c
    assert fix.correction == pytest.approx(truth_c, abs=0.005)
    assert fix.counts["fits_used"] == 200


def test_a_fit_far_off_the_correction_is_refused_and_a_run_of_them_reopens_it():
    fix = OdometryFix(HOME[:2], CFG)
    odo = HOME
    wild = _fit_at((HOME[0] + 1.0, HOME[1] - 0.8, HOME[2]))
    assert not fix.update(odo, wild)
    assert fix.correction == (0.0, 0.0, 0.0) and fix.counts["fits_refused"] == 1
    p0 = np.trace(fix.P)
    for _ in range(CFG.reopen_after):
        fix.update(odo, wild)
    assert fix.counts["reopened"] == 1 and np.trace(fix.P) > p0
    assert not fix.update(odo, None) and fix.counts["fits_none"] == 1


def _odo(t_ns, pose):
    return Odometry(t_ns=t_ns, x_m=pose[0], y_m=pose[1], theta_rad=pose[2], v_mps=0.0, omega_radps=0.0,
                    left_mps=0.0, right_mps=0.0)


def _lines_obs(t_ns, pts):
    return BallObservation(source="fisheye", frame_seq=0, t_ns=t_ns, seen=False, x_m=0.0, y_m=0.0, z_m=0.0,
                           distance_m=0.0, bearing_rad=0.0, sigma_m=0.0, blob_area_px=0, disparity_px=0.0,
                           lines_xy_mm=pack_points_mm(pts[:160]))


def test_the_rps_corrects_a_drifted_odometry_by_the_lines_and_the_planner_steers_by_it():
    """The keeper stands at ``truth``; its odometry says 10 cm and 1.5 degrees elsewhere. After two
    seconds of fisheye frames the RPS's pose is the true one, and the drive's target goes out in
    the odometry's frame, so that the keeper drives to where the planner meant on the field."""
    rng = np.random.default_rng(6)
    truth = (HOME[0] + 0.1, 0.3, HOME[2] + 0.02)
    odo_pose = (truth[0] - 0.06, truth[1] + 0.08, truth[2] - math.radians(1.5))
    rps = RPS(FIELD, ROBOT, RPSConfig(), HOME)
    rps.me.fix.drove(6.0, 0.0)  # it has driven a while: odometry this far off is no surprise
    t = 1000 * MS
    for k in range(50):
        rps.on_odometry(_odo(t, odo_pose))
        pts = seen_points(truth, rng, reach_m=2.5)
        state = rps.on_ball(_lines_obs(t, pts[rng.permutation(len(pts))]), t)
        t += 40 * MS
    assert math.hypot(state.self_x_m - truth[0], state.self_y_m - truth[1]) < 0.02
    assert abs(math.degrees(state.self_theta_rad - truth[2])) < 0.3
    c = (state.odom_fix_x_m, state.odom_fix_y_m, state.odom_fix_theta_rad)
    assert c != (0.0, 0.0, 0.0)
    # the planner's target, on the field, goes to the drive in the odometry's frame
    out = Planner(FIELD, ROBOT).decide(state, t)
    on_field = OdometryFix.apply(c, HOME[:2], (out.drive.target_x_m, out.drive.target_y_m, out.drive.target_theta_rad))
    assert on_field[:2] == pytest.approx((out.decision.target_x_m, out.decision.target_y_m), abs=1e-9)


def test_without_localisation_the_pose_is_the_odometry():
    rps = RPS(FIELD, ROBOT, RPSConfig(localization=LocalizationConfig(enabled=False)), HOME)
    rng = np.random.default_rng(7)
    odo_pose = (HOME[0] + 0.1, 0.2, HOME[2])
    t = 1000 * MS
    for _ in range(10):
        rps.on_odometry(_odo(t, odo_pose))
        state = rps.on_ball(_lines_obs(t, seen_points((HOME[0], 0.0, HOME[2]), rng)), t)
        t += 40 * MS
    assert (state.self_x_m, state.self_y_m) == pytest.approx(odo_pose[:2])
    assert (state.odom_fix_x_m, state.odom_fix_y_m, state.odom_fix_theta_rad) == (0.0, 0.0, 0.0)
    assert isinstance(state, WorldState)


@pytest.mark.parametrize("offset", [(0.45, -0.3, -18.0), (-0.35, 0.5, 12.0), (0.2, 0.2, 22.0), (0.55, 0.0, 0.0)])
def test_a_search_finds_a_keeper_far_from_where_it_was_thought(lines, offset):
    """Pushed or put down far off: from a pose half a metre and 20 degrees away, where the fit
    alone does not reach, the search finds the pose the lines were seen from."""
    rng = np.random.default_rng(11)
    truth = (HOME[0] + 0.15, 0.35, HOME[2] + 0.1)
    around = (truth[0] + offset[0], truth[1] + offset[1], truth[2] + math.radians(offset[2]))
    pts = seen_points(truth, rng, reach_m=3.5, outliers=15)
    fit = search_pose(lines, pts[rng.permutation(len(pts))][:160], around, CFG)
    assert fit is not None
    assert math.hypot(fit.x_m - truth[0], fit.y_m - truth[1]) < 0.02
    assert abs(math.degrees(fit.theta_rad - truth[2])) < 0.5


def test_a_view_that_many_poses_explain_is_no_answer(lines):
    """One straight line seen fixes two of the three unknowns: the search gives nothing rather than
    one of the poses along it, and too few points give nothing either."""
    rng = np.random.default_rng(12)
    front_x = FIELD.our_goal_line_x_m + FIELD.penalty_area_depth_m - FIELD.line_width_m / 2
    field_pts = np.c_[np.full(60, front_x), np.linspace(-0.9, 0.9, 60)] + rng.normal(0.0, 0.005, (60, 2))
    truth = (HOME[0] + 0.1, 0.0, HOME[2])
    assert search_pose(lines, to_local(truth, field_pts), (truth[0] + 0.3, 0.2, truth[2] + 0.2), CFG) is None
    assert search_pose(lines, seen_points(truth, rng)[:CFG.min_points - 1], truth, CFG) is None


def test_a_lost_correction_jumps_once_two_searches_agree():
    """No fit taken for ``relocalise_after`` frames: lost. A search's pose is taken only when the
    next search (the keeper may have driven meanwhile) says the same correction."""
    fix = OdometryFix(HOME[:2], CFG)
    truth_c = (0.4, -0.3, math.radians(15.0))
    for _ in range(CFG.relocalise_after - 1):
        fix.update(HOME, None)
        assert not fix.search_due
    fix.update(HOME, None)
    assert fix.search_due
    odo_a, odo_b = HOME, (HOME[0] + 0.1, HOME[1] + 0.2, HOME[2] + 0.1)
    assert not fix.relocalise(odo_a, _fit_at(OdometryFix.apply(truth_c, HOME[:2], odo_a)))
    assert fix.correction == (0.0, 0.0, 0.0)  # one search alone moves nothing
    for _ in range(CFG.search_every):
        fix.update(odo_b, None)
    assert fix.search_due  # searched again every search_every frames while it lasts
    assert fix.relocalise(odo_b, _fit_at(OdometryFix.apply(truth_c, HOME[:2], odo_b)))
    assert fix.correction == pytest.approx(truth_c, abs=1e-9)
    assert fix.counts["relocalised"] == 1 and fix.counts["searches"] == 2 and not fix.search_due
    # a search that disagrees with the one before is not taken
    fix2 = OdometryFix(HOME[:2], CFG)
    assert not fix2.relocalise(HOME, _fit_at(OdometryFix.apply(truth_c, HOME[:2], HOME)))
    assert not fix2.relocalise(HOME, _fit_at(OdometryFix.apply((0.1, 0.3, 0.0), HOME[:2], HOME)))
    assert fix2.correction == (0.0, 0.0, 0.0)


def test_the_rps_finds_a_pushed_keeper_again():
    """An opponent pushed the keeper 0.45 m and 15 degrees while its wheels slipped: its odometry
    still says home. The line fit alone cannot get there; within two seconds of fisheye frames
    the search has, and the RPS's pose is the true one."""
    rng = np.random.default_rng(13)
    truth = (HOME[0] + 0.3, HOME[1] - 0.35, HOME[2] + math.radians(15.0))
    rps = RPS(FIELD, ROBOT, RPSConfig(), HOME)
    t = 1000 * MS
    errors = []
    for k in range(50):
        rps.on_odometry(_odo(t, HOME))
        pts = seen_points(truth, rng, reach_m=3.5, outliers=10)
        state = rps.on_ball(_lines_obs(t, pts[rng.permutation(len(pts))]), t)
        errors.append(math.hypot(state.self_x_m - truth[0], state.self_y_m - truth[1]))
        t += 40 * MS
    assert errors[CFG.relocalise_after - 2] > 0.3  # lost until the search
    assert errors[-1] < 0.02 and abs(math.degrees(state.self_theta_rad - truth[2])) < 0.5
    assert rps.me.fix.counts["relocalised"] == 1


def test_a_typo_in_the_config_is_refused():
    with pytest.raises(ValueError, match="robust_m"):
        LocalizationConfig(robust_m=0.0)
    with pytest.raises(ValueError, match="min_inlier_share"):
        LocalizationConfig(min_inlier_share=1.5)
    with pytest.raises(ValueError, match="relocalise_share"):
        LocalizationConfig(relocalise_share=0.0)


def test_line_points_travel_as_millimetres():
    pts = np.array([[1.2345, -0.5], [-3.0004, 2.9996], [40.0, -40.0]])
    back = unpack_points_mm(pack_points_mm(pts))
    assert back[:2] == pytest.approx(pts[:2], abs=5e-4)
    assert back[2] == pytest.approx([32.767, -32.767])  # clipped, never wrapped
    assert unpack_points_mm(pack_points_mm(pts)[:-1]).shape == (2, 2)  # a torn last point is dropped
