import math

import pytest

from kerberos.sim.physics import BallEvent, BallState, BoxObstacle, step_ball
from kerberos.sim.referee import ShotReferee, on_target, save_rate
from kerberos.sim.shots import Shot
from kerberos.world.field import FieldConfig

F = FieldConfig()
R = F.ball_radius_m
LINE = F.our_goal_line_x_m
MS = 1_000_000


def play(shot, obstacles=(), target=None, dt_ms=10):
    """Run one shot through the ball physics with the given bodies until the referee ends it."""
    ref = ShotReferee(shot, 0, F, target=target)
    ball, t = shot.ball(), 0
    while True:
        ball, events = step_ball(ball, dt_ms / 1000, F, obstacles)
        t += dt_ms * MS
        outcome = ref.update(t, ball, events)
        if outcome is not None:
            return outcome


STRAIGHT = Shot((LINE + 2.5, 0.0, R), (-4.0, 0.0, 0.0), "ground")


def test_shot_into_the_goal_is_a_goal():
    out = play(STRAIGHT)
    assert (out.result, out.reason, out.on_target) == ("goal", "goal", True)
    assert out.x_m < LINE and 0.5 < out.duration_s < 0.8


def test_keeper_standing_in_the_path_saves():
    keeper = BoxObstacle(LINE + 0.35, 0.0, math.pi / 2, kind="keeper")
    out = play(STRAIGHT, [keeper])
    assert out.result == "saved" and out.reason == "cleared"
    assert out.keeper_touched and out.on_target


def test_shot_wide_of_the_post_is_off_target():
    shot = Shot((LINE + 2.5, 1.8, R), (-4.0, -0.2, 0.0), "ground")
    assert not on_target(shot, F)
    out = play(shot)
    assert (out.result, out.reason) == ("off_target", "wide")


def test_lob_over_the_bar_is_wide():
    t = 2.0 / 4.0
    vz = (1.3 - R + 0.5 * 9.81 * t * t) / t  # centre 1.3 m high at the line
    out = play(Shot((LINE + 2.0, 0.0, R), (-4.0, 0.0, vz), "lob"))
    assert (out.result, out.reason) == ("off_target", "wide")


def test_weak_shot_that_dies_in_front_of_the_goal_is_stopped():
    out = play(Shot((LINE + 4.0, 0.0, R), (-1.0, 0.0, 0.0), "ground"))
    assert (out.result, out.reason) == ("off_target", "stopped")
    assert out.x_m > LINE + 2.0


def test_keeper_deflection_of_a_goal_bound_shot_onto_the_end_wall_is_a_save():
    ref = ShotReferee(STRAIGHT, 0, F, target=True)
    touch = BallEvent("keeper_touch", "keeper", LINE + 0.7, 0.2, R, 3.0)
    assert ref.update(10 * MS, BallState(LINE + 0.7, 0.2, R, -1.0, 3.0, 0.0), [touch]) is None
    wall = BallEvent("wall", "our_end", LINE + R, 1.3, R, 1.0)
    out = ref.update(20 * MS, BallState(LINE + R, 1.3, R, 0.5, 1.0, 0.0), [wall])
    assert (out.result, out.reason, out.keeper_touched) == ("saved", "wide", True)
    assert ref.update(30 * MS, BallState(0.0, 0.0, R), []) is out  # ended stays ended


def test_shot_that_rolls_on_times_out():
    ref = ShotReferee(STRAIGHT, 1000 * MS, F, target=True, timeout_s=0.5)
    rolling = BallState(0.0, 0.0, R, 0.0, 0.5, 0.0)
    assert ref.update(1400 * MS, rolling, []) is None
    out = ref.update(1500 * MS, rolling, [])
    assert (out.result, out.reason) == ("saved", "timeout")
    assert out.duration_s == pytest.approx(0.5)


def test_save_rate_counts_saves_against_goals_only():
    keeper = BoxObstacle(LINE + 0.35, 0.0, math.pi / 2, kind="keeper")
    wide = Shot((LINE + 2.5, 1.8, R), (-4.0, -0.2, 0.0), "ground")
    outcomes = [play(STRAIGHT), play(STRAIGHT, [keeper]), play(STRAIGHT, [keeper]), play(wide)]
    assert [o.result for o in outcomes] == ["goal", "saved", "saved", "off_target"]
    assert save_rate(outcomes) == pytest.approx(2 / 3)
    assert save_rate(outcomes[3:]) is None
