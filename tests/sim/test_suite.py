"""The saves suite: fixed by its seed, stratified, each class what its name says."""

import math
from collections import Counter

import pytest

from kerberos.sim.replay import replay, start_shot, KeeperlessWorld
from kerberos.sim.keeper import SimKeeper
from kerberos.sim.suite import (CLASSES, KEEPER_TOP_M, LOB_UNDER_MAX_M, PER_CLASS, build_suite, launch_speed,
                                stratified, _height_at)
from kerberos.world.field import FieldConfig
from kerberos.world.robot import RobotConfig

F, ROBOT = FieldConfig(), RobotConfig()
LINE = F.our_goal_line_x_m
BASE_X = LINE + 0.35


N = 8  # shots per class in these tests (the suite has PER_CLASS)


@pytest.fixture(scope="module")
def suite():
    return build_suite(5, per_class=N)


def test_the_suite_is_fixed_by_its_seed_and_has_every_class(suite):
    assert PER_CLASS * len(CLASSES) >= 300
    assert suite == build_suite(5, per_class=N) and suite != build_suite(6, per_class=N)
    assert Counter(s.cls for s in suite) == {c: N for c in CLASSES}
    assert [s.index for s in suite] == list(range(len(suite)))
    # each class draws from a stream of its own: a smaller suite is the first shots of each class
    first3 = [s.shot for c in CLASSES for s in [x for x in suite if x.cls == c][:3]]
    assert [s.shot for s in build_suite(5, per_class=3)] == first3


def test_a_stratified_part_takes_the_same_share_of_every_class_and_is_a_prefix(suite):
    part = stratified(suite, 25)
    counts = Counter(s.cls for s in part)
    assert len(part) == 25 and set(counts.values()) == {2, 3}
    small = stratified(suite, 10)
    assert set(small) <= set(part)  # the first shots of each class, whatever the size
    assert stratified(suite, None) == suite


def test_the_lob_classes_pass_the_keeper_under_and_over_its_height(suite):
    front = BASE_X + 0.225
    for s in suite:
        if s.cls == "lob_over":
            assert _height_at(s.shot, BASE_X) > KEEPER_TOP_M and _height_at(s.shot, LINE) < F.goal_height_m
        elif s.cls == "lob_under" and s.shot.velocity_mps[2] > 0 and _height_at(s.shot, LINE) > F.ball_radius_m:
            # (a third bounce first; the others meet the keeper's front under its top)
            assert _height_at(s.shot, front) <= LOB_UNDER_MAX_M + 1e-9 or _height_at(s.shot, front) < 0.2


def test_ground_shots_arrive_as_fast_as_drawn():
    for arrive in (0.2, 1.0, 4.0):
        v0 = launch_speed(arrive, 3.0)
        # dv/dt = -(a + k v): integrate 3 m
        v, x, dt = v0, 0.0, 1e-4
        while x < 3.0:
            v -= (0.4 + 0.05 * v) * dt
            x += v * dt
        assert v == pytest.approx(arrive, abs=0.01)


def test_most_shots_of_every_class_but_the_deflected_are_on_target(suite):
    on = Counter(s.cls for s in suite if replay(s).goal)
    for c in CLASSES:
        assert on[c] >= (0.5 if c == "deflected" else 0.75) * N, (c, on[c])


def test_a_deflected_shot_is_deflected_by_its_robot(suite):
    shots = [s for s in suite if s.cls == "deflected"][:3]
    assert all(len(s.robots) == 1 and "opponent_touch" in replay(s).touches for s in shots)


def test_the_dribbler_carries_the_ball_then_shoots_or_pushes_it_in(suite):
    dribbles = [s for s in suite if s.cls == "dribbler"]
    assert any(s.dribble.push for s in dribbles) and any(not s.dribble.push for s in dribbles)
    shot = next(s for s in dribbles if not s.dribble.push)
    world = KeeperlessWorld(F, ROBOT, SimKeeper(ROBOT, F), 0, 2_000_000)
    start_shot(world, shot)
    d = math.dist(shot.dribble.start_m, shot.shot.from_m[:2])
    world.advance_to(int(0.5 * d / shot.dribble.speed_mps * 1e9))
    b = world.ball
    assert math.hypot(b.vx_mps, b.vy_mps) == pytest.approx(shot.dribble.speed_mps) and world.script.held
    world.advance_to(int((d / shot.dribble.speed_mps + 0.1) * 1e9))
    assert not world.script.held and b != world.ball  # it has shot


def test_a_push_is_stuck_at_a_keeper_in_its_way_and_a_kick_then_is_wasted(suite):
    from kerberos.sim.world import SimWorld

    push = next(s for s in suite if s.cls == "dribbler" and s.dribble.push)
    (sx, sy), (tx, ty) = push.dribble.start_m, push.dribble.to_m
    # the keeper stands on the push's path, its kicker side towards the ball
    k = 0.6
    keeper = SimKeeper(ROBOT, F, (sx + k * (tx - sx), sy + k * (ty - sy), math.pi / 2), 0)
    world = SimWorld(F, ROBOT, keeper, 0, 2_000_000)
    start_shot(world, push)
    world.advance_to(int(4e9))
    script = world.script
    assert script.held and script.stuck and script.stuck_s > 0.5
    assert keeper.fire(3, 100, world.t_ns)
    world.advance_to(world.t_ns + int(0.2e9))
    assert script.wasted_kicks >= 1 and script.held
