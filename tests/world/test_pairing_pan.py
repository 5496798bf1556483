import math

from kerberos.world import stepper
from kerberos.world.messages import FrameRef, PanState
from kerberos.world.pairing import StereoPairer
from kerberos.world.pan import PanTracker


def ref(cam, seq, t_ms):
    return FrameRef(camera=cam, seq=seq, slot=seq % 4, t_ns=int(t_ms * 1e6), width_px=320, height_px=240)


def test_pairs_newest_left_and_right_within_a_frame():
    p = StereoPairer.for_frame_period(40_000_000)
    assert p.add(ref("left", 1, 0)) is None
    assert p.add(ref("right", 1, 30)) == (ref("left", 1, 0), ref("right", 1, 30))
    assert p.add(ref("right", 2, 70)) is None
    assert p.add(ref("left", 2, 40)) == (ref("left", 2, 40), ref("right", 2, 70))


def test_too_far_apart_drops_the_older():
    p = StereoPairer.for_frame_period(40_000_000)
    p.add(ref("left", 1, 0))
    assert p.add(ref("right", 1, 100)) is None and p.dropped == 1
    assert p.add(ref("left", 2, 110)) == (ref("left", 2, 110), ref("right", 1, 100))


def test_stepper_profile_accelerates_cruises_and_stops_on_target():
    pos, v = stepper.simulate(0.0, 0.0, 1.0, 0.05, max_speed=6.0, accel=40.0)
    assert abs(v - 2.0) < 0.05 and abs(pos - 0.05) < 0.01  # still accelerating: 0.5 a t^2
    pos, v = stepper.simulate(0.0, 0.0, 1.0, 2.0, max_speed=6.0, accel=40.0)
    assert (pos, v) == (1.0, 0.0)


def test_pan_tracker_waits_out_the_latency_then_follows_the_new_target():
    t = PanTracker(home_rad=-math.pi / 2, max_speed_radps=6.0, accel_radps2=40.0, latency_s=0.04)
    assert t.angle_at(0) == -math.pi / 2
    t.update(PanState(t_ns=0, angle_rad=0.0, rate_radps=0.0, target_rad=0.0, commanded_rad=1.0, moving=False, homing=False))
    assert t.angle_at(40_000_000) == 0.0  # the command has not reached the stepper yet
    expect, _ = stepper.simulate(0.0, 0.0, 1.0, 0.06, 6.0, 40.0)
    assert abs(t.angle_at(100_000_000) - expect) < 1e-12 and t.rate_at(100_000_000) > 0
    assert t.angle_at(3_000_000_000) == 1.0 and t.rate_at(3_000_000_000) == 0.0


def test_pan_tracker_answers_for_a_frame_older_than_the_newest_report():
    t = PanTracker(home_rad=0.0, max_speed_radps=6.0, accel_radps2=40.0, latency_s=0.0)
    t.update(PanState(t_ns=0, angle_rad=0.0, rate_radps=0.0, target_rad=1.0, commanded_rad=1.0, moving=True, homing=False))
    t.update(PanState(t_ns=100_000_000, angle_rad=0.2, rate_radps=4.0, target_rad=1.0, commanded_rad=1.0,
                      moving=True, homing=False))
    expect, _ = stepper.simulate(0.0, 0.0, 1.0, 0.05, 6.0, 40.0)
    assert abs(t.angle_at(50_000_000) - expect) < 1e-12  # from the report before the frame
