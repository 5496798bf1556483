"""Track models (seed 5.2) against numpy.polyfit, and the ball track's decisions."""

import math

import numpy as np
import pytest

from kerberos.world import track as tr
from kerberos.world.ball_track import BallTrack, TrackConfig, window_outlier
from kerberos.world.track import SlidingLinearModel, SlidingParabolicModel

NS = 1_000_000_000
T0_NS = 123 * NS  # tracks start at an arbitrary monotonic time


def _noisy_line(n, seed=0, t0=5000.0):
    """n points of a ball rolling at about 1.5 m/s, irregular frame times, 2 cm noise."""
    rng = np.random.default_rng(seed)
    t = t0 + np.cumsum(rng.uniform(0.02, 0.05, n))
    x = -1.0 - 1.2 * (t - t0) + rng.normal(0.0, 0.02, n)
    y = 0.5 + 0.9 * (t - t0) + rng.normal(0.0, 0.02, n)
    return t, x, y


def _check_linear_against_polyfit(model, t, x, y):
    n = len(model)
    tw, xw, yw = t[-n:], x[-n:], y[-n:]
    (vx, px), (vy, py) = np.polyfit(tw - tw[0], xw, 1), np.polyfit(tw - tw[0], yw, 1)
    np.testing.assert_allclose(model.velocity(), (vx, vy), rtol=1e-9)
    t_q = tw[-1] + 0.2
    tau = t_q - tw[0]
    np.testing.assert_allclose(model.position_at(t_q), (px + vx * tau, py + vy * tau), rtol=1e-9)


def test_linear_model_matches_polyfit_while_filling_and_sliding():
    t, x, y = _noisy_line(60)
    model = SlidingLinearModel(10)
    for i in range(len(t)):
        model.add(t[i], x[i], y[i])
        assert len(model) == min(i + 1, 10)
        assert model.t_first_s == t[max(0, i - 9)]
        if i >= 1:
            _check_linear_against_polyfit(model, t[: i + 1], x[: i + 1], y[: i + 1])


def test_linear_model_matches_polyfit_after_many_slides():
    t, x, y = _noisy_line(5000, seed=3)
    model = SlidingLinearModel(10)
    for i in range(len(t)):
        model.add(t[i], x[i], y[i])
        if i % 97 == 0 and i > 10:  # both between and right after the periodic rebuilds
            _check_linear_against_polyfit(model, t[: i + 1], x[: i + 1], y[: i + 1])
    _check_linear_against_polyfit(model, t, x, y)


def test_linear_model_recursion_alone_matches_polyfit(monkeypatch):
    monkeypatch.setattr(tr, "_REBUILD_EVERY", 10**9)  # the seed's eqs. (23)-(27) only
    t, x, y = _noisy_line(1000, seed=5)
    model = SlidingLinearModel(10)
    for i in range(len(t)):
        model.add(t[i], x[i], y[i])
    _check_linear_against_polyfit(model, t, x, y)


def test_linear_model_rejects_time_going_backwards():
    model = SlidingLinearModel(10)
    model.add(1.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        model.add(0.5, 0.0, 0.0)


def test_is_moving_is_the_square_mean_mean_square_spread():
    rng = np.random.default_rng(1)
    still = SlidingLinearModel(10)
    pts = rng.normal(0.0, 0.01, (10, 2)) + (-3.0, 1.0)
    for i, (px, py) in enumerate(pts):
        still.add(i * 0.033, px, py)
    assert still.std_m() == pytest.approx(math.sqrt(pts.var(axis=0).sum()), rel=1e-6)
    assert not still.is_moving(0.03)
    t, x, y = _noisy_line(10)
    rolling = SlidingLinearModel(10)
    for i in range(10):
        rolling.add(t[i], x[i], y[i])
    assert rolling.is_moving(0.03)


def _lob(t, v0=(-3.0, 0.4, 4.0), p0=(-1.0, 0.5, 0.11), g=9.81):
    return (p0[0] + v0[0] * t, p0[1] + v0[1] * t, p0[2] + v0[2] * t - 0.5 * g * t * t)


def test_parabolic_model_matches_polyfit_after_slides():
    rng = np.random.default_rng(2)
    t = 40.0 + np.cumsum(rng.uniform(0.02, 0.04, 300))
    z = 1.0 + 2.0 * np.sin(t) + rng.normal(0.0, 0.01, t.size)
    model = SlidingParabolicModel(10, fit_gravity=True)
    for i in range(t.size):
        model.add(t[i], 0.0, 0.0, z[i])
    tw = t[-10:] - t[-10]
    a, v, p = np.polyfit(tw, z[-10:], 2)
    assert model.accel_z() == pytest.approx(2.0 * a, rel=1e-9)
    assert model.position_at(t[-1])[2] == pytest.approx(p + v * tw[-1] + a * tw[-1] ** 2, rel=1e-9)
    assert model.velocity()[2] == pytest.approx(v + 2.0 * a * tw[-1], rel=1e-9)


def test_weighted_parabolic_model_matches_weighted_polyfit_after_slides():
    """Each point weighs its own inverse variance: the sliding sums give numpy's weighted fit
    (polyfit's w is the square root of the weight), across slides and rebuilds."""
    rng = np.random.default_rng(3)
    n = 250
    t = 10.0 + np.cumsum(rng.uniform(0.02, 0.04, n))
    x, y = 2.0 - 3.0 * (t - 10.0), 0.4 * (t - 10.0)
    z = 1.0 + 2.0 * np.sin(t)
    sigma = rng.choice((0.01, 0.035, 0.12), n)  # fisheye- and stereo-like errors
    x, y, z = (c + rng.normal(0.0, 1.0, n) * sigma for c in (x, y, z))
    w = (0.01 / sigma) ** 2
    for fit_gravity in (True, False):
        model = SlidingParabolicModel(10, fit_gravity=fit_gravity)
        for i in range(n):
            model.add(t[i], x[i], y[i], z[i], w[i])
        tw, ww = t[-10:] - t[-10], np.sqrt(w[-10:])
        vx, px = np.polyfit(tw, x[-10:], 1, w=ww)
        if fit_gravity:
            a, vz, pz = np.polyfit(tw, z[-10:], 2, w=ww)
        else:
            a = -0.5 * 9.81
            vz, pz = np.polyfit(tw, z[-10:] - a * tw ** 2, 1, w=ww)
        tq = tw[-1]
        got = model.position_at(t[-1])
        assert got[0] == pytest.approx(px + vx * tq, rel=1e-9)
        assert got[2] == pytest.approx(pz + vz * tq + a * tq * tq, rel=1e-9)
        assert model.velocity()[2] == pytest.approx(vz + 2.0 * a * tq, rel=1e-9)


def test_a_point_that_claims_a_large_error_bends_a_weighted_fit_little():
    """Three fisheye-like points (3.5 cm) of a still ball and one stereo-like point 20 cm off
    with 12 cm of error: unweighted, the line through them runs at 0.86 m/s; weighted, at
    0.10 m/s (the stray point weighs 0.085 of a good one)."""
    pts = ((0.02, 0.0, 0.035), (0.06, 0.0, 0.035), (0.08, 0.2, 0.12), (0.10, 0.0, 0.035))
    plain, weighted = SlidingParabolicModel(10), SlidingParabolicModel(10)
    for t, x, sigma in pts:
        plain.add(t, x, 0.0, 0.11)
        weighted.add(t, x, 0.0, 0.11, (0.035 / sigma) ** 2)
    assert plain.velocity()[0] == pytest.approx(6 / 7)
    assert 0.0 < weighted.velocity()[0] < 0.15 * plain.velocity()[0]


def test_parabolic_fit_recovers_g_and_the_landing_point_of_a_lob():
    rng = np.random.default_rng(4)
    model = SlidingParabolicModel(10, fit_gravity=True)
    for i in range(10):
        t = i / 30.0
        x, y, z = _lob(t)
        model.add(t, x + rng.normal(0, 0.002), y + rng.normal(0, 0.002), z + rng.normal(0, 0.002))
    assert model.accel_z() == pytest.approx(-9.81, abs=0.6)
    t_land_true = 4.0 / (0.5 * 9.81)
    t_land = model.time_at_height(0.11)
    assert t_land == pytest.approx(t_land_true, abs=0.02)
    x_land, y_land, _ = model.position_at(t_land)
    assert (x_land, y_land) == pytest.approx(_lob(t_land_true)[:2], abs=0.06)


def test_ball_track_lob_uses_the_parabola_with_fixed_gravity():
    track = BallTrack(TrackConfig(), ball_radius_m=0.11)
    for i in range(6):
        t = i / 30.0
        track.add(T0_NS + round(t * NS), *_lob(t))
    assert track.airborne
    now = T0_NS + round(5 / 30.0 * NS)
    t_until, x, y = track.landing(now)
    t_land = 4.0 / (0.5 * 9.81)
    assert t_until == pytest.approx(t_land - 5 / 30.0, abs=1e-6)
    assert (x, y) == pytest.approx(_lob(t_land)[:2], abs=1e-5)
    assert track.predict(now + 2 * NS)[2] == 0.11  # clamped at rolling height after landing


def _shot(track, n, start=(-0.5, 1.0), aim=(-4.15, -0.3), speed=4.0, noise=0.01, seed=0):
    """Feed n frames of a straight shot; returns the time of the last frame."""
    rng = np.random.default_rng(seed)
    d = np.subtract(aim, start)
    v = speed * d / np.linalg.norm(d)
    for i in range(n):
        t_ns = T0_NS + i * 33_000_000
        p = np.add(start, v * (i * 0.033)) + rng.normal(0.0, noise, 2)
        track.add(t_ns, p[0], p[1], 0.11)
    return T0_NS + (n - 1) * 33_000_000, v


def test_crossing_of_a_straight_shot():
    track = BallTrack()
    now, v = _shot(track, 10)
    t_until, y, z = track.crossing_x(-4.15, now)
    x_now = -0.5 + v[0] * 9 * 0.033
    assert t_until == pytest.approx((-4.15 - x_now) / v[0], abs=0.03)
    assert y == pytest.approx(-0.3, abs=0.05)
    assert z == 0.11
    assert track.crossing_x(0.0, now) is None  # a line behind the ball: moving away from it


def test_no_crossing_for_a_still_ball_or_too_few_points():
    track = BallTrack()
    now, v = _shot(track, 2, noise=0.0)
    assert not track.ready and track.velocity() == (0.0, 0.0, 0.0)
    assert track.crossing_x(-4.15, now) is None
    newest = (-0.5 + v[0] * 0.033, 1.0 + v[1] * 0.033, 0.11)
    assert track.predict(now + NS) == pytest.approx(newest)  # held, not extrapolated
    still = BallTrack()
    now, _ = _shot(still, 10, speed=0.0, noise=0.005)
    assert not still.is_moving()
    assert still.crossing_x(-4.15, now) is None


def test_rebound_resets_the_track_and_noise_does_not():
    track = BallTrack()
    _shot(track, 200, speed=0.0, noise=0.03, seed=7)
    assert track.resets == 0
    track = BallTrack()
    dt = 0.033
    resets = []
    for i in range(30):  # rolls to the keeper at x = -4.0 at 4 m/s, then back at 3 m/s
        t = i * dt
        x = -2.0 - 4.0 * t if t <= 0.5 else -4.0 + 3.0 * (t - 0.5)
        resets.append(track.add(T0_NS + round(t * NS), x, 0.2, 0.11))
    first = resets.index(True)
    assert 0.5 / dt < first <= 0.5 / dt + 4
    assert resets.count(True) == 1
    assert track.velocity()[0] == pytest.approx(3.0, abs=0.05)


def test_a_single_outlier_is_dropped():
    track = BallTrack()
    now, _ = _shot(track, 10, speed=0.0, noise=0.0)
    assert not track.add(now + 33_000_000, -0.5 + 0.3, 1.0, 0.11)  # suspect: held back
    assert not track.add(now + 66_000_000, -0.5, 1.0, 0.11)  # the track goes on: an outlier
    assert track.resets == 0 and len(track) == 10
    assert track.predict(now + 66_000_000)[:2] == pytest.approx((-0.5, 1.0), abs=1e-9)


def test_the_gate_widens_with_the_observations_own_error():
    track = BallTrack()
    now, _ = _shot(track, 10, speed=0.0, noise=0.0)
    # 0.6 m off at sigma 0.3: under 3 sigma, no reset; over 1 sigma, suspect (held back)
    assert not track.add(now + 33_000_000, -0.5 + 0.6, 1.0, 0.11, sigma_m=0.3)
    assert track.last_t_ns == now and track.resets == 0
    assert not track.add(now + 40_000_000, -0.5 + 0.25, 1.0, 0.11, sigma_m=0.3)  # within 1 sigma
    assert track.last_t_ns == now + 40_000_000  # taken into the models
    assert track.add(now + 66_000_000, -0.5 + 1.0, 1.0, 0.11, sigma_m=0.05)


def test_a_ball_kicked_from_rest_resets_the_track_by_its_third_frame():
    track = BallTrack()
    now, _ = _shot(track, 10, speed=0.0, noise=0.0)
    moved = [track.add(now + k * 20_000_000, -0.5 - 0.1 * k, 1.0, 0.11, sigma_m=0.1) for k in (1, 2, 3)]
    assert moved == [False, False, True]


def test_a_ball_placed_anew_restarts_the_track_alone_not_from_a_held_point_no_ball_could_join():
    """A held point near the old track and a ball put down 3 m away 20 ms later: to the same
    side, but no ball goes 150 m/s; the new point starts the track alone (with the old gate the
    two made a track of over 50 m/s, and the keeper ran for a shot)."""
    track = BallTrack()
    now, _ = _shot(track, 10, speed=0.0, noise=0.0)
    assert not track.add(now + 20_000_000, -0.5 - 0.3, 1.0, 0.11, sigma_m=0.03)  # held
    assert track.add(now + 40_000_000, -3.5, 1.2, 0.11, sigma_m=0.03)  # far off: a reset
    assert len(track) == 1 and track.velocity() == (0.0, 0.0, 0.0)
    unbounded = BallTrack(TrackConfig(max_speed_mps=None))
    now, _ = _shot(unbounded, 10, speed=0.0, noise=0.0)
    unbounded.add(now + 20_000_000, -0.5 - 0.3, 1.0, 0.11, sigma_m=0.03)
    assert unbounded.add(now + 40_000_000, -3.5, 1.2, 0.11, sigma_m=0.03)
    assert unbounded.velocity()[0] < -50.0  # what the bound prevents (a track through both)


def test_the_track_speed_bound_must_be_positive():
    with pytest.raises(ValueError, match="track.max_speed_mps"):
        TrackConfig(max_speed_mps=0.0)


def test_a_late_fix_from_before_a_held_one_confirms_the_kick_a_frame_sooner():
    """The stereo pair reports after a fisheye frame captured after it: a ball kicked from rest
    whose first moved fix (the fisheye's) is held is confirmed by the stereo's, which arrives
    next but was captured between the rest and the held fix, as the next frame would."""
    track = BallTrack()
    now, _ = _shot(track, 10, speed=0.0, noise=0.0)
    assert not track.add(now + 40_000_000, -0.5 - 0.2, 1.0, 0.11, sigma_m=0.03)  # held
    assert track.held is not None and not track.is_moving()
    assert track.add_late(now + 20_000_000, -0.5 - 0.11, 1.0, 0.11, sigma_m=0.05)  # confirms: reset
    assert track.resets == 1 and track.held is None and track.is_moving()
    assert track.velocity()[0] == pytest.approx(-5.0, abs=0.5)
    assert track.last_t_ns == now + 40_000_000


@pytest.mark.parametrize("late", [(-0.5 - 0.01, 1.0), (-0.5 + 0.15, 1.0), (-0.5 - 0.25, 1.0)],
                         ids=["on the rest point", "other side", "further off than the held one"])
def test_a_late_fix_that_does_not_confirm_the_held_one_changes_nothing(late):
    track = BallTrack()
    now, _ = _shot(track, 10, speed=0.0, noise=0.0)
    assert not track.add(now + 40_000_000, -0.5 - 0.2, 1.0, 0.11, sigma_m=0.03)
    assert not track.add_late(now + 20_000_000, *late, 0.11, sigma_m=0.03)
    assert track.resets == 0 and track.held is not None and len(track) == 10
    assert not track.add_late(now - 20_000_000, -0.5 - 0.1, 1.0, 0.11)  # older than the track's newest
    assert track.resets == 0 and track.held is not None


def _deflected(cfg, noise=0.01, seed=3):
    """A ball at 5.5 m/s seen every 20 ms, deflected after 10 frames by 2.3 m/s sideways and back
    (a glance off a robot); returns the frame of the first reset after the deflection, or None."""
    rng = np.random.default_rng(seed)
    track, p, v = BallTrack(cfg), np.array([0.3, -0.17]), np.array([-5.4, 0.5])
    for i in range(30):
        if i == 10:
            v = np.array([-3.9, -1.3])
        p = p + v * 0.02
        q = p + rng.normal(0.0, noise, 2)
        if track.add(T0_NS + i * 20_000_000, q[0], q[1], 0.11, sigma_m=noise) and i >= 10:
            return i - 10
    return None


def test_a_deflection_of_a_well_followed_ball_resets_the_track_within_a_few_frames():
    """Seed 5.2.4: the sliding fit bends towards a change of direction and "adapts very slowly";
    a deflection bends a well-followed track by less than 0.15 m a frame, so a fixed gate never
    holds a point of it. The gate in the track's own prediction errors does, by the third frame."""
    assert _deflected(TrackConfig()) <= 3
    assert _deflected(TrackConfig(suspect_track_sigmas=None)) is None
    track = BallTrack()
    _shot(track, 200, speed=4.0, noise=0.01, seed=11)
    assert track.resets == 0  # a straight shot with its noise: none
    with pytest.raises(ValueError, match="suspect_floor_m"):
        TrackConfig(suspect_floor_m=0.2)


def test_older_points_are_ignored():
    track = BallTrack()
    now, _ = _shot(track, 5)
    before = len(track)
    assert not track.add(now - 1, 3.0, 3.0, 0.11)
    assert len(track) == before and track.last_t_ns == now


def test_uncertainty_shrinks_with_points_and_grows_when_they_scatter_more_than_they_say():
    def unc(n, noise, sigma=0.01):
        track = BallTrack()
        rng = np.random.default_rng(1)
        for i in range(n):
            t = T0_NS + i * 20_000_000
            track.add(t, -1.0 - 4.0 * i * 0.02 + rng.normal(0, noise), 0.3 + rng.normal(0, noise), 0.11, sigma)
        return track.uncertainty(T0_NS + (n - 1) * 20_000_000)

    few, many = unc(3, 0.01), unc(10, 0.01)
    assert many.var_v_m2ps2[1] < few.var_v_m2ps2[1] / 5 and many.points == 10 and few.points == 3
    assert many.age_s == pytest.approx(0.18)
    scattered = unc(10, 0.05)  # the points claim 1 cm and scatter 5 cm: the figures follow the scatter
    assert scattered.var_m2[1] > 5 * many.var_m2[1]
    assert BallTrack().uncertainty(T0_NS) is None


def _line(n, v=(-5.0, 1.0, 0.0), noise=0.01, seed=3, fall=0.0, vz=0.0):
    """n points 40 ms apart of a ball from (-1, 0, 0.11) at v (t_s, x, y, z, sigma_m), each axis off by noise."""
    rng = np.random.default_rng(seed)
    pts = []
    for i in range(n):
        t = i * 0.04
        x, y = -1.0 + v[0] * t + rng.normal(0, noise), v[1] * t + rng.normal(0, noise)
        z = 0.11 + vz * t - fall * t * t + rng.normal(0, noise)
        pts.append((t, x, y, z, noise))
    return pts


@pytest.mark.parametrize("seed", [3, 4, 5])
@pytest.mark.parametrize("bad", [0, 2, 5])
def test_the_look_back_finds_the_one_point_off_the_line_of_the_others(bad, seed):
    pts = _line(8, seed=seed)
    t, x, y, z, s = pts[bad]
    pts[bad] = (t, x + 0.12, y - 0.09, z, s)  # 15 of its errors off, as a stereo fix of the tail
    assert window_outlier(pts, 5.0) == bad
    assert window_outlier(_line(8, seed=seed), 5.0) is None  # the same points without it: nothing


def test_the_look_back_leaves_the_newest_point_a_bend_and_points_that_all_claim_too_little():
    pts = _line(8)
    t, x, y, z, s = pts[-1]
    assert window_outlier(pts[:-1] + [(t, x + 0.1, y, z, s)], 5.0) is None  # the newest: the gate's
    bent = _line(5) + [(p[0], p[1], p[2] + 0.5 * (p[0] - 0.16), p[3], p[4]) for p in _line(9)[5:]]
    assert window_outlier(bent, 5.0) is None  # deflected after the fifth point: more than one off
    assert window_outlier(_line(10, noise=0.05), 5.0) is None
    claimed = [(p[0], p[1], p[2], p[3], 0.01) for p in _line(10, noise=0.05)]  # scatter 5 cm, claim 1 cm
    assert window_outlier(claimed, 5.0) is None
    assert window_outlier(_line(3), 5.0) is None  # three points cannot tell which is off


def test_the_look_back_takes_a_lob_with_gravity_and_finds_a_point_off_its_arc():
    g = 9.81 / 2
    arc = _line(9, v=(-4.0, 0.5, 0.0), fall=g, vz=4.0)
    assert window_outlier(arc, 5.0, fall_mps2=g) is None
    t, x, y, z, s = arc[3]
    arc[3] = (t, x, y, z + 0.12, s)
    assert window_outlier(arc, 5.0, fall_mps2=g) == 3


def test_a_track_drops_a_stray_first_point_that_its_gate_let_in():
    """The first point of a track has no gate; the look back drops it once the others disagree."""
    def crossing(first_off_m, cfg=TrackConfig()):
        track = BallTrack(cfg)
        v = (-5.0, 1.2)
        for i in range(8):
            t = i * 0.04
            x, y = -0.5 + v[0] * t, 0.3 + v[1] * t
            if i == 0:
                y += first_off_m
            track.add(T0_NS + int(t * 1e9), x, y, 0.11, 0.01)
        return track, track.crossing_x(-4.15, T0_NS + int(0.28 * 1e9))

    clean, c0 = crossing(0.0)
    stray, c1 = crossing(0.12)
    assert clean.dropped == 0 and stray.dropped == 1
    assert abs(c1[1] - c0[1]) < 0.01
    kept, c2 = crossing(0.12, TrackConfig(outlier_sigmas=None))  # without the look back the stray point stays
    assert kept.dropped == 0 and abs(c2[1] - c0[1]) > 3 * abs(c1[1] - c0[1]) + 0.01
    with pytest.raises(ValueError, match="outlier"):
        TrackConfig(outlier_min_points=3)


@pytest.mark.parametrize("seed", range(4))
def test_a_young_track_drops_its_stray_point_rather_than_the_good_ones_after_it(seed):
    """A tail fix as a lob's third point bends the first three points' fit; the gate then held
    the good point after it and restarted from the next, anchored where the bent track was
    left (bench predict's lobs seen 9 frames that landed 0.27-0.36 m off, seed 11). The young
    look back drops the stray point instead, at once."""
    def follow(cfg):
        """The track, and its landing error after each point (None: no landing)."""
        track, v0, p0 = BallTrack(cfg), (-2.6, 0.3, 4.3), (-2.35, -1.02, 0.11)
        true = _lob(2 * v0[2] / 9.81, v0=v0, p0=p0)  # back down at 0.11 m
        rng, errs = np.random.default_rng(seed), []
        for i in range(6):
            t = 0.026 + i * 0.04
            x, y, z = (c + rng.normal(0.0, 0.004) for c in _lob(t, v0=v0, p0=p0))
            if i == 2:
                x, y, z = x + 0.07, y + 0.04, z - 0.11  # 0.135 m off, 17 of its 8 mm
            track.add(T0_NS + round(t * NS), x, y, z, 0.008)
            land = track.landing(T0_NS + round(t * NS))
            errs.append(math.hypot(land[1] - true[0], land[2] - true[1]) if land else None)
        return track, errs

    young, errs = follow(TrackConfig())
    assert young.resets == 0 and young.dropped == 1
    assert errs[2] > 0.5 and all(e < 0.15 for e in errs[3:])  # bent by the stray point, then mended
    bent, errs_bent = follow(TrackConfig(outlier_sigmas=None))  # no look back: the good points restarted it
    assert bent.resets == 1 and errs_bent[3] > 0.5 and errs_bent[4] is None


def _two_tail_fixes(cfg, deflect_at=None, seed=4):
    """A ground shot at 4.3 m/s seen every 40 ms with 1 cm noise; frames 12 and 13 are tail
    fixes, 0.14 m and 0.11 m off to the same side (or, with ``deflect_at``, the ball really
    turns there). Returns the track and its crossing error at the base line after frame 15."""
    rng = np.random.default_rng(seed)
    track, v = BallTrack(cfg), np.array([-4.2, 0.9])
    p, v_after = np.array([-0.3, -1.7]), np.array([-3.0, 3.0])
    for i in range(16):
        if deflect_at is not None and i == deflect_at:
            v = v_after
        p = p + v * 0.04
        q = p + rng.normal(0.0, 0.01, 2)
        if deflect_at is None and i in (12, 13):
            q = q + ((0.10, 0.10) if i == 12 else (0.06, 0.09))
        track.add(T0_NS + i * 40_000_000, q[0], q[1], 0.11, sigma_m=0.01)
    t_cross = (-4.15 - p[0]) / v[0]
    truth = p[1] + v[1] * t_cross
    c = track.crossing_x(-4.15, T0_NS + 15 * 40_000_000)
    return track, abs(c[1] - truth) if c else math.inf


def test_two_tail_fixes_in_a_row_are_no_rebound_once_the_next_point_is_on_the_old_track():
    """The gate takes two points in a row off to the same side for a rebound and starts over
    from them (seed 5.2.4). The old track is kept for ``revert_points`` points: the next one on
    it undoes the reset (bench predict's ground shots seen 19 and 32 frames that crossed 0.97 m
    off or not at all, seed 12); a ball that really turned gets further from it and stays reset."""
    track, err = _two_tail_fixes(TrackConfig(revert_points=2))
    assert track.resets == 1 and track.reverted == 1 and len(track) == 10
    assert err < 0.05
    restarted, err_restarted = _two_tail_fixes(TrackConfig())  # off by default (TrackConfig's note)
    assert restarted.resets == 1 and restarted.reverted == 0 and len(restarted) == 4
    assert err_restarted > 3 * err
    turned, _ = _two_tail_fixes(TrackConfig(revert_points=2), deflect_at=12)
    assert turned.resets == 1 and turned.reverted == 0
    with pytest.raises(ValueError, match="revert_points"):
        TrackConfig(revert_points=-1)
