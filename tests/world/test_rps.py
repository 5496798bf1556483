"""The RPS (seed 5.1): TimeToLive, merge priority, local->global with the pose at capture time."""

import dataclasses
import math

import pytest

from kerberos.world.field import FieldConfig
from kerberos.world.messages import BallObservation, Odometry, PanState
from kerberos.world.robot import RobotConfig
from kerberos.world.planner import PlannerConfig, base_pose
from kerberos.world.rps import RPS, RPSConfig

MS = 1_000_000
T0 = 10_000 * MS
FIELD, ROBOT = FieldConfig(), RobotConfig()
_BASE = base_pose(FIELD, PlannerConfig())
HOME = (_BASE.x_m, _BASE.y_m, _BASE.theta_rad)


def odo(t_ns, x, y, theta=math.pi / 2, v=0.0, omega=0.0):
    return Odometry(t_ns=t_ns, x_m=x, y_m=y, theta_rad=theta, v_mps=v, omega_radps=omega,
                    left_mps=v, right_mps=v)


def obs(source, t_ns, gx, gy, gz=0.11, pose=HOME, seen=True, seq=0, sigma=0.0):
    """An observation of a ball at field (gx, gy, gz) by a keeper at ``pose``, robot-local."""
    x0, y0, th = pose
    dx, dy = gx - x0, gy - y0
    lx, ly = math.cos(th) * dx + math.sin(th) * dy, -math.sin(th) * dx + math.cos(th) * dy
    return BallObservation(source=source, frame_seq=seq, t_ns=t_ns, seen=seen, x_m=lx, y_m=ly,
                           z_m=gz, distance_m=math.hypot(lx, ly), bearing_rad=math.atan2(ly, lx),
                           sigma_m=sigma, blob_area_px=200, disparity_px=8.0)


def unseen(source, t_ns, seq=0):
    return BallObservation(source=source, frame_seq=seq, t_ns=t_ns, seen=False, x_m=0.0, y_m=0.0,
                           z_m=0.0, distance_m=0.0, bearing_rad=0.0, sigma_m=0.0, blob_area_px=0,
                           disparity_px=0.0)


def make_rps(**cfg):
    rps = RPS(FIELD, ROBOT, RPSConfig(**cfg), HOME)
    rps.on_odometry(odo(T0 - 100 * MS, *HOME[:2]))
    return rps


def test_ball_time_to_live():
    rps = make_rps(ball_ttl_s=0.5)
    ws = rps.on_ball(obs("stereo", T0, -2.0, 1.0, seq=7), T0 + 20 * MS)
    assert ws.ball_valid and ws.ball_source == "stereo" and ws.obs_source == "stereo"
    assert ws.obs_frame_seq == 7 and ws.t_ns == T0
    assert (ws.ball_x_m, ws.ball_y_m, ws.ball_z_m) == pytest.approx((-2.0, 1.0, 0.11))
    assert ws.ball_ttl_s == pytest.approx(0.48) and ws.ball_age_s == pytest.approx(0.02)
    ws = rps.on_ball(unseen("fisheye", T0 + 300 * MS), T0 + 310 * MS)
    assert ws.ball_valid and ws.ball_source == "prediction"
    assert ws.ball_x_m == pytest.approx(-2.0) and ws.ball_ttl_s == pytest.approx(0.19)
    ws = rps.state(T0 + 510 * MS)
    assert not ws.ball_valid and ws.ball_source == "none" and ws.ball_ttl_s < 0.0
    assert ws.obs_source == "none" and not ws.ball_moving
    assert len(rps.ball.track) == 0  # removed with the ball


def test_never_seen_ball_is_invalid():
    ws = make_rps().state(T0)
    assert not ws.ball_valid and ws.ball_source == "none"
    assert ws.ball_ttl_s == -100.0 and ws.ball_age_s == 1e6


def test_fisheye_does_not_override_a_fresh_stereo_ball():
    rps = make_rps(merge="priority", state_ball="fix")  # the seed's rule (5.1.7), fixes as they came
    rps.on_ball(obs("stereo", T0, -2.0, 1.0), T0 + 30 * MS)
    ws = rps.on_ball(obs("fisheye", T0 + 50 * MS, -2.5, 0.0), T0 + 55 * MS)
    assert ws.ball_source == "prediction" and ws.obs_source == "fisheye"
    assert (ws.ball_x_m, ws.ball_y_m) == pytest.approx((-2.0, 1.0))
    assert rps.counts["overridden"] == 1
    # the stereo ball is 100 ms old: the fisheye takes over, at the height it gives (a ball in
    # the air, placed by its size); its floor fixes are at rolling height, never below
    ws = rps.on_ball(obs("fisheye", T0 + 100 * MS, -2.1, 0.9, gz=0.6), T0 + 105 * MS)
    assert ws.ball_source == "fisheye"
    assert (ws.ball_x_m, ws.ball_y_m, ws.ball_z_m) == pytest.approx((-2.1, 0.9, 0.6))
    ws = rps.on_ball(obs("fisheye", T0 + 110 * MS, -2.1, 0.9, gz=0.0), T0 + 112 * MS)
    assert ws.ball_z_m == pytest.approx(0.11)
    ws = rps.on_ball(obs("stereo", T0 + 110 * MS, -2.15, 0.85), T0 + 150 * MS)
    assert ws.ball_source == "stereo" and ws.ball_x_m == pytest.approx(-2.15)


def test_late_frames_and_airborne_fisheye_are_not_used():
    rps = make_rps()
    rps.on_ball(obs("stereo", T0 + 100 * MS, -2.0, 1.0), T0 + 130 * MS)
    ws = rps.on_ball(obs("stereo", T0 + 60 * MS, -1.0, 1.0), T0 + 135 * MS)
    assert ws.ball_source == "prediction" and ws.ball_x_m == pytest.approx(-2.0)
    assert rps.counts["stale"] == 1
    lob = make_rps()
    for i in range(5):  # a lob seen by the stereo camera, then lost by it
        t = i * 0.033
        t_ns = T0 + round(t * 1e9)
        lob.on_ball(obs("stereo", t_ns, -1.0 - 3 * t, 0.0, 0.11 + 4 * t - 4.905 * t * t), t_ns)
    ws = lob.on_ball(obs("fisheye", T0 + 250 * MS, -3.0, 0.0), T0 + 250 * MS)
    assert ws.ball_source == "prediction" and lob.counts["untrusted"] == 1
    assert ws.ball_z_m > 0.5 and ws.ball_x_m == pytest.approx(-1.0 - 3 * 0.25, abs=1e-3)
    # a fisheye fix in the air (placed by its size) is the lob's, and is used
    t = 0.29
    ws = lob.on_ball(obs("fisheye", T0 + 290 * MS, -1.0 - 3 * t, 0.0, 0.11 + 4 * t - 4.905 * t * t), T0 + 290 * MS)
    assert ws.ball_source == "fisheye" and lob.counts["untrusted"] == 1
    assert ws.ball_z_m == pytest.approx(0.11 + 4 * t - 4.905 * t * t)


def test_a_fisheye_ball_is_not_used_while_the_stereo_just_saw_it_high():
    """Before a young track knows the ball flies, the newest stereo height does: a low lob's
    fisheye sightings (on the floor, and wrong) do not enter its track."""
    rps = make_rps(merge="weighted")
    rps.on_ball(obs("stereo", T0, -2.0, 0.5, 0.35), T0)  # one stereo sighting, 0.35 m high
    ws = rps.on_ball(obs("fisheye", T0 + 20 * MS, -2.3, 0.6), T0 + 20 * MS)
    assert rps.counts["untrusted"] == 1 and ws.ball_source == "prediction"
    rps.on_ball(obs("stereo", T0 + 40 * MS, -2.2, 0.5, 0.11), T0 + 40 * MS)  # down again: used again
    rps.on_ball(obs("fisheye", T0 + 60 * MS, -2.25, 0.5), T0 + 60 * MS)
    assert rps.counts["untrusted"] == 1


def test_weighted_merge_fuses_by_inverse_variance():
    rps = make_rps(merge="weighted", state_ball="fix")  # the fused fix as it came
    for i in range(3):
        rps.on_ball(obs("stereo", T0 + i * 33 * MS, -2.0, 1.0, sigma=0.1), T0 + i * 33 * MS)
    ws = rps.on_ball(obs("fisheye", T0 + 80 * MS, -2.0, 1.6, sigma=0.2), T0 + 80 * MS)
    assert ws.ball_source == "fisheye"
    assert ws.ball_y_m == pytest.approx(1.0 + 0.6 * (1 / 0.04) / (1 / 0.01 + 1 / 0.04))


def test_local_to_global_uses_the_pose_at_capture_time():
    rps = RPS(FIELD, ROBOT, RPSConfig(), HOME)
    rps.on_odometry(odo(T0, -4.15, -0.5, v=1.0))  # driving along field +y
    rps.on_odometry(odo(T0 + 100 * MS, -4.15, -0.4, v=1.0))
    rps.on_odometry(odo(T0 + 200 * MS, -4.15, -0.3, v=1.0))
    # captured at 50 ms, when the keeper was at y = -0.45; processed after it moved on
    seen_from = (-4.15, -0.45, math.pi / 2)
    ws = rps.on_ball(obs("stereo", T0 + 50 * MS, -3.0, 0.2, pose=seen_from), T0 + 200 * MS)
    assert (ws.ball_x_m, ws.ball_y_m) == pytest.approx((-3.0, 0.2), abs=1e-9)
    assert (ws.self_x_m, ws.self_y_m) == pytest.approx(seen_from[:2])
    # captured 50 ms after the newest odometry: dead-reckoned with its speed
    ahead = (-4.15, -0.25, math.pi / 2)
    ws = rps.on_ball(obs("stereo", T0 + 250 * MS, -3.0, 0.2, pose=ahead), T0 + 260 * MS)
    assert (ws.ball_x_m, ws.ball_y_m) == pytest.approx((-3.0, 0.2), abs=1e-9)
    assert ws.self_v_mps == 1.0
    far_ahead = rps.me.pose_at(T0 + 5_000 * MS)
    assert far_ahead[1] == pytest.approx(-0.3 + 0.2)  # extrapolation is capped


def test_heading_interpolates_across_the_wrap():
    rps = RPS(FIELD, ROBOT, RPSConfig(), HOME)
    rps.on_odometry(odo(T0, 0.0, 0.0, theta=math.pi - 0.1))
    rps.on_odometry(odo(T0 + 100 * MS, 0.0, 0.0, theta=-math.pi + 0.1))
    assert abs(rps.me.pose_at(T0 + 50 * MS)[2]) == pytest.approx(math.pi)
    assert rps.me.pose_at(T0 + 25 * MS)[2] == pytest.approx(math.pi - 0.05)


def test_world_state_carries_the_steps_the_pan_lost_and_the_heads_own_angle():
    """The stereo locator's estimate of the steps the stepper lost (``pan_check``) goes on with
    its fixes; the state's pan is the head's angle, the board's count less that."""
    rps = make_rps()
    rps.on_pan(PanState(t_ns=T0, angle_rad=-1.2, rate_radps=0.0, target_rad=-1.2, commanded_rad=-1.2, moving=False, homing=False))
    lost = dataclasses.replace(obs("stereo", T0, -1.4, 0.7), pan_offset_rad=-0.2)
    ws = rps.on_ball(lost, T0 + 5 * MS)
    assert ws.pan_offset_rad == -0.2 and ws.pan_rad == pytest.approx(-1.0)
    ws = rps.on_ball(obs("fisheye", T0 + 20 * MS, -1.4, 0.7), T0 + 25 * MS)  # the fisheye says nothing of it
    assert ws.pan_offset_rad == -0.2
    ws = rps.on_ball(unseen("stereo", T0 + 40 * MS), T0 + 45 * MS)  # after a homing run: none
    assert ws.pan_offset_rad == 0.0 and ws.pan_rad == -1.2


def test_world_state_carries_track_self_and_pan():
    rps = make_rps()
    rps.on_pan(PanState(t_ns=T0, angle_rad=-1.2, rate_radps=0.0, target_rad=-1.2, commanded_rad=-1.2, moving=False, homing=False))
    for i in range(6):
        t_ns = T0 + i * 33 * MS
        ws = rps.on_ball(obs("stereo", t_ns, -1.0 - 2.0 * i * 0.033, 0.5 + 1.0 * i * 0.033, seq=i),
                         t_ns + 5 * MS)
    assert ws.ball_moving and ws.obs_frame_seq == 5
    assert (ws.ball_vx_mps, ws.ball_vy_mps, ws.ball_vz_mps) == pytest.approx((-2.0, 1.0, 0.0))
    assert (ws.self_x_m, ws.self_y_m, ws.self_theta_rad) == pytest.approx(HOME)
    assert ws.pan_rad == -1.2
    assert ws.pan_offset_rad == 0.0
    later = rps.state(T0 + 265 * MS)
    assert later.ball_source == "prediction" and later.t_ns == T0 + 265 * MS
    # carried on from the newest point (0.165 s), rolling friction slowing it a little
    assert -1.0 - 2.0 * 0.265 < later.ball_x_m < -1.0 - 2.0 * 0.265 + 0.01


def test_world_state_carries_the_balls_uncertainty_and_the_tracks_age():
    rps = make_rps()
    states = [rps.on_ball(obs("stereo", T0 + k * 40 * MS, -2.0 - 0.16 * k, 0.5, sigma=0.02), T0 + k * 40 * MS)
              for k in range(8)]
    first, last = states[1], states[-1]
    assert last.ball_track_points == 8 and last.ball_track_age_s == pytest.approx(0.28)
    assert 0 < last.ball_var_y_m2 < 0.02 ** 2 and 0 < last.ball_var_vy_m2ps2 < first.ball_var_vy_m2ps2
    gone = rps.state(T0 + 5 * 1_000_000_000)
    assert not gone.ball_valid and gone.ball_var_x_m2 == 0.0 and gone.ball_track_points == 0


def test_both_merge_puts_a_stereo_fix_reporting_after_a_later_fisheye_one_in_its_place():
    """The stereo pair is matched on the right camera's frame after the left's, so its fix of
    the left capture reports after the fisheye's fix of a frame 20 ms later: with ``"both"`` it
    goes into the track at its own time (counted ``late``); with ``"weighted"`` it is stale."""
    def play(merge):
        rps = make_rps(merge=merge)
        ws = None
        for k in range(12):
            t = T0 + k * 40 * MS
            rps.on_odometry(odo(t, *HOME[:2]))
            ws = rps.on_ball(obs("fisheye", t + 20 * MS, -1.0 - 4.0 * (k * 0.04 + 0.02), 0.3), t + 21 * MS)
            ws = rps.on_ball(obs("stereo", t, -1.0 - 4.0 * k * 0.04, 0.3), t + 42 * MS)
        return rps, ws
    both, ws = play("both")
    assert both.counts["late"] >= 10 and both.counts["stale"] <= 1  # the first: before the track's first
    assert ws.ball_track_points == 10 and ws.ball_vx_mps == pytest.approx(-4.0, abs=1e-3)
    weighted, _ = play("weighted")
    assert weighted.counts["stale"] >= 10 and weighted.counts["late"] == 0


def test_a_late_fix_off_the_track_is_not_taken_and_never_resets_it():
    rps = make_rps()
    for k in range(10):
        rps.on_ball(obs("fisheye", T0 + k * 40 * MS, -2.0, 0.5), T0 + k * 40 * MS + MS)
    ws = rps.on_ball(obs("stereo", T0 + 340 * MS, -1.5, 0.5), T0 + 380 * MS)  # 50 cm off, late
    assert rps.counts["stale"] == 1 and rps.ball.track.resets == 0
    assert (ws.ball_x_m, ws.ball_y_m) == pytest.approx((-2.0, 0.5))


def test_a_fix_far_off_the_track_that_the_other_camera_contradicts_is_disputed_not_a_kick():
    """The stereo pair matched on something else, 0.9 m off the ball the fisheye follows: with the
    fisheye's fix 20 ms before on the track, the stereo fix is not used (counted ``disputed``) and
    the track goes on; without a recent fisheye fix it restarts the track as a kick would."""
    rps = make_rps()
    for k in range(10):
        t = T0 + k * 40 * MS
        rps.on_ball(obs("fisheye", t, -1.5, -1.8), t + MS)
    ghost = T0 + 380 * MS
    ws = rps.on_ball(obs("stereo", ghost, -2.2, -2.4, sigma=0.05), ghost + 2 * MS)
    assert rps.counts["disputed"] == 1 and rps.ball.track.resets == 0
    assert (ws.ball_x_m, ws.ball_y_m) == pytest.approx((-1.5, -1.8), abs=1e-6)
    # 100 ms after the fisheye's newest fix nothing contradicts it: a kick, the track restarts
    ws = rps.on_ball(obs("stereo", ghost + 100 * MS, -2.2, -2.4, sigma=0.05), ghost + 102 * MS)
    assert rps.counts["disputed"] == 1 and rps.ball.track.resets == 1
    assert (ws.ball_x_m, ws.ball_y_m) == pytest.approx((-2.2, -2.4), abs=1e-6)


def _flying(rps, n=5, dt=0.04):
    """A lob seen by the stereo camera, then lost by it: the track flies on towards the goal."""
    for i in range(n):
        t = i * dt
        t_ns = T0 + round(t * 1e9)
        rps.on_ball(obs("stereo", t_ns, -1.0 - 3 * t, 0.0, 0.11 + 4 * t - 4.905 * t * t), t_ns)


def test_floor_fixes_lying_still_while_the_flying_track_moves_on_restart_it():
    """The last shot's track flies on (predicted in the air, so the fisheye's floor fixes are not
    trusted); the ball placed anew lies still in the fisheye's fixes, three in a row: the track
    restarts from them, a ball at rest there."""
    rps = make_rps()
    _flying(rps)
    for k, t in enumerate((200, 240)):
        ws = rps.on_ball(obs("fisheye", T0 + t * MS, -2.3, 0.6 + 0.01 * k), T0 + t * MS)
        assert ws.ball_source == "prediction" and ws.ball_z_m > 0.3
    assert rps.counts["untrusted"] == 2
    ws = rps.on_ball(obs("fisheye", T0 + 280 * MS, -2.31, 0.6), T0 + 280 * MS)
    assert rps.counts["still_floor"] == 1 and rps.counts["untrusted"] == 2
    assert ws.ball_source == "fisheye" and not ws.ball_moving and ws.ball_track_points == 3
    assert (ws.ball_x_m, ws.ball_y_m, ws.ball_z_m) == pytest.approx((-2.31, 0.6, 0.11), abs=0.01)
    ws = rps.on_ball(obs("fisheye", T0 + 320 * MS, -2.3, 0.61), T0 + 320 * MS)  # trusted now
    assert ws.ball_source == "fisheye" and rps.counts["untrusted"] == 2


def test_floor_fixes_that_move_like_the_flying_ball_stay_untrusted():
    """A ball in the air projects on the floor where the fisheye's floor fixes put it, and they
    move with it: not a ball at rest, however many."""
    rps = make_rps()
    _flying(rps)
    for k in range(5):
        t = 200 + 40 * k
        ws = rps.on_ball(obs("fisheye", T0 + t * MS, -1.8 - 0.12 * k, 0.0), T0 + t * MS)
    assert rps.counts["untrusted"] == 5 and rps.counts["still_floor"] == 0
    assert ws.ball_source == "prediction"
    off = make_rps(still_floor_fixes=0)  # off: never
    _flying(off)
    for k in range(5):
        off.on_ball(obs("fisheye", T0 + (200 + 40 * k) * MS, -2.3, 0.6), T0 + (200 + 40 * k) * MS)
    assert off.counts["untrusted"] == 5 and off.counts["still_floor"] == 0


def test_a_sighting_the_gate_holds_stays_the_ball_until_the_next_fix():
    """A fix 20 cm off a still track is held by its gate (one alone may be an outlier); the
    state for it shows it, and so does the state for the other camera's frame without a ball
    that follows, rather than flipping back to the track it left."""
    rps = make_rps()
    for k in range(6):
        rps.on_ball(obs("fisheye", T0 + k * 40 * MS, -2.0, 0.5, sigma=0.02), T0 + k * 40 * MS)
    t = T0 + 240 * MS
    ws = rps.on_ball(obs("fisheye", t, -2.0, 0.7, sigma=0.02), t)
    assert rps.ball.track.held is not None and rps.ball.track.resets == 0
    assert ws.ball_y_m == pytest.approx(0.7)
    ws = rps.on_ball(unseen("stereo", t + 2 * MS), t + 22 * MS)
    assert ws.ball_source == "fisheye" and ws.ball_y_m == pytest.approx(0.7)
    ws = rps.on_ball(obs("fisheye", t + 40 * MS, -2.0, 0.5, sigma=0.02), t + 40 * MS)  # back on the track: an outlier
    assert rps.ball.track.held is None and rps.ball.track.resets == 0
    ws = rps.on_ball(unseen("stereo", t + 42 * MS), t + 62 * MS)
    assert ws.ball_source == "prediction" and ws.ball_y_m == pytest.approx(0.5)


def test_a_held_sighting_within_its_own_error_of_the_track_is_not_the_ball():
    """A ball 5.4 m out: the stereo (its error half a metre there, the head a few lost steps off)
    places it 0.85 m to the side of the fisheye's fix every frame, which the track's gate holds
    and drops in turn. Held but within its own error, the stereo's fix is not the ball of its
    state: the track's is, and the ball stays where the fisheye has it."""
    rps = make_rps()
    ys = []
    for k in range(12):
        t = T0 + k * 40 * MS
        ys.append(rps.on_ball(obs("fisheye", t, 1.18, 1.0, sigma=0.15), t + MS).ball_y_m)
        ws = rps.on_ball(obs("stereo", t + 20 * MS, 1.6, 0.17, sigma=0.5), t + 21 * MS)
        ys.append(ws.ball_y_m)
    assert rps.ball.track.resets == 0
    assert max(ys[4:]) - min(ys[4:]) < 0.05 and ws.ball_source == "fisheye"


def test_a_still_ball_two_cameras_place_apart_is_one_ball_in_the_state():
    """A ball 5 m out: the stereo places it 0.3 m to the side of the fisheye's fix, every frame,
    both within the track's gate (their errors are 10 % of the distance). With ``state_ball =
    "track"`` the states show the track's ball (between the two), steady; with ``"fix"`` they
    jump between the two cameras' places each frame."""
    def play(state_ball):
        rps = make_rps(state_ball=state_ball)
        ys = []
        for k in range(14):
            t = T0 + k * 40 * MS
            ys.append(rps.on_ball(obs("fisheye", t, 0.8, -1.05), t + MS).ball_y_m)
            ys.append(rps.on_ball(obs("stereo", t + 35 * MS, 0.85, -0.75), t + 36 * MS).ball_y_m)
        return rps, ys[-8:]
    rps, ys = play("track")
    assert rps.ball.track.resets == 0 and rps.ball.track.held is None
    assert max(ys) - min(ys) < 0.1 and -1.0 < sum(ys) / len(ys) < -0.8
    _, ys = play("fix")
    assert max(ys) - min(ys) == pytest.approx(0.3)


def test_a_fix_beyond_the_walls_is_not_the_ball():
    """The field is walled (the goals' backs at the ends): a fix beyond by more than the margin
    (or three of its errors) is something else; one just inside the margin is the ball."""
    rps = make_rps()
    ws = rps.on_ball(obs("stereo", T0, -4.4, -4.1, sigma=0.2), T0)  # 1.6 m beyond the side wall
    assert rps.counts["outside"] == 1 and not ws.ball_valid
    ws = rps.on_ball(obs("fisheye", T0 + 20 * MS, -5.6, 0.0, sigma=0.05), T0 + 20 * MS)  # behind the goal's back
    assert rps.counts["outside"] == 2 and not ws.ball_valid
    ws = rps.on_ball(obs("stereo", T0 + 40 * MS, -2.0, 2.7, sigma=0.1), T0 + 40 * MS)  # 0.2 m out: its error
    assert rps.counts["outside"] == 2 and ws.ball_valid and ws.ball_y_m == pytest.approx(2.7)
    ws = rps.on_ball(obs("stereo", T0 + 80 * MS, -2.0, 3.2, sigma=0.2), T0 + 80 * MS)  # 0.7 m out, 3 sigma 0.6
    assert rps.counts["outside"] == 3


def test_negative_new_track_and_merge_settings_are_refused():
    from kerberos.world.ball_track import TrackConfig
    for bad in ({"late_max_s": -0.01}, {"kick_origin_m": -0.2}, {"kick_origin_min_span_s": -1.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            TrackConfig(**bad)
    with pytest.raises(ValueError, match="dispute_s"):
        RPSConfig(dispute_s=-0.05)
    for bad in ({"still_floor_fixes": 1}, {"still_floor_fixes": -3}, {"still_floor_m": 0.0},
                {"still_floor_track_m": -0.2}, {"outside_margin_m": 0.0}, {"state_ball": "raw"}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            RPSConfig(**bad)


def _local(gx, gy, pose=HOME):
    x0, y0, th = pose
    dx, dy = gx - x0, gy - y0
    return (math.cos(th) * dx + math.sin(th) * dy, -math.sin(th) * dx + math.cos(th) * dy)


def test_the_robots_the_fisheye_saw_are_in_the_state_in_field_coordinates_while_young():
    rps = make_rps(obstacle_ttl_s=0.3)
    seen = (_local(-3.0, 0.4), _local(-1.5, -1.0), _local(-5.2, 0.3), _local(-2.0, 3.4))  # the last two: off the field
    ws = rps.on_ball(dataclasses.replace(obs("fisheye", T0, -2.0, 1.0), obstacles_xy_m=seen), T0 + 10 * MS)
    assert [c for p in ws.obstacles_xy_m for c in p] == pytest.approx([-3.0, 0.4, -1.5, -1.0])
    ws = rps.on_ball(obs("stereo", T0 + 20 * MS, -2.0, 1.0), T0 + 30 * MS)  # the stereo sees no robots
    assert len(ws.obstacles_xy_m) == 2
    assert rps.state(T0 + 290 * MS).obstacles_xy_m and not rps.state(T0 + 310 * MS).obstacles_xy_m
    ws = rps.on_ball(unseen("fisheye", T0 + 40 * MS), T0 + 50 * MS)  # a newer frame without robots
    assert ws.obstacles_xy_m == ()
