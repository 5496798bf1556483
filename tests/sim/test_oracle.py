"""The oracle keeper: the truth at the shot, the same body, no latency; the bound per shot."""

import json
import math

import pytest

from kerberos import cli, config
from kerberos.sim.oracle import OracleKeeper, Plan, oracle_world
from kerberos.sim.oracle_match import oracle_keeper, play_oracle, run_oracle
from kerberos.sim.replay import replay
from kerberos.sim.shots import Shot
from kerberos.sim.suite import SuiteShot, build_suite
from kerberos.sim.scene import RobotBox
from kerberos.world.field import FieldConfig

CFG = config.load(None, {})
F = FieldConfig()
R = F.ball_radius_m


def _shot(frm, to_y, speed=4.0, vz=0.0, cls="scenario"):
    dx, dy = F.our_goal_line_x_m - frm[0], to_y - frm[1]
    d = math.hypot(dx, dy)
    return SuiteShot(0, cls, Shot((frm[0], frm[1], R), (speed * dx / d, speed * dy / d, vz), "scenario"))


def test_it_stands_on_the_bisector_before_the_shot():
    o = oracle_keeper(CFG)
    x, y, th = o.start_pose((-2.0, 1.5))
    assert x == pytest.approx(F.our_goal_line_x_m + CFG.planner.base_line_dist_m)
    assert y == pytest.approx(o.line.bisector_y(-2.0, 1.5, F.half_goal_width_m)) and 0.0 < y < 0.85
    assert th == pytest.approx(math.pi / 2)


def test_it_saves_a_shot_to_the_corner_that_it_can_reach():
    done, on = play_oracle(CFG, _shot((-1.0, 0.0), 0.8, speed=4.0))
    assert on and done.outcome.result == "saved" and done.saveable
    # it moved: the shot would have passed a keeper standing still
    assert done.plans_tried >= 2 and done.plan.target_y_m is not None
    assert abs(done.keeper_path[-1][2]) > 0.3


def test_a_lob_over_its_height_is_unsaveable():
    # passes over the whole body (0.77 m at its front, 0.72 m at its back) and under the bar
    shot = SuiteShot(0, "lob_over", Shot((-2.5, 0.0, R), (-4.0, 0.0, 3.6)))
    done, on = play_oracle(CFG, shot)
    assert on and done.outcome.result == "goal" and not done.saveable
    assert done.plans_tried == 1  # the ball never comes low enough to meet the body: nothing else to try


def test_it_does_nothing_to_a_shot_off_target():
    done, on = play_oracle(CFG, _shot((-2.0, 0.0), 1.6))
    assert not on and done.outcome.result == "off_target" and done.plan == Plan(None)


def test_it_drives_the_keepers_devices_within_the_bodys_limits():
    """The same body: a rushed plan never goes faster than the motors, nor accelerates past the grip."""
    o = oracle_keeper(CFG)
    shot = _shot((-1.5, 0.0), 0.9, speed=5.0)
    world = oracle_world(F, CFG.robot, o, shot)
    from kerberos.sim.referee import ShotReferee

    ref = ShotReferee(shot.shot, 0, F, target=True)
    from kerberos.sim.replay import start_shot

    start_shot(world, shot)
    speeds = []
    for _ in range(150):
        o.drive(world, 2.0, brake=False)
        world.advance_to(world.t_ns + 2_000_000)
        speeds.append(world.keeper.velocity()[1])
        ref.update(world.t_ns, world.ball, world.take_events())
    accel = max(abs(b - a) / 0.002 for a, b in zip(speeds, speeds[1:]))
    assert max(speeds) <= CFG.robot.max_wheel_speed_mps + 1e-9 and accel <= 3.2 + 1e-6


def test_its_pushes_are_blocked_without_a_kick_on_the_stuck_ball():
    suite = build_suite(2, per_class=6)
    pushes = [s for s in suite if s.cls == "dribbler" and s.dribble.push]
    assert pushes
    for s in pushes:
        done, on = play_oracle(CFG, s)
        assert done.outcome.result != "goal" or not on
        assert done.kicks == 0 or done.plan.kick


def test_kerberos_sim_keeper_oracle_plays_a_scenario(tmp_path, capsys):
    scenario = tmp_path / "shots.json"
    scenario.write_text(json.dumps({"shots": [
        {"from_m": [-1.0, 0.0, R], "velocity_mps": [-4.0, 3.0, 0.0]},
        {"from_m": [-2.0, 0.0, R], "velocity_mps": [-4.0, 3.5, 0.0]}]}))
    out = tmp_path / "o.json"
    assert cli.main(["sim", "--keeper", "oracle", "--scenario", str(scenario), "--quiet", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["shots"] == 2 and [s["on_target"] for s in doc["per_shot"]] == [replay(_as(s)).goal for s in
                                                                                json.loads(scenario.read_text())["shots"]]
    assert cli.main(["sim", "--keeper", "oracle", "--processes", "--quiet"]) == 2
    assert "--keeper oracle" in capsys.readouterr().err


def _as(entry):
    return SuiteShot(0, "scenario", Shot(tuple(entry["from_m"]), tuple(entry["velocity_mps"])))


def test_run_oracle_takes_plain_shots_too():
    result = run_oracle(CFG, [Shot((-1.0, 0.3, R), (-4.0, 0.0, 0.0), "ground")])
    assert result.shots[0].kind == "ground" and result.shots[0].outcome == "saved"
    assert isinstance(oracle_keeper(CFG), OracleKeeper)


def test_blind_to_a_deflection_it_plans_for_the_shot_as_if_the_robot_were_not_there():
    # seed 2's deflected shot 184: fired at the far post, it clips a robot 1.6 m out and turns
    # towards the keeper standing in the middle. The oracle, knowing that, stands; blind to it,
    # it runs for the far post and is beaten when the ball comes back.
    shot = SuiteShot(0, "deflected", Shot((-0.495, -0.694, R), (-6.091, 2.205, 0.0)),
                     (RobotBox(-2.854, 0.454, -1.718, 0.45, 0.45, 0.6),))
    seeing = play_oracle(CFG, shot, oracle_keeper(CFG), True)[0]
    blind = play_oracle(CFG, shot, oracle_keeper(CFG, deflection_blind=True), True)[0]
    assert "opponent_touch" in replay(shot, F, CFG.robot).touches
    assert seeing.outcome.result == "saved" and seeing.plan.target_y_m is None
    assert blind.outcome.result == "goal" and blind.plans_tried > seeing.plans_tried
    # with nobody standing there, blind is the oracle itself
    clear = SuiteShot(0, "scenario", shot.shot)
    a = play_oracle(CFG, clear, oracle_keeper(CFG), True)[0]
    b = play_oracle(CFG, clear, oracle_keeper(CFG, deflection_blind=True), True)[0]
    assert (a.outcome, a.plan, a.keeper_path) == (b.outcome, b.plan, b.keeper_path)
