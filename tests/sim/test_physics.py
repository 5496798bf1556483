import math

import pytest

from kerberos.sim.physics import (BODY_RESTITUTION, KICK_MAX_SPEED_MPS, KICK_MIN_SPEED_MPS,
                                  ROLL_DECEL_MPS2, ROLL_DRAG_PER_S, BallState, BoxObstacle,
                                  apply_kick, step_ball)
from kerberos.world.field import FieldConfig

F = FieldConfig()
R = F.ball_radius_m
LINE = F.our_goal_line_x_m


def run(ball, seconds, obstacles=(), dt=0.01):
    """Step the ball; return the final state, all events and the states after each step."""
    events, states = [], []
    for _ in range(round(seconds / dt)):
        ball, ev = step_ball(ball, dt, F, obstacles)
        events += ev
        states.append(ball)
    return ball, events, states


def kinds(events):
    return [(e.kind, e.detail) for e in events]


def test_dropped_ball_bounces_lower_each_time_and_rests():
    ball, events, _ = run(BallState(0.0, 0.0, 1.0), 4.0)
    impacts = [e.speed_mps for e in events if e.kind == "ground_bounce"]
    assert len(impacts) >= 4
    assert impacts[0] == pytest.approx(math.sqrt(2 * 9.81 * (1.0 - R)), rel=0.02)
    assert all(b < a for a, b in zip(impacts, impacts[1:]))
    assert ball.z_m == pytest.approx(R) and ball.vz_mps == 0.0


def test_rolling_ball_decelerates_and_stops_where_the_friction_law_says():
    v0 = 2.0
    ball, events, states = run(BallState(-2.0, 0.0, R, v0, 0.0, 0.0), 6.0)
    speeds = [s.speed_mps() for s in states]
    assert all(b <= a for a, b in zip(speeds, speeds[1:]))
    assert ball.speed_mps() == 0.0 and events == []
    a, k = ROLL_DECEL_MPS2, ROLL_DRAG_PER_S
    expected = v0 / k - a / k ** 2 * math.log(1 + k * v0 / a)  # integral of v(t)
    assert ball.x_m + 2.0 == pytest.approx(expected, rel=0.01)


def test_ball_hitting_a_side_wall_reflects():
    ball, events, _ = run(BallState(0.0, 2.0, R, 1.0, 3.0, 0.0), 0.3)
    assert kinds(events) == [("wall", "left")]
    assert ball.vy_mps < 0 and ball.vx_mps > 0
    assert ball.y_m < F.half_width_m - R


def test_ball_through_the_mouth_crosses_the_goal_line_and_the_net_holds_it():
    ball, events, _ = run(BallState(-3.0, 0.3, R, -4.0, 0.0, 0.0), 2.0)
    assert ("crossed_goal_line", "ours") in kinds(events)
    assert ("net", "ours") in kinds(events)
    assert LINE - F.goal_depth_m < ball.x_m < LINE - R
    assert ball.speed_mps() < 0.05


def test_ball_beside_the_goal_hits_the_end_wall_and_stays_in_the_field():
    ball, events, _ = run(BallState(-3.0, 1.5, R, -4.0, 0.0, 0.0), 1.0)
    assert kinds(events) == [("wall", "our_end")]
    assert ball.x_m > LINE and ball.vx_mps > 0


def lob_to_wall_at(height_m):
    """A lob from 2 m out beside the goal whose centre passes our end line at height_m."""
    vh, t = 4.0, 2.0 / 4.0
    vz = (height_m - R + 0.5 * 9.81 * t * t) / t
    return BallState(LINE + 2.0, 1.5, R, -vh, 0.0, vz)


def test_lob_flies_over_the_border_wall_beside_the_goal():
    ball, events, _ = run(lob_to_wall_at(0.8), 1.5)
    assert not any(e.kind == "wall" for e in events)
    assert ball.x_m < LINE - R  # out, behind our goal line


def test_lower_lob_hits_the_wall_face():
    ball, events, _ = run(lob_to_wall_at(0.3), 1.5)
    assert ("wall", "our_end") in kinds(events)
    assert ball.x_m > LINE


def test_post_and_crossbar_deflect_the_ball():
    _, events, _ = run(BallState(-3.0, F.half_goal_width_m, R, -5.0, 0.0, 0.0), 0.5)
    assert ("post", "ours") in kinds(events)
    # straight at the bar: vz chosen so the centre is at the bar's height at the line
    t = 1.5 / 5.0
    vz = (F.goal_height_m - R + 0.5 * 9.81 * t * t) / t
    _, events, _ = run(BallState(LINE + 1.5, 0.0, R, -5.0, 0.0, vz), 0.5)
    assert ("bar", "ours") in kinds(events)


def test_fast_ball_does_not_tunnel_through_a_post():
    ball, events, _ = run(BallState(-3.0, F.half_goal_width_m, R, -15.0, 0.0, 0.0), 0.2, dt=0.05)
    assert ("post", "ours") in kinds(events)
    assert ball.vx_mps > 0


def test_keeper_box_reflects_relative_to_its_velocity():
    still = BoxObstacle(LINE + 0.35, 0.0, math.pi / 2, kind="keeper")
    ball, events, _ = run(BallState(-3.0, 0.0, R, -4.0, 0.0, 0.0), 0.5, [still])
    touch = [e for e in events if e.kind == "keeper_touch"]
    assert len(touch) == 1
    assert ball.vx_mps > 0
    v_in = touch[0].speed_mps
    # right after the touch the ball leaves at restitution times the approach speed
    after, _ = step_ball(BallState(LINE + 0.35 + 0.225 + R + 0.001, 0.0, R, -v_in, 0.0, 0.0),
                         0.01, F, [still])
    assert after.vx_mps == pytest.approx(BODY_RESTITUTION * v_in, rel=0.03)
    coming = BoxObstacle(LINE + 0.35, 0.0, math.pi / 2, vx_mps=1.0, kind="keeper")
    after, ev = step_ball(BallState(LINE + 0.35 + 0.225 + R + 0.001, 0.0, R, -v_in, 0.0, 0.0),
                          0.01, F, [coming])
    assert [e.kind for e in ev] == ["keeper_touch"]
    assert after.vx_mps == pytest.approx(1.0 + BODY_RESTITUTION * (v_in + 1.0), rel=0.03)


def test_opponent_box_is_reported_as_an_opponent_touch():
    _, events, _ = run(BallState(0.0, 0.0, R, 3.0, 0.0, 0.0), 0.5, [BoxObstacle(1.0, 0.0)])
    assert kinds(events) == [("opponent_touch", "opponent")]


KEEPER = (LINE + 0.35, 0.0, math.pi / 2)  # right side faces +x


# heading +pi/2: robot x is field +y, so the left kicker (robot x +0.11) sits at field y +0.11
@pytest.mark.parametrize("side,y", [("left", 0.11), ("right", -0.11)])
def test_kick_in_the_zone_sends_the_ball_away_from_the_keeper(side, y):
    ball = BallState(KEEPER[0] + 0.225 + R + 0.02, y, R)
    weak = apply_kick(ball, KEEPER, side, 0.0)
    strong = apply_kick(ball, KEEPER, side, 1.0)
    assert weak.speed_mps() == pytest.approx(KICK_MIN_SPEED_MPS)
    assert strong.speed_mps() == pytest.approx(KICK_MAX_SPEED_MPS)
    assert strong.vx_mps > 0.95 * strong.speed_mps()


def test_kick_does_nothing_outside_the_zone():
    x_front = KEEPER[0] + 0.225 + R + 0.02
    assert apply_kick(BallState(x_front, -0.11, R), KEEPER, "left", 1.0) is None  # other plate
    assert apply_kick(BallState(x_front + 0.3, 0.11, R), KEEPER, "left", 1.0) is None  # too far
    assert apply_kick(BallState(KEEPER[0] - 0.4, 0.11, R), KEEPER, "left", 1.0) is None  # behind
    assert apply_kick(BallState(x_front, 0.11, 0.6), KEEPER, "left", 1.0) is None  # in the air
    fast = BallState(x_front, 0.11, R, 6.0, 0.0, 0.0)
    assert apply_kick(fast, KEEPER, "left", 1.0) is None  # already leaving faster than the plate
