import math

import pytest

from kerberos.sim.keeper import (KICK_DROP_BAR, KICK_MIN_BAR, TANK_START_BAR,
                                 TRACTION_ACCEL_MPS2, SimKeeper)
from kerberos.world.field import FieldConfig
from kerberos.world.robot import RobotConfig

MS = 1_000_000
ROBOT = RobotConfig()
FIELD = FieldConfig()


def encoder_distance(k):
    left, right = k.encoder_ticks()
    return (left + right) / 2 * ROBOT.metres_per_tick()


def travelled(k, start):
    x, y, _ = k.pose()
    return math.hypot(x - start[0], y - start[1])


def test_starts_on_the_base_line_facing_along_it():
    x, y, th = SimKeeper().pose()
    assert (x, y, th) == pytest.approx((FIELD.our_goal_line_x_m + 0.35, 0.0, math.pi / 2))


def test_commands_take_effect_at_their_time():
    k = SimKeeper()
    k.set_wheel_speeds(1.0, 1.0, 100 * MS)
    k.step(99 * MS)
    assert k.wheel_speeds_mps() == (0.0, 0.0)
    k.step(150 * MS)
    assert k.wheel_speeds_mps()[0] == pytest.approx(0.25)  # 50 ms at 5 m/s^2
    with pytest.raises(ValueError):
        k.step(100 * MS)


def test_full_speed_step_slips_so_encoders_overstate_the_distance():
    k = SimKeeper()
    start = k.pose()
    k.set_wheel_speeds(ROBOT.max_wheel_speed_mps, ROBOT.max_wheel_speed_mps, 0)
    k.step(500 * MS)
    true_m, enc_m = travelled(k, start), encoder_distance(k)
    assert enc_m > true_m + 0.1
    assert true_m == pytest.approx(0.5 * TRACTION_ACCEL_MPS2 * 0.5 ** 2, rel=0.02)
    assert k.wheel_speeds_mps()[0] > k.velocity()[1]  # wheel faster than the body


def test_gentle_ramp_within_grip_hardly_slips():
    k = SimKeeper()
    start = k.pose()
    for i in range(1, 21):  # 0.05 m/s every 25 ms: 2 m/s^2 on average, below the grip limit
        k.set_wheel_speeds(0.05 * i, 0.05 * i, 25 * MS * i)
    k.step(1000 * MS)
    # only the small 5 m/s^2 jumps between the ramp's stairs slip (~0.14 mm each)
    assert encoder_distance(k) - travelled(k, start) == pytest.approx(0.0, abs=0.004)


def test_wall_stops_the_body_while_the_wheels_spin_on():
    k = SimKeeper()
    k.set_wheel_speeds(1.5, 1.5, 0)
    k.step(3000 * MS)
    _, y, _ = k.pose()
    assert y == pytest.approx(FIELD.half_width_m - ROBOT.body_width_m / 2)
    assert k.velocity() == (0.0, 0.0, 0.0)
    before = encoder_distance(k)
    k.step(3500 * MS)
    assert encoder_distance(k) - before == pytest.approx(0.75, rel=0.01)
    assert k.pose()[1] == pytest.approx(y)


def test_opposite_wheels_turn_on_the_spot():
    k = SimKeeper()
    k.set_wheel_speeds(-0.4, 0.4, 0)
    k.set_wheel_speeds(0.0, 0.0, 500 * MS)
    k.step(1500 * MS)
    x, y, th = k.pose()
    assert (x, y) == pytest.approx(SimKeeper().pose()[:2], abs=1e-9)
    assert th > math.pi / 2 + 0.3


def test_pan_reaches_its_target_within_the_speed_limit():
    k = SimKeeper()
    k.set_target_steps(150, 400, 0)
    peak = 0.0
    for t in range(0, 1000 * MS, 10 * MS):
        k.step(t)
        peak = max(peak, abs(k.pan_rate_radps()))
    assert k.position_steps() == 150 == k.target_steps()
    assert k.pan_rad() == pytest.approx(ROBOT.pan_home_rad + 150 * ROBOT.pan_rad_per_step())
    assert k.pan_rate_radps() == 0.0
    assert peak <= 400 * ROBOT.pan_rad_per_step() + 1e-9


def test_pan_target_is_held_inside_the_mechanical_stops():
    k = SimKeeper()
    k.set_target_steps(-10_000, 800, 0)
    k.step(2000 * MS)
    assert k.pan_rad() >= ROBOT.pan_min_rad - 1e-9
    assert k.pan_rad() < ROBOT.pan_min_rad + ROBOT.pan_rad_per_step()


def test_kick_extends_the_plate_for_its_duration_and_costs_air():
    k = SimKeeper()
    assert k.fire(0b10, 100, 50 * MS)
    k.step(40 * MS)
    assert not k.kick_active("right")
    k.step(60 * MS)
    assert k.kick_active("right") and not k.kick_active("left")
    assert k.pressure_bar() == pytest.approx(TANK_START_BAR - KICK_DROP_BAR)
    assert k.kick_power("right") == pytest.approx(1.0)
    k.step(151 * MS)
    assert not k.kick_active("right")
    assert not k.fire(0b10, 100, 200 * MS)  # still recharging
    assert k.fire(0b01, 100, 200 * MS)  # the other valve is ready
    assert not k.fire(0, 100, 600 * MS) and not k.fire(0b100, 100, 600 * MS)


def test_kicks_are_refused_when_the_air_runs_out():
    k = SimKeeper()
    t, fired = 0, 0
    while k.fire(0b11, 50, t):
        fired += 1
        t += 600 * MS
        k.step(t)
        assert k.kick_power("left") < 1.0 or fired == 1
    assert fired == math.floor((TANK_START_BAR - KICK_MIN_BAR) / (2 * KICK_DROP_BAR)) + 1
    assert k.kicks_fired() == fired
    assert k.pressure_bar() < KICK_MIN_BAR
    assert not k.fire(0b01, 50, t + 600 * MS)


def test_same_commands_same_result():
    def run():
        k = SimKeeper()
        k.set_wheel_speeds(1.8, 1.2, 0)
        k.set_wheel_speeds(-1.8, -1.0, 400 * MS)
        k.set_target_steps(-60, 800, 100 * MS)
        k.fire(0b01, 80, 300 * MS)
        k.step(1234 * MS)
        return k.pose(), k.encoder_ticks(), k.position_steps(), k.pressure_bar()
    assert run() == run()


def test_obstacle_moves_with_the_body():
    k = SimKeeper()
    k.set_wheel_speeds(1.0, 1.0, 0)
    k.step(200 * MS)
    box = k.obstacle()
    assert box.kind == "keeper"
    assert (box.x_m, box.y_m, box.theta_rad) == k.pose()
    assert box.vy_mps == pytest.approx(k.velocity()[1]) and box.vy_mps > 0
