import math

from kerberos.world.messages import FrameRef, PanState
from kerberos.world.pairing import StereoPairer
from kerberos.world.pan import PanTracker


def ref(cam, seq, t_ms):
    return FrameRef(camera=cam, seq=seq, slot=seq % 4, t_ns=int(t_ms * 1e6), width_px=320, height_px=240)


def test_pairs_newest_left_and_right_within_a_frame():
    p = StereoPairer(max_dt_ns=45_000_000)
    assert p.add(ref("left", 1, 0)) is None
    assert p.add(ref("right", 1, 30)) == (ref("left", 1, 0), ref("right", 1, 30))
    assert p.add(ref("right", 2, 70)) is None
    assert p.add(ref("left", 2, 40)) == (ref("left", 2, 40), ref("right", 2, 70))


def test_too_far_apart_drops_the_older():
    p = StereoPairer(max_dt_ns=45_000_000)
    p.add(ref("left", 1, 0))
    assert p.add(ref("right", 1, 100)) is None and p.dropped == 1
    assert p.add(ref("left", 2, 110)) == (ref("left", 2, 110), ref("right", 1, 100))


def test_pan_moves_towards_target_at_top_speed():
    t = PanTracker(home_rad=-math.pi / 2, max_speed_radps=2.0)
    assert t.angle_at(0) == -math.pi / 2
    t.update(PanState(t_ns=0, angle_rad=0.0, target_rad=1.0, moving=True))
    assert abs(t.angle_at(250_000_000) - 0.5) < 1e-9
    assert t.angle_at(2_000_000_000) == 1.0 and t.rate_at(2_000_000_000) == 0.0
    assert t.rate_at(100_000_000) == 2.0
