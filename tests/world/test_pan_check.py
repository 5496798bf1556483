"""Steps the pan stepper lost, from the ball both cameras see (seed 7.1)."""

import math

import pytest

from kerberos.world.messages import BallObservation
from kerberos.world.pan_check import PanOffsetCheck

MS = 1_000_000


def obs(source, t_ms, x, y, z=0.11, seen=True):
    return BallObservation(source=source, frame_seq=0, t_ns=int(t_ms * MS), seen=seen, x_m=x, y_m=y, z_m=z,
                           distance_m=math.hypot(x, y), bearing_rad=math.atan2(y, x), sigma_m=0.01,
                           blob_area_px=50, disparity_px=10.0)


def ball(t_ms):
    """A ball rolling across in front of the keeper at 1 m/s."""
    return 2.5, -1.0 + t_ms / 1000


def turned(x, y, rad):
    c, s = math.cos(rad), math.sin(rad)
    return c * x - s * y, s * x + c * y


def play(check, error_rad, frames=10, z=0.11, fisheye_first=True):
    """Fisheye frames at 0, 40, 80 ms ...; stereo pairs 20 ms after each, seen turned by what the
    board's count is off, less what the check already corrects."""
    for k in range(frames):
        f = obs("fisheye", 40 * k, *ball(40 * k))
        s = obs("stereo", 40 * k + 20, *turned(*ball(40 * k + 20), error_rad - check.offset_rad), z=z)
        used = check.offset_rad
        if fisheye_first:
            check.fisheye(f)
            check.stereo(s, used)
        else:
            check.stereo(s, used)
            check.fisheye(f)


def test_lost_steps_show_as_the_difference_of_the_two_bearings():
    check = PanOffsetCheck()
    lost = 8 * 0.45  # eight half-steps, 3.6 degrees
    play(check, math.radians(lost))
    assert math.degrees(check.offset_rad) == pytest.approx(lost, abs=0.05)
    play(check, math.radians(lost))  # located with the correction now: the residual is nothing, it stays
    assert math.degrees(check.offset_rad) == pytest.approx(lost, abs=0.05) and check.estimates == 1


def test_a_small_difference_is_the_calibrations_residual_not_lost_steps():
    check = PanOffsetCheck()
    play(check, math.radians(0.3))
    assert check.offset_rad == 0.0


def test_a_ball_in_the_air_says_nothing_and_a_homing_run_clears_the_offset():
    check = PanOffsetCheck()
    play(check, math.radians(3.6), z=0.8)  # the fisheye's floor point is not where the ball is
    assert check.offset_rad == 0.0
    play(check, math.radians(3.6))
    assert check.offset_rad != 0.0
    check.reset()
    assert check.offset_rad == 0.0


def test_a_stereo_fix_waits_for_the_fisheye_fix_after_it():
    check = PanOffsetCheck()
    play(check, math.radians(-3.6), fisheye_first=False)
    assert math.degrees(check.offset_rad) == pytest.approx(-3.6, abs=0.05)


def test_measured_since_is_the_newest_fixs_whole_offset_from_then_on():
    check = PanOffsetCheck()
    assert check.measured_since(0) is None
    play(check, math.radians(3.0), frames=2)  # two stereo fixes, at 20 and 60 ms, the first one paired so far
    assert check.measured_since(20 * MS) == pytest.approx(math.radians(3.0), abs=1e-3)
    assert check.measured_since(30 * MS) is None  # none paired from then on yet
