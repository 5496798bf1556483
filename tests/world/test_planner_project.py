"""The project's decisions: each situation of the table and its transitions on hand-built world states."""

import dataclasses
import math

import numpy as np
import pytest

from kerberos.world import ballistics as bl
from kerberos.world.base_line import BaseLine
from kerberos.world.field import FieldConfig
from kerberos.world.messages import WorldState
from kerberos.world.planner import PROJECT_SITUATIONS, Planner, PlannerConfig, base_line
from kerberos.world.robot import RobotConfig

MS = 1_000_000
T0 = 50_000 * MS
FIELD, ROBOT = FieldConfig(), RobotConfig()
CFG = PlannerConfig()
LINE = base_line(FIELD, CFG)
BASE_X = LINE.x_m
R = FIELD.ball_radius_m
HALF = ROBOT.body_width_m / 2


def ws(t_ns=T0, ball=None, v=(0.0, 0.0, 0.0), z=R, moving=None, me=(BASE_X, 0.0), pan=-math.pi / 2,
       var=(1e-4, 1e-3)):
    """A world state: ball at field ``ball`` (None: unknown), velocity ``v``, keeper at ``me``.

    ``var``: the ball's position and velocity variance per axis (m^2, m^2/s^2).
    """
    valid = ball is not None
    bx, by = ball if valid else (0.0, 0.0)
    vp, vv = var
    return WorldState(
        t_ns=t_ns, obs_source="stereo" if valid else "none", obs_frame_seq=3, ball_valid=valid,
        ball_source="stereo" if valid else "none", ball_x_m=bx, ball_y_m=by, ball_z_m=z,
        ball_vx_mps=v[0], ball_vy_mps=v[1], ball_vz_mps=v[2],
        ball_moving=(any(v)) if moving is None else moving,
        ball_ttl_s=0.4 if valid else -1.0, ball_age_s=0.02, self_x_m=me[0], self_y_m=me[1],
        self_theta_rad=math.pi / 2, self_v_mps=0.0, pan_rad=pan,
        cause_camera="left" if valid else "none", cause_seq=3, cause_t_ns=t_ns,
        ball_var_x_m2=vp, ball_var_y_m2=vp, ball_var_z_m2=vp, ball_var_vx_m2ps2=vv, ball_var_vy_m2ps2=vv,
        ball_var_vz_m2ps2=vv, ball_track_age_s=0.3, ball_track_points=10)


def planner(**cfg):
    return Planner(FIELD, ROBOT, PlannerConfig(**cfg))


def shot_at(y_goal, from_x=-2.0, from_y=0.0, speed=4.0):
    """Ball position and velocity of a ground shot from (from_x, from_y) crossing the goal line at y_goal."""
    dx, dy = FIELD.our_goal_line_x_m - from_x, y_goal - from_y
    d = math.hypot(dx, dy)
    return (from_x, from_y), (speed * dx / d, speed * dy / d, 0.0)


def test_the_table_and_its_order():
    assert [s.name for s in PROJECT_SITUATIONS] == ["unknown", "stuck", "behind", "shot", "far"]


def test_unknown_holds_then_goes_to_the_base_position():
    p = planner(unknown_timeout_s=1.0)
    out = p.decide(ws(me=(BASE_X, 0.4)), T0)
    assert out.decision.situation == "unknown" and out.drive.mode == "stop"
    out = p.decide(ws(me=(BASE_X, 0.4)), T0 + 1100 * MS)
    assert out.drive.mode == "position" and out.drive.target_y_m == 0.0


@pytest.mark.parametrize("ball", [(0.0, 0.0), (-2.0, 1.5), (-1.0, -2.0)])
def test_far_ball_on_the_bisector_of_the_goals_angle(ball):
    out = planner().decide(ws(ball=ball), T0)
    a = math.atan2(1.0 - ball[1], -4.5 - ball[0])
    b = math.atan2(-1.0 - ball[1], -4.5 - ball[0])
    mid = (a + b) / 2
    y = ball[1] + math.tan(mid) * (BASE_X - ball[0])
    assert out.decision.situation == "far" and out.drive.mode == "position"
    assert out.drive.target_y_m == pytest.approx(LINE.clamp_y(y), abs=1e-6)
    assert out.drive.target_x_m == pytest.approx(LINE.x_at(out.drive.target_y_m))


def test_far_target_holds_inside_its_dead_band():
    p = planner(far_dead_band_m=0.04)
    first = p.decide(ws(ball=(-1.0, 1.0)), T0).drive.target_y_m
    assert p.decide(ws(ball=(-1.0, 1.1)), T0 + 20 * MS).drive.target_y_m == first  # moves ~2 cm
    # one frame far off is a stray one (the median of the last five); three are a move
    assert p.decide(ws(ball=(-1.0, 1.6)), T0 + 40 * MS).drive.target_y_m == first
    moved = [p.decide(ws(ball=(-1.0, 1.6)), T0 + k * 20 * MS).drive.target_y_m for k in (3, 4)][-1]
    assert moved > first + 0.04


def test_no_gap_between_keeper_and_post_at_the_ends_of_the_base_line():
    """7.1: a ball pushed between keeper and post. At its ends the keeper's side reaches past the
    post and less than a ball fits behind it; the line can bend back there (``curve_depth_m``)."""
    end = LINE.half_length_m
    post_inner = FIELD.half_goal_width_m - FIELD.post_radius_m
    assert end + HALF >= post_inner  # its side reaches the post
    behind = LINE.x_at(end) - HALF - FIELD.our_goal_line_x_m
    assert behind < 2 * R  # no ball passes behind it there
    out = planner().decide(ws(ball=(-4.0, 2.2)), T0)  # a ball on the wing: the end of the line
    assert out.drive.target_y_m == pytest.approx(end)
    bent = base_line(FIELD, PlannerConfig(curve_depth_m=0.08, curve_length_m=0.3))
    assert bent.x_at(end) == pytest.approx(BASE_X - 0.08) and bent.x_at(0.3) == BASE_X
    assert BASE_X - 0.08 < bent.x_at(end - 0.1) < BASE_X
    out = planner(curve_depth_m=0.08).decide(ws(ball=(-4.0, 2.2)), T0)
    assert out.drive.target_x_m == pytest.approx(BASE_X - 0.08)


def test_a_coming_shot_is_met_where_it_crosses_and_far_takes_over_when_it_turns_away():
    p = planner()
    ball, v = shot_at(0.5)
    out = p.decide(ws(ball=ball, v=v), T0)
    assert out.decision.situation == "shot" and out.drive.mode == "fast"
    # centred where the ball meets the body's front (ball centre one radius off it)
    front = BASE_X + HALF + R
    y_front = 0.5 + v[1] / v[0] * (front - FIELD.our_goal_line_x_m)
    assert out.drive.target_y_m == pytest.approx(y_front, abs=0.03)
    assert 0.0 < out.decision.intercept_t_s < 1.0
    out = p.decide(ws(ball=ball, v=(2.0, 0.0, 0.0)), T0 + 20 * MS)  # kicked away
    assert out.decision.situation == "far"


def test_a_shot_that_meets_a_robot_on_its_way_is_met_from_the_bisector_at_that_robot():
    ball, v = shot_at(0.6, from_x=0.0, from_y=-1.5, speed=5.0)
    t_robot = 0.6  # the path passes a robot standing there, 0.3 m beside its line
    ox, oy = ball[0] + v[0] * t_robot, ball[1] + v[1] * t_robot + 0.3
    state = dataclasses.replace(ws(ball=ball, v=v), obstacles_xy_m=((ox, oy), (1.0, 2.0)))
    hedged = planner().decide(state, T0)
    plain = planner().decide(ws(ball=ball, v=v), T0)
    off = planner(deflect_hedge=False).decide(state, T0)
    assert hedged.decision.situation == plain.decision.situation == "shot"
    met = (ball[0] + v[0] * t_robot, ball[1] + v[1] * t_robot)
    assert hedged.drive.target_y_m == pytest.approx(LINE.bisector_y(*met, FIELD.half_goal_width_m), abs=0.02)
    assert hedged.drive.mode == "fast" and abs(hedged.drive.target_y_m - plain.drive.target_y_m) > 0.15
    assert off.drive.target_y_m == pytest.approx(plain.drive.target_y_m)
    # a robot beside the path, behind the ball, or beyond the goal line is no deflector
    for robot in ((ox, oy + 0.8), (ball[0] + 0.5, ball[1]), (FIELD.our_goal_line_x_m - 0.5, 0.9)):
        out = planner().decide(dataclasses.replace(ws(ball=ball, v=v), obstacles_xy_m=(robot,)), T0)
        assert out.drive.target_y_m == pytest.approx(plain.drive.target_y_m), robot


def test_a_restarting_track_holds_the_shot_only_where_the_shots_ball_went_on():
    """A rebound or a deflection restarts the track where the ball was: the shot is held while
    the new track is too young to fit. A ball put down elsewhere (for the next shot, seen in the
    suite's stagings) is no continuation: the shot's target is not held for it."""
    def young(ball):
        s = ws(t_ns=T0 + 40 * MS, ball=ball, moving=False)
        return dataclasses.replace(s, ball_track_points=1)

    ball, v = shot_at(0.5)
    p = planner()
    assert p.decide(ws(ball=ball, v=v), T0).decision.situation == "shot"
    near = (ball[0] + v[0] * 0.04 + 0.1, ball[1] + v[1] * 0.04 - 0.1)  # deflected: off its old line
    assert p.decide(young(near), T0 + 40 * MS).decision.situation == "shot"
    p = planner()
    p.decide(ws(ball=ball, v=v), T0)
    out = p.decide(young((-1.0, 1.5)), T0 + 40 * MS)  # put down 1.8 m away
    assert out.decision.situation == "far"


def _crossing_s(x, v):
    c = bl.crossing_x((0.0, x, 0.0, R, -v, 0.0, 0.0), FIELD.our_goal_line_x_m, R, bl.BallisticsConfig())
    return math.inf if c is None else c[0]


def test_a_slow_ball_far_out_is_no_shot_until_its_crossing_is_within_the_horizon():
    p = planner(shot_horizon_s=2.0, shot_horizon_hysteresis_s=0.4)
    v = 3.0
    xs = {round(x, 2): _crossing_s(x, v) for x in np.arange(-3.0, 1.5, 0.05)}
    x_far = min(x for x, t in xs.items() if t > 2.4 + 0.05)
    x_between = max(x for x, t in xs.items() if 2.05 < t < 2.35)
    x_near = max(x for x, t in xs.items() if t < 1.95)
    assert p.decide(ws(ball=(x_far, 0.0), v=(-v, 0.0, 0.0)), T0).decision.situation == "far"
    assert p.decide(ws(ball=(x_between, 0.0), v=(-v, 0.0, 0.0)), T0).decision.situation == "far"
    assert p.decide(ws(ball=(x_near, 0.0), v=(-v, 0.0, 0.0)), T0).decision.situation == "shot"
    # hysteresis: a little over the horizon again, it stays a shot; well over, it is far again
    assert p.decide(ws(ball=(x_between, 0.0), v=(-v, 0.0, 0.0)), T0).decision.situation == "shot"
    assert p.decide(ws(ball=(x_far, 0.0), v=(-v, 0.0, 0.0)), T0).decision.situation == "far"
    # a ball that stops short of the goal line is no shot
    assert p.decide(ws(ball=(-3.0, 0.0), v=(-1.0, 0.0, 0.0)), T0).decision.situation == "far"


def test_a_velocity_inside_its_own_noise_is_no_shot():
    """A still ball's track reports a small speed now and then; its variance says it is noise."""
    noisy = ws(ball=(-3.0, 0.0), v=(-0.5, 0.1, 0.0), var=(1e-3, 0.16))  # sigma 0.4 m/s
    sure = ws(ball=(-3.0, 0.0), v=(-2.5, 0.1, 0.0), var=(1e-3, 0.16))
    assert planner().decide(noisy, T0).decision.situation == "far"
    assert planner().decide(sure, T0).decision.situation == "shot"


def test_a_shot_wide_of_the_post_is_no_shot():
    ball, v = shot_at(1.8)
    assert planner().decide(ws(ball=ball, v=v), T0).decision.situation == "far"


def test_the_likely_crossing_interval_is_covered_not_its_middle():
    """Near the post, an uncertain crossing moves the keeper inside: only the part of the
    interval inside the goal matters; a sure one is met where it crosses (clamped)."""
    ball, v = shot_at(0.95, from_x=-1.5, from_y=0.3)
    sure = planner().decide(ws(ball=ball, v=v, var=(1e-5, 1e-5)), T0).drive.target_y_m
    unsure = planner().decide(ws(ball=ball, v=v, var=(0.02, 0.5)), T0).drive.target_y_m
    front = BASE_X + HALF + R
    y_front = 0.95 + v[1] / v[0] * (front - FIELD.our_goal_line_x_m)
    assert abs(sure - y_front) < HALF + R - 0.1  # the sure one is blocked well inside the body
    assert unsure < sure - 0.05  # the unsure one: half its interval is outside the post


def test_a_lob_over_the_keeper_is_met_where_it_comes_down_under_the_bar():
    # from (-2, 0.4), 4 m/s to the goal, high enough to pass over the 0.55 m keeper at its line
    vx, vy = -4.0, -0.6
    t_line = (-2.0 - FIELD.our_goal_line_x_m) / -vx  # 0.625 s to the goal line
    z0, g = 0.5, 9.81
    vz = (0.75 - z0 + 0.5 * g * t_line ** 2) / t_line  # 0.75 m high at the goal line
    out = planner().decide(ws(ball=(-2.0, 0.4), v=(vx, vy, vz), z=z0), T0)
    assert out.decision.situation == "shot"
    y_goal = 0.4 + vy * t_line
    assert out.drive.target_y_m == pytest.approx(y_goal, abs=0.05)  # not the y at its own line
    # the same lob over the bar is no shot
    vz_high = (1.4 - z0 + 0.5 * g * t_line ** 2) / t_line
    assert planner().decide(ws(ball=(-2.0, 0.4), v=(vx, vy, vz_high), z=z0), T0).decision.situation == "far"


def test_a_lob_predicted_over_the_bar_but_unsurely_is_still_a_shot():
    """A young lob's fit may fly high: over the bar by less than 2 sigma of its own height, it
    is still met; surely over, it is not."""
    vx, t_line = -4.0, 0.625
    vz = (1.3 - 0.5 + 0.5 * 9.81 * t_line ** 2) / t_line  # 1.3 m at the goal line: 0.15 over bar + margin
    unsure = ws(ball=(-2.0, 0.2), v=(vx, 0.0, vz), z=0.5, var=(1e-3, 0.5))
    sure = ws(ball=(-2.0, 0.2), v=(vx, 0.0, vz), z=0.5, var=(1e-4, 1e-3))
    assert planner().decide(unsure, T0).decision.situation == "shot"
    assert planner().decide(sure, T0).decision.situation == "far"


def test_a_ball_behind_the_keeper_is_swept_out_along_the_goal_line():
    p = planner(sweep_past_m=0.5)
    me = (BASE_X, 0.1)
    out = p.decide(ws(ball=(BASE_X - 0.15, 0.35), me=me), T0)
    assert out.decision.situation == "behind" and out.drive.mode == "fast"
    assert out.drive.target_y_m == pytest.approx(0.85) and out.kick is None
    # too deep behind it for the body to reach: nothing to do (the seed's answer)
    out = p.decide(ws(ball=(FIELD.our_goal_line_x_m - 0.05, 0.35), me=me), T0 + 20 * MS)
    assert out.decision.situation == "behind" and out.drive.mode == "stop"
    # in front again past the hysteresis: far
    out = p.decide(ws(ball=(BASE_X + 1.0, 0.3), me=me), T0 + 40 * MS)
    assert out.decision.situation == "far"


def test_a_ball_straight_behind_the_keeper_is_swept_to_one_side_whatever_its_noise():
    """The side is kept until the ball lies 5 cm on the other one (the hysteresis)."""
    p = planner(sweep_past_m=0.5)
    me, rng = (BASE_X, 0.1), np.random.default_rng(5)
    sides = []
    for k in range(50):
        ball = (BASE_X - 0.15, 0.1 + rng.normal(0.0, 0.015))
        out = p.decide(ws(t_ns=T0 + k * 20 * MS, ball=ball, me=me), T0 + k * 20 * MS)
        assert out.decision.situation == "behind"
        sides.append(np.sign(out.drive.target_y_m - ball[1]))
    assert len(set(sides)) == 1
    out = p.decide(ws(t_ns=T0 + 50 * 20 * MS, ball=(BASE_X - 0.15, 0.1 - 0.06 * sides[0]), me=me), T0 + 50 * 20 * MS)
    assert np.sign(out.drive.target_y_m - (0.1 - 0.06 * sides[0])) == -sides[0]


def _in_front(gap_m, along_m=0.0):
    """Field point of a ball whose surface is ``gap_m`` in front of the keeper's field side."""
    return BASE_X + HALF + R + gap_m, along_m


def test_a_ball_stuck_at_the_keeper_is_held_and_never_kicked():
    seed = Planner(FIELD, ROBOT, PlannerConfig(behaviour="seed"))
    assert seed.decide(ws(ball=_in_front(0.01)), T0).kick is not None  # the seed wastes air
    p = planner()
    outs = [p.decide(ws(ball=_in_front(0.01)), T0 + k * 600 * MS) for k in range(5)]
    assert all(o.decision.situation == "stuck" and o.drive.mode == "stop" and o.kick is None for o in outs)
    # it rolls off: stuck no more
    assert p.decide(ws(ball=_in_front(0.3), v=(1.0, 0.0, 0.0)), T0 + 4 * _S).decision.situation != "stuck"


_S = 1_000_000_000


def test_kicks_are_timed_so_that_the_plate_meets_the_ball():
    """A ball coming at the side at 3 m/s: no kick while it is far; fired when the plate,
    out after the kicker's latency, will meet it; none once it has bounced off."""
    p = planner(kick_lead_s=0.04, kick_window_ms=150)
    fired = {}
    for gap in (0.8, 0.6, 0.45, 0.35):
        p2 = planner(kick_lead_s=0.04, kick_window_ms=150)
        out = p2.decide(ws(ball=_in_front(gap), v=(-3.0, 0.0, 0.0)), T0)
        fired[gap] = out.kick is not None
    assert fired == {0.8: False, 0.6: False, 0.45: True, 0.35: True}
    # the zone edge is reached (0.45 - 0.14) / 3 = 0.10 s after a 0.45 m gap: inside lead + window / 2
    # a ball moving away (bounced off) is not kicked
    assert p.decide(ws(ball=_in_front(0.05), v=(1.5, 0.0, 0.0)), T0).kick is None
    # a ball rolling along the side, not at it, is not kicked
    assert planner().decide(ws(ball=_in_front(0.05, 0.3), v=(0.0, -2.0, 0.0)), T0).kick is None


def test_a_ball_coming_across_the_side_is_kicked_where_it_passes_a_plate():
    """A shot at the post beside the keeper: it would reach the side's line 0.46 m along it,
    past both plates, but passes in front of one while the plate is out."""
    from kerberos.world import kickers

    plate_half = ROBOT.body_length_m / 4 + 0.5 * R
    args = (R, ROBOT.kicker_zone_m, plate_half, ROBOT.kicker_offsets_m, 0.04, 0.15, 0.4)
    across = kickers.SideView(0.0, 0.0, -4.0, 2.5, 0.40)
    x = kickers.timed_kick(across, *args)
    assert x is not None and abs(x - ROBOT.kicker_offsets_m[1]) <= plate_half
    # it has passed the plates before the plate is out: no kick
    assert kickers.timed_kick(kickers.SideView(-0.2, 0.0, -4.0, 2.5, 0.40), *args) is None
    # straight at a plate: met where it touches, as before
    assert kickers.timed_kick(kickers.SideView(0.1, 0.0, 0.0, 2.5, 0.40), *args) == pytest.approx(0.1)


def test_the_head_follows_the_ball_smoothly_or_with_the_seeds_no_move_zone():
    ahead = -math.pi / 2

    def ball_at(bearing_rad, d=2.0):
        return BASE_X + d * math.sin(-bearing_rad), d * math.cos(bearing_rad)

    smooth = planner(pan_mode="smooth", pan_dead_band_deg=1.5)
    zone = planner(pan_mode="no_move_zone", pan_no_move_deg=12.0)
    for p in (smooth, zone):
        p.decide(ws(ball=ball_at(ahead), v=(0.0, 0.1, 0.0)), T0)
    off = ahead + math.radians(5)
    s = smooth.decide(ws(ball=ball_at(off), v=(0.0, 0.1, 0.0)), T0 + 20 * MS).pan.target_rad
    z = zone.decide(ws(ball=ball_at(off), v=(0.0, 0.1, 0.0)), T0 + 20 * MS).pan.target_rad
    assert s == pytest.approx(off, abs=math.radians(1.0)) and z == pytest.approx(ahead)
    # the smooth head leads a moving ball by pan_lead_s
    lead = planner(pan_mode="smooth", pan_lead_s=0.1)
    out = lead.decide(ws(ball=(BASE_X + 2.0, 0.0), v=(0.0, 2.0, 0.0)), T0)
    assert out.pan.target_rad == pytest.approx(ahead + math.atan2(0.2, 2.0), abs=1e-3)


def test_on_a_ball_that_is_not_moving_target_and_head_change_sign_at_most_once_a_second():
    """A still ball seen with the stereo's noise (1 cm, and 10 % of frames 10 cm off) for 5 s at
    50 frames a second; the keeper is where it was sent."""
    rng = np.random.default_rng(3)
    p = planner()
    me, last_pan, signs = (BASE_X, 0.0), None, {"target": [], "pan": []}
    for k in range(250):
        sigma = 0.10 if rng.random() < 0.1 else 0.01
        ball = (-2.0 + rng.normal(0, sigma), 0.8 + rng.normal(0, sigma))
        # now and then the track calls it moving, with a speed inside its own noise (sigma 0.3 m/s)
        out = p.decide(ws(t_ns=T0 + k * 20 * MS, ball=ball, me=me, moving=bool(rng.random() < 0.3),
                          v=tuple(rng.normal(0, 0.2, 2)) + (0.0,), var=(4e-4, 0.09)), T0 + k * 20 * MS)
        signs["target"].append(np.sign(round(out.drive.target_y_m - me[1], 2)))
        if last_pan is not None:
            signs["pan"].append(np.sign(round(out.pan.target_rad - last_pan, 3)))
        last_pan = out.pan.target_rad
        me = (out.drive.target_x_m, out.drive.target_y_m)
    for name, seq in signs.items():
        nonzero = [(i, s) for i, s in enumerate(seq) if s]
        changes = [i for (i, a), (_, b) in zip(nonzero, nonzero[1:]) if a != b]
        per_second = max((sum(1 for c in changes if j <= c < j + 50) for j in range(0, 250)), default=0)
        assert per_second <= 1, (name, changes)


def test_the_seed_behaviour_keeps_its_own_table_and_rules():
    p = Planner(FIELD, ROBOT, PlannerConfig(behaviour="seed"))
    ball, v = shot_at(0.5)
    out = p.decide(ws(ball=ball, v=v), T0)
    assert out.decision.situation == "close"
    assert isinstance(p.line, BaseLine) and p.line.curve_depth_m == 0.0


def test_the_pan_command_carries_the_steps_the_head_lost():
    """The state's pan offset (the board's count less the head's angle) goes with the pan
    command, so that the controller aims the head, not the count, at the ball."""
    state = dataclasses.replace(ws(ball=(-2.0, 0.3)), pan_offset_rad=0.15)
    out = planner().decide(state, T0 + 20 * MS)
    assert out.pan.count_offset_rad == 0.15
    assert planner().decide(ws(ball=(-2.0, 0.3)), T0 + 20 * MS).pan.target_rad == out.pan.target_rad
