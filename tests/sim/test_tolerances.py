"""The hall's robot as built differs from the drawing; the stack is given only the drawing."""

import dataclasses
import math

import numpy as np
import pytest

from kerberos import config
from kerberos.sim.hall import Hall
from kerberos.sim.light import Light, channel_gains
from kerberos.sim.stepper import StepperHead
from kerberos.sim.tolerances import TrueRobot
from kerberos.world.robot import RobotConfig

ROBOT = RobotConfig()


def test_a_drawn_robot_differs_from_the_drawing_by_a_builds_amounts_and_repeats_per_seed():
    a, b, other = TrueRobot.draw(ROBOT, 5), TrueRobot.draw(ROBOT, 5), TrueRobot.draw(ROBOT, 6)
    assert a.describe() == b.describe() and a.describe() != other.describe()
    assert a.left != ROBOT.stereo_rig().left and a.right_rpy_rad != (0.0, 0.0, 0.0)
    assert abs(a.left.fx_px / ROBOT.stereo_rig().left.fx_px - 1) < 0.1
    assert 0 < abs(a.robot.stereo_baseline_m - ROBOT.stereo_baseline_m) < 0.005
    assert max(abs(x) for x in a.right_rpy_rad) < math.radians(5)
    assert not np.allclose(a.T_robot_fisheye(), ROBOT.T_robot_fisheye())
    assert math.radians(0.1) <= a.pan_backlash_rad <= math.radians(0.4) and a.pan_zero_rad != 0.0
    assert a.wheel_radii_m[0] != a.wheel_radii_m[1] and a.clocks.offset_s["left"] != a.clocks.offset_s["right"]


def test_an_exact_robot_is_its_drawing():
    e = TrueRobot.exact(ROBOT)
    rig = ROBOT.stereo_rig()
    assert (e.left, e.right, e.right_rpy_rad) == (rig.left, rig.right, rig.right_rpy_rad)
    assert np.allclose(e.T_robot_fisheye(), ROBOT.T_robot_fisheye()) and e.pan_zero_rad == 0.0


@pytest.mark.parametrize("lockstep", [True, False], ids=["lockstep", "realtime"])
@pytest.mark.parametrize("over", [{}, {"sim.robot_seed": 5, "sim.latency_ms": 25.0, "sim.tolerances": False}],
                         ids=["default", "another"])
def test_the_hall_copies_nothing_of_itself_into_the_stack_config(lockstep, over):
    """The user's config, every section and field, but the devices (the hall's) and the bus (its router)."""
    cfg = config.load(None, {"bus.robot": "test_tolerances_hall", **over})
    hall = Hall(cfg, lockstep=lockstep)  # not opened: nothing is created
    assert hall.renderer.body is hall.body and hall.keeper.body is hall.body
    stack = hall.stack_config()
    for f in dataclasses.fields(cfg):
        if f.name not in ("devices", "bus"):
            assert getattr(stack, f.name) == getattr(cfg, f.name), f.name
    assert stack.devices.camera_left == "sim" and stack.bus.robot == cfg.bus.robot
    if cfg.sim.tolerances:
        assert hall.body.robot != cfg.robot  # the hall's robot is not the drawing the stack has


def test_the_ball_wholly_inside_an_image_by_truth():
    e = TrueRobot.exact(ROBOT)
    keeper = (-4.0, 0.0, math.pi / 2)
    ahead = (-4.0 + 3.0, 0.0, 0.11)  # the head at home looks at the field (+x from the keeper)
    assert e.ball_wholly_inside("left", keeper, ROBOT.pan_home_rad, ahead, 0.11)
    assert not e.ball_wholly_inside("left", keeper, ROBOT.pan_home_rad + 1.2, ahead, 0.11)
    assert e.ball_wholly_inside("fisheye", keeper, 0.0, (-3.0, 0.5, 0.11), 0.11)


def test_the_stepper_follows_its_pulses_with_torque_and_loses_steps_without():
    strong = StepperHead(800, 6000, accel_limit_sps2=6000 * 1.5, backlash_steps=0.6)
    weak = StepperHead(800, 6000, accel_limit_sps2=6000 * 0.9)
    for h in (strong, weak):
        for target in (200, -150, 120):
            h.set_target(target, 800)
            h.advance(1.0)
    assert strong.count == 120 and strong.lost_total == 0 and strong.rotor == pytest.approx(120, abs=0.05)
    assert abs(strong.head - strong.rotor) <= 0.3 + 1e-9  # the head within the gear's play of the rotor
    assert weak.count == 120 and weak.lost_total > 0 and abs(weak.rotor - 120) >= 3
    weak.home(800)
    weak.advance(2.0)
    assert (weak.count, weak.lost) == (0, 0) and weak.rotor == pytest.approx(0, abs=0.05)  # at the switch


def test_the_halls_light_changes_colours_and_scales():
    warm, cold = channel_gains(3200.0), channel_gains(6500.0)
    assert warm[2] > 1 > warm[0] and cold[0] > 1 > cold[2]  # (B, G, R)
    light = Light.draw(7)
    assert light.describe() == Light.draw(7).describe() != Light.draw(8).describe()
    assert light.scaled(0.7).brightness == pytest.approx(0.7 * light.brightness)
    g, _, _ = light.grid()
    assert 0.85 <= g.min() < 1 < g.max() <= 1.15
