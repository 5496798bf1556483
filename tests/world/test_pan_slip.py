"""SlipWatch: the frames after the pan count stopped dead on a target it could not brake for."""

import math

from kerberos.sim.stepper import StepperHead
from kerberos.world.messages import PanState
from kerberos.world.pan import SLIP_HOLD_NS, SlipWatch, dead_stop_radps

SPEED, ACCEL = math.radians(360.0), math.radians(1500.0)


def state(t_ms, angle_deg, rate_degps, target_deg, commanded_deg=None, latency_ms=0.0, homing=False):
    return PanState(t_ns=int(t_ms * 1e6), angle_rad=math.radians(angle_deg), rate_radps=math.radians(rate_degps),
                    target_rad=math.radians(target_deg),
                    commanded_rad=math.radians(target_deg if commanded_deg is None else commanded_deg),
                    moving=rate_degps != 0.0, homing=homing, latency_ms=latency_ms)


def test_dead_stop_speed_is_what_the_profile_cannot_brake():
    assert dead_stop_radps(0.0, SPEED, math.radians(60.0), ACCEL) == 0.0  # 43 deg of braking fit in 60
    assert dead_stop_radps(0.0, -SPEED, math.radians(4.0), ACCEL) == 0.0  # moving away from it
    v = dead_stop_radps(0.0, math.radians(355.0), math.radians(4.0), ACCEL)
    assert math.isclose(math.degrees(v), math.sqrt(355.0 ** 2 - 2 * 1500.0 * 4.0), rel_tol=1e-9)


def test_a_target_inside_the_braking_distance_makes_the_next_frames_suspect():
    w = SlipWatch(SPEED, ACCEL)
    w.report(state(0, 0.0, 355.0, 4.0))  # stops dead about 11 ms on
    assert w.stops == 1
    assert not w.suspect(5_000_000, 0.0)  # before the stop
    assert w.suspect(20_000_000, 0.0) and w.suspect(200_000_000, 0.0)
    assert not w.suspect(20_000_000 + SLIP_HOLD_NS, 0.0)  # held so long at most


def test_the_pan_check_moving_ends_the_suspicion():
    w = SlipWatch(SPEED, ACCEL)
    w.report(state(0, 0.0, 355.0, 4.0))
    assert w.suspect(30_000_000, 0.0)
    assert not w.suspect(60_000_000, math.radians(-13.0))  # the lost steps measured and taken off
    assert not w.suspect(90_000_000, math.radians(-13.0))


def test_a_commanded_target_is_checked_where_the_head_will_be_after_the_latency():
    w = SlipWatch(SPEED, ACCEL)
    w.report(state(0, 0.0, 300.0, 90.0, commanded_deg=15.0, latency_ms=40.0))  # at ~12 deg then, 3 to go
    assert w.stops == 1 and w.suspect(60_000_000, 0.0)


def test_braking_in_time_a_slow_head_and_homing_raise_nothing():
    w = SlipWatch(SPEED, ACCEL)
    w.report(state(0, 0.0, 355.0, 60.0))
    w.report(state(40, 10.0, 20.0, 10.2))  # 20 deg/s: a dead stop of that costs no steps
    w.report(state(80, 0.0, 355.0, 4.0, homing=True))
    assert w.stops == 0 and not w.suspect(100_000_000, 0.0)


def test_repeated_reports_of_one_stop_count_it_once():
    w = SlipWatch(SPEED, ACCEL)
    w.report(state(0, 0.0, 355.0, 8.0))
    w.report(state(5, 1.8, 355.0, 8.0))
    assert w.stops == 1


def _run(head: StepperHead, target: int, seconds: float) -> None:
    head.set_target(target, head.max_speed_sps)
    head.advance(seconds)


def test_it_flags_where_the_simulated_stepper_really_loses_steps_and_not_where_it_does_not():
    """Against the simulator's own physics (firmware, slipping rotor): the stack's prediction
    from what the board reports is raised exactly where steps go."""
    steps_per_rad = 1600 / (2 * math.pi)
    accel_sps2, speed_sps = ACCEL * steps_per_rad, SPEED * steps_per_rad
    for late_target_deg, lost in ((4.0, True), (60.0, False)):
        head = StepperHead(speed_sps, accel_sps2, accel_limit_sps2=accel_sps2 * 1.5, backlash_steps=1)
        _run(head, int(math.radians(200.0) * steps_per_rad), 0.5)  # cruising at full speed
        angle_deg, rate_degps = math.degrees(head.count / steps_per_rad), math.degrees(head.rate_sps / steps_per_rad)
        w = SlipWatch(SPEED, ACCEL)
        target = head.count + int(math.radians(late_target_deg) * steps_per_rad)
        w.report(state(0, angle_deg, rate_degps, math.degrees(target / steps_per_rad)))
        _run(head, target, 0.5)
        assert (head.lost_total > 0) == lost and (w.stops == 1) == lost, (late_target_deg, head.lost_total, w.stops)


def test_a_fix_after_the_stop_that_shows_the_offset_in_use_ends_the_suspicion():
    w = SlipWatch(SPEED, ACCEL)
    w.report(state(0, 0.0, 355.0, 4.0))
    assert w.suspect(30_000_000, 0.0, measured_rad=math.radians(5.0))  # the cameras: 5 deg off, not yet estimated
    assert not w.suspect(60_000_000, 0.0, measured_rad=math.radians(0.4))  # the head where its count says
    assert not w.suspect(90_000_000, 0.0, measured_rad=math.radians(5.0))  # told, for this stop
    w.report(state(600, 0.0, 355.0, 4.0))  # a stop of its own
    assert w.suspect(620_000_000, 0.0)
