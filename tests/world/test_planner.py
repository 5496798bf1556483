"""The seed's decision module as written (ch. 6): situations, kickers, the stereo head's no-move zone."""

import math

import pytest

from kerberos.world.field import FieldConfig
from kerberos.world.messages import WorldState
from kerberos.world.planner import SITUATIONS, Planner, PlannerConfig
from kerberos.world.robot import RobotConfig

MS = 1_000_000
T0 = 50_000 * MS
FIELD, ROBOT = FieldConfig(), RobotConfig()
BASE_X = -4.5 + 0.35
BEHIND_X = -4.5 - 1.0


def ws(t_ns=T0, ball=None, v=(0.0, 0.0), moving=None, me=(BASE_X, 0.0), pan=-math.pi / 2):
    """A world state with the ball at field ``ball`` (None: unknown) and the keeper at ``me``."""
    valid = ball is not None
    bx, by = ball if valid else (0.0, 0.0)
    return WorldState(
        t_ns=t_ns, obs_source="stereo" if valid else "none", obs_frame_seq=3, ball_valid=valid,
        ball_source="stereo" if valid else "none", ball_x_m=bx, ball_y_m=by, ball_z_m=0.11,
        ball_vx_mps=v[0], ball_vy_mps=v[1], ball_vz_mps=0.0,
        ball_moving=(v != (0.0, 0.0)) if moving is None else moving,
        ball_ttl_s=0.4 if valid else -1.0, ball_age_s=0.1, self_x_m=me[0], self_y_m=me[1],
        self_theta_rad=math.pi / 2, self_v_mps=0.0, pan_rad=pan,
        cause_camera="left" if valid else "none", cause_seq=3, cause_t_ns=t_ns)


def planner(**cfg):
    return Planner(FIELD, ROBOT, PlannerConfig(behaviour="seed", **cfg))


def test_the_table_ends_with_a_catch_all():
    assert [s.name for s in SITUATIONS] == ["unknown", "behind", "close", "far"]


def test_unknown_ball_stays_then_goes_to_the_base_position():
    p = planner(unknown_timeout_s=1.0)
    out = p.decide(ws(me=(BASE_X, 0.6)), T0)
    assert out.decision.situation == "unknown" and out.drive.mode == "stop"
    assert (out.drive.target_x_m, out.drive.target_y_m) == (BASE_X, 0.6)
    assert p.decide(ws(me=(BASE_X, 0.6)), T0 + 900 * MS).drive.mode == "stop"
    out = p.decide(ws(me=(BASE_X, 0.6)), T0 + 1_100 * MS)
    assert out.drive.mode == "position"
    assert (out.drive.target_x_m, out.drive.target_y_m) == pytest.approx((BASE_X, 0.0))
    # seen again, then lost: the timeout counts from the last time it was known
    p.decide(ws(ball=(0.0, 1.0)), T0 + 2_000 * MS)
    assert p.decide(ws(), T0 + 2_500 * MS).drive.mode == "stop"
    assert p.decide(ws(), T0 + 3_050 * MS).drive.mode == "position"


@pytest.mark.parametrize("ball", [(0.0, 2.0), (-1.0, -2.5), (2.0, 0.3)])
def test_far_ball_on_the_line_to_the_point_behind_the_goal(ball):
    out = planner().decide(ws(ball=ball), T0)
    y = ball[1] * (BASE_X - BEHIND_X) / (ball[0] - BEHIND_X)
    assert out.decision.situation == "far" and out.drive.mode == "position"
    assert (out.drive.target_x_m, out.drive.target_y_m) == pytest.approx((BASE_X, y))
    assert out.drive.target_theta_rad == pytest.approx(math.pi / 2)


def test_far_target_is_clamped_to_the_base_line_ends():
    out = planner(close_dist_m=1.0).decide(ws(ball=(-3.0, 2.0)), T0)
    assert out.decision.situation == "far" and out.drive.target_y_m == pytest.approx(0.85)


def test_close_ball_goes_to_the_track_crossing():
    out = planner().decide(ws(ball=(-2.0, 0.5), v=(-4.0, -0.5)), T0)
    t = (BASE_X + 2.0) / -4.0
    assert out.decision.situation == "close" and out.drive.mode == "fast"
    assert out.drive.target_y_m == pytest.approx(0.5 - 0.5 * t)
    assert out.decision.intercept_t_s == pytest.approx(t)
    assert out.drive.max_speed_mps == ROBOT.max_wheel_speed_mps


def test_close_crossing_moves_the_state_to_now_and_is_clamped():
    # the state is 100 ms old: the ball has rolled on 0.4 m since its capture
    out = planner().decide(ws(t_ns=T0 - 100 * MS, ball=(-2.0, 0.5), v=(-4.0, 0.0)), T0)
    assert out.decision.intercept_t_s == pytest.approx((BASE_X + 2.4) / -4.0)
    out = planner().decide(ws(ball=(-2.0, 0.0), v=(-2.0, 3.0)), T0)
    assert out.drive.target_y_m == pytest.approx(0.85) and out.drive.mode == "fast"


def test_close_ball_not_coming_falls_back_to_the_far_rule():
    out = planner().decide(ws(ball=(-2.0, 1.0), v=(1.0, 0.0)), T0)
    assert out.decision.situation == "close" and out.drive.mode == "position"
    assert out.drive.target_y_m == pytest.approx(1.0 * (BASE_X - BEHIND_X) / (-2.0 - BEHIND_X))
    assert out.decision.intercept_t_s == -1.0


def test_close_far_hysteresis():
    p = planner(close_dist_m=3.0, close_hysteresis_m=0.3)
    seen = [p.decide(ws(ball=(-4.5 + d, 0.0)), T0 + i * MS).decision.situation
            for i, d in enumerate([3.2, 2.9, 3.2, 3.4, 3.2, 2.95])]
    assert seen == ["far", "close", "close", "far", "far", "close"]


def test_behind_the_keeper_does_nothing():
    p = planner(behind_hysteresis_m=0.05)
    me = (BASE_X, 0.2)
    out = p.decide(ws(ball=(BASE_X - 0.1, 0.0), v=(-1.0, 0.0), me=me), T0)
    assert out.decision.situation == "behind" and out.drive.mode == "stop"
    assert (out.drive.target_x_m, out.drive.target_y_m) == me and out.kick is None
    assert p.decide(ws(ball=(BASE_X + 0.03, 0.0), me=me), T0).decision.situation == "behind"
    assert p.decide(ws(ball=(BASE_X + 0.08, 0.0), me=me), T0).decision.situation == "close"


def _in_front(gap_m, along_m=0.0):
    """Field point of a ball whose surface is ``gap_m`` in front of the keeper's right side."""
    return BASE_X + ROBOT.body_width_m / 2 + FIELD.ball_radius_m + gap_m, along_m


def test_kickers_fire_only_in_the_zone():
    cases = {(0.1, 0.0): "both", (0.1, 0.15): "left", (0.1, -0.15): "right",
             (0.4, 0.0): None, (0.1, 0.4): None}
    for (gap, along), side in cases.items():
        out = planner().decide(ws(ball=_in_front(gap, along)), T0)
        assert (out.kick.kicker if out.kick else None) == side, (gap, along)
        assert out.decision.kick == (side or "none")
    out = planner().decide(ws(ball=_in_front(0.1)), T0)
    assert out.kick.duration_ms == 100 and out.kick.t_ns == T0


def test_kickers_respect_the_refire_interval():
    p = planner(kick_refire_s=0.5)
    fired = [p.decide(ws(ball=_in_front(0.05)), T0 + dt * MS).kick is not None
             for dt in (0, 200, 450, 520, 700, 1_100)]
    assert fired == [True, False, False, True, False, True]


def test_pan_no_move_zone():
    p = planner(pan_no_move_deg=12.0)
    ahead = -math.pi / 2  # the field, in the frame of a keeper heading +pi/2

    def ball_at(bearing_rad, d=2.0):  # field point at a robot-frame bearing from the keeper
        return BASE_X + d * math.sin(-bearing_rad), d * math.cos(bearing_rad)

    assert p.decide(ws(ball=ball_at(ahead)), T0).pan.target_rad == pytest.approx(ahead)
    # 10 degrees off the current pan angle: inside the no-move zone, the target stays
    out = p.decide(ws(ball=ball_at(ahead + math.radians(10))), T0)
    assert out.pan.target_rad == pytest.approx(ahead)
    out = p.decide(ws(ball=ball_at(ahead + math.radians(15))), T0)
    assert out.pan.target_rad == pytest.approx(ahead + math.radians(15))
    assert out.decision.pan_target_rad == out.pan.target_rad
    # the head got there; the ball drifts back 10 degrees: it stays
    pan = ahead + math.radians(15)
    out = p.decide(ws(ball=ball_at(ahead + math.radians(5)), pan=pan), T0)
    assert out.pan.target_rad == pytest.approx(pan)


def test_pan_is_clamped_and_looks_at_the_centre_without_a_ball():
    p = planner()
    out = p.decide(ws(ball=(BASE_X - 0.3, 0.2)), T0)  # behind-left: past the pan range
    assert out.pan.target_rad == pytest.approx(ROBOT.pan_max_rad)
    out = p.decide(ws(me=(BASE_X, 0.5), pan=ROBOT.pan_max_rad), T0)
    assert out.pan.target_rad == pytest.approx(-math.pi / 2 - math.atan2(0.5, -BASE_X))
    assert out.drive is not None
