import math

import pytest

from kerberos.world.geometry import wrap_angle

from kerberos.world.drive import BaseLineDrive, DriveConfig, Odometer, Pose
from kerberos.world.robot import RobotConfig

R = RobotConfig()


def test_odometer_straight_and_turn():
    odo = Odometer(R, Pose(0.0, 0.0, math.pi / 2))
    odo.update(0, 0, 0)
    ticks = round(1.0 / R.metres_per_tick())
    p = odo.update(ticks, ticks, 1_000_000_000)
    assert abs(p.x_m) < 1e-9 and abs(p.y_m - 1.0) < 1e-3 and abs(odo.v_mps - 1.0) < 1e-3
    quarter = round((math.pi / 2) * R.wheel_base_m / 2 / R.metres_per_tick())
    p = odo.update(ticks - quarter, ticks + quarter, 2_000_000_000)
    assert abs(wrap_angle(p.theta_rad - math.pi)) < 1e-2


SPEED = {"fast": R.max_wheel_speed_mps, "position": 1.0}


def _simulate(drive, pose, target_y, mode, steps=200, dt_ns=20_000_000):
    t = 0
    v = 0.0
    for _ in range(steps):
        left, right = drive.wheel_speeds(pose, -4.15, target_y, math.pi / 2, mode, SPEED[mode], t)
        v_new = (left + right) / 2
        accel = DriveConfig().fast_accel_mps2 if mode == "fast" else DriveConfig().accel_mps2
        assert abs(v_new - v) <= accel * dt_ns / 1e9 + 1e-9  # ramp held
        v = v_new
        omega = (right - left) / R.wheel_base_m
        th = pose.theta_rad + omega * dt_ns / 1e9
        pose = Pose(pose.x_m + v * math.cos(th) * dt_ns / 1e9, pose.y_m + v * math.sin(th) * dt_ns / 1e9, th)
        t += dt_ns
    return pose, v


def test_drive_reaches_target_on_base_line_and_stops():
    drive = BaseLineDrive(R, DriveConfig())
    pose, v = _simulate(drive, Pose(-4.15, 0.0, math.pi / 2), 0.7, "fast")
    assert abs(pose.y_m - 0.7) < 0.03 and abs(v) < 0.05 and abs(pose.x_m + 4.15) < 0.03


def test_drive_backwards_and_back_onto_line():
    drive = BaseLineDrive(R, DriveConfig())
    pose, _ = _simulate(drive, Pose(-4.05, 0.2, math.pi / 2), -0.6, "position", steps=300)
    assert abs(pose.y_m + 0.6) < 0.03 and abs(pose.x_m + 4.15) < 0.05  # started 0.10 off the line


def test_stop_mode_brakes():
    drive = BaseLineDrive(R, DriveConfig())
    drive.wheel_speeds(Pose(0, 0, 0), 0, 5, 0, "fast", 1.8, 0)
    left, right = drive.wheel_speeds(Pose(0, 0, 0), 0, 5, 0, "stop", 0.0, 20_000_000)
    assert left == right == 0.0


def test_the_commands_speed_limit_is_kept():
    drive = BaseLineDrive(R, DriveConfig())
    top = 0.0
    for k in range(100):
        left, right = drive.wheel_speeds(Pose(0, 0, math.pi / 2), 0, 5, math.pi / 2, "position", 0.6, k * 20_000_000)
        top = max(top, (left + right) / 2)
    assert top == pytest.approx(0.6, abs=1e-9)


def test_pan_steps_round_trip_and_stay_inside_the_pan_limits():
    assert R.pan_steps(R.pan_home_rad) == 0
    assert R.pan_angle(R.pan_steps(R.pan_home_rad + 0.5)) == pytest.approx(R.pan_home_rad + 0.5,
                                                                            abs=R.pan_rad_per_step())
    assert R.pan_angle(R.pan_steps(10.0)) <= R.pan_max_rad + R.pan_rad_per_step() / 2
    assert R.pan_angle(R.pan_steps(-10.0)) >= R.pan_min_rad - R.pan_rad_per_step() / 2


def _sign_changes_in_a_second(thetas, dt_s, dead_band_rad=math.radians(1.0)):
    """The most sign changes of the heading error (a 1 degree dead band) inside one second."""
    times, last = [], 0
    for i, th in enumerate(thetas):
        e = wrap_angle(th - math.pi / 2)
        sign = 0 if abs(e) <= dead_band_rad else (1 if e > 0 else -1)
        if sign and last and sign != last:
            times.append(i * dt_s)
        last = sign or last
    return max((sum(1 for u in times if t <= u < t + 1.0) for t in times), default=0)


@pytest.mark.parametrize("latency_steps", [2, 3, 4, 5])  # 44-110 ms from command to wheels
@pytest.mark.parametrize("start", [(-4.15, -0.8, 2.5), (-4.07, 0.9, -4.0), (-4.23, -0.8, 0.0)])
def test_the_steering_does_not_sway_far_from_the_target_behind_a_late_loop(latency_steps, start):
    """Driving 1.6-1.8 m back to its place with its heading off, or 8 cm off its line, and the
    wheels a few steps late: the heading crosses its target at most once a second (the keeper
    swayed 2-4 times a second when the steering measured the target across its own heading, so
    that a heading error counted times the distance still to go)."""
    dt_ns = 22_000_000
    drive = BaseLineDrive(R, DriveConfig())
    x0, y0, err_deg = start
    pose = Pose(x0, y0, math.pi / 2 + math.radians(err_deg))
    target_y = -y0
    queue = [(0.0, 0.0)] * latency_steps
    thetas = []
    for k in range(200):
        queue.append(drive.wheel_speeds(pose, -4.15, target_y, math.pi / 2, "position", 1.0, k * dt_ns))
        left, right = queue.pop(0)
        v, omega = (left + right) / 2, (right - left) / R.wheel_base_m
        th = pose.theta_rad + omega * dt_ns / 1e9
        pose = Pose(pose.x_m + v * math.cos(th) * dt_ns / 1e9, pose.y_m + v * math.sin(th) * dt_ns / 1e9, th)
        thetas.append(th)
    assert _sign_changes_in_a_second(thetas, dt_ns / 1e9) <= 1
    assert abs(pose.y_m - target_y) < 0.03 and abs(pose.x_m + 4.15) < 0.04
