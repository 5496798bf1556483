import math

from kerberos.world import stepper
from kerberos.world.messages import FrameRef, PanState
from kerberos.world.pairing import StereoPairer
from kerberos.world.pan import LatencyMeter, PanTracker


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


def test_pan_tracker_waits_out_the_reported_latency_then_follows_the_new_target():
    t = PanTracker(home_rad=-math.pi / 2, max_speed_radps=6.0, accel_radps2=40.0)
    assert t.angle_at(0) == -math.pi / 2
    t.update(PanState(t_ns=0, angle_rad=0.0, rate_radps=0.0, target_rad=0.0, commanded_rad=1.0, moving=False, homing=False,
                      latency_ms=40.0))
    assert t.angle_at(40_000_000) == 0.0  # the command has not reached the stepper yet
    expect, _ = stepper.simulate(0.0, 0.0, 1.0, 0.06, 6.0, 40.0)
    assert abs(t.angle_at(100_000_000) - expect) < 1e-12 and t.rate_at(100_000_000) > 0
    assert t.angle_at(3_000_000_000) == 1.0 and t.rate_at(3_000_000_000) == 0.0


def test_pan_tracker_answers_for_a_frame_older_than_the_newest_report():
    t = PanTracker(home_rad=0.0, max_speed_radps=6.0, accel_radps2=40.0)
    t.update(PanState(t_ns=0, angle_rad=0.0, rate_radps=0.0, target_rad=1.0, commanded_rad=1.0, moving=True, homing=False))
    t.update(PanState(t_ns=100_000_000, angle_rad=0.2, rate_radps=4.0, target_rad=1.0, commanded_rad=1.0,
                      moving=True, homing=False))
    expect, _ = stepper.simulate(0.0, 0.0, 1.0, 0.05, 6.0, 40.0)
    assert abs(t.angle_at(50_000_000) - expect) < 1e-12  # from the report before the frame


def test_latency_meter_pairs_each_status_with_the_request_its_target_came_with():
    m = LatencyMeter()
    assert m.latency_s == 0.0 and m.samples == 0  # nothing measured yet
    m.sent(7, 1_000_000)  # request SEQ 7 arrived at board time 1 s
    m.report(6, 990_000)  # the board still moves to an older target, not ours
    m.sent(8, 1_020_000)
    m.report(7, 1_040_000)  # SEQ 7 taken up 40 ms after it arrived
    m.report(7, 1_040_000)  # the same take-up seen again counts once
    assert m.samples == 1 and abs(m.latency_s - 0.040) < 1e-9
    m.sent(10, 5_000_000)
    m.report(10, 1_000)  # "taken up" before it arrived: a SEQ of 256 requests ago, dropped
    assert m.samples == 1
    wrapped = LatencyMeter()
    wrapped.sent(9, 2**32 - 10_000)  # the board's clock wraps in between
    wrapped.report(9, 28_000)
    assert abs(wrapped.latency_s - 0.038) < 1e-9


def test_latency_meter_is_the_median_of_recent_samples():
    m = LatencyMeter(window=5)
    for i, dt_us in enumerate([40_000, 40_000, 90_000, 40_000, 41_000, 40_000, 39_000]):
        m.sent(i, i * 100_000)
        m.report(i, i * 100_000 + dt_us)
    assert m.samples == 5 and abs(m.latency_s - 0.040) < 1e-9  # one late sample does not move it
