"""The prediction models on hand-built tracks: 3D fit, bounces, kicks and outliers, Kalman."""

import math

import numpy as np
import pytest

from kerberos.world.ball_track import MODELS, BallTrack, TrackConfig
from kerberos.world.ballistics import BallisticsConfig
from kerberos.world.kalman import KalmanModel
from kerberos.world.parabolic3d import Parabolic3DModel

R, G, DT = 0.11, 9.81, 0.04  # ball radius, gravity, 25 Hz
NS = 1_000_000_000
T0_NS = 77 * NS


def _flight(t, p0, v0):
    """Noiseless free flight from p0 with v0 (no floor)."""
    return (p0[0] + v0[0] * t, p0[1] + v0[1] * t, p0[2] + v0[2] * t - 0.5 * G * t * t)


def _land_time(z0, vz):
    return (vz + math.sqrt(vz * vz + 2 * G * (z0 - R))) / G


P0, V0 = (-1.0, 0.4, R), (-3.0, -0.5, 4.0)
T_LAND = _land_time(R, V0[2])  # 0.815 s
LAND = _flight(T_LAND, P0, V0)
V1 = (0.8 * V0[0], 0.8 * V0[1], 0.6 * (G * T_LAND - V0[2]))  # after the bounce


def _bouncing(t):
    """A lob and its bounce (restitution 0.6, 0.8 of the horizontal speed), by hand."""
    return _flight(t, P0, V0) if t <= T_LAND else _flight(t - T_LAND, LAND, V1)


def test_3d_fit_lands_and_crosses_where_a_noiseless_parabola_does():
    model = Parabolic3DModel(10, R)
    for i in range(8):
        model.add(i * DT, *_flight(i * DT, P0, V0))
    t_now = 7 * DT
    t, x, y = model.landing(t_now)
    assert t == pytest.approx(T_LAND, abs=1e-9)
    assert (x, y) == pytest.approx(LAND[:2], abs=1e-9)
    t_c, y_c, z_c = model.crossing_x(-2.5, t_now)  # still in the air there
    tau = (-2.5 - P0[0]) / V0[0]
    assert t_c == pytest.approx(tau, abs=1e-9)
    assert (y_c, z_c) == pytest.approx(_flight(tau, P0, V0)[1:], abs=1e-9)


def test_3d_fit_with_gravity_fitted_recovers_g():
    model = Parabolic3DModel(10, R, fit_gravity=True)
    for i in range(8):
        model.add(i * DT, *_flight(i * DT, P0, V0))
    assert model.landing(7 * DT)[0] == pytest.approx(T_LAND, abs=1e-6)


def test_bounce_is_predicted_across_then_found_and_the_window_restarts():
    model = Parabolic3DModel(10, R)
    n_before = int(T_LAND / DT) + 1
    for i in range(n_before):
        model.add(i * DT, *_bouncing(i * DT))
    assert model.bounces == 0 and len(model) == 10
    # before the bounce: where the ball is after it and where it lands next
    t_after = T_LAND + 0.2
    assert model.position_at(t_after) == pytest.approx(_bouncing(t_after), abs=1e-6)
    t2 = T_LAND + _land_time(R, V1[2])
    assert model.landing(T_LAND + 1e-3) == pytest.approx((t2, *_bouncing(t2)[:2]), abs=1e-6)
    for i in range(n_before, n_before + 4):
        model.add(i * DT, *_bouncing(i * DT))
    assert model.bounces == 1
    assert len(model) == 4  # only the points after the bounce
    assert model.landing(n_before * DT + 0.12)[0] == pytest.approx(t2, abs=1e-6)


def test_a_bounce_with_the_wrong_restitution_is_still_found_and_then_measured():
    wrong = BallisticsConfig(restitution=0.45, tangential_keep=0.95)
    model = Parabolic3DModel(10, R, wrong)
    n_before = int(T_LAND / DT) + 1
    for i in range(n_before + 5):
        model.add(i * DT, *_bouncing(i * DT))
    assert model.bounces == 1 and len(model) == 5
    t2 = T_LAND + _land_time(R, V1[2])
    t, x, y = model.landing((n_before + 4) * DT)  # from the new window's fit, not the prior
    assert t == pytest.approx(t2, abs=1e-6) and (x, y) == pytest.approx(_bouncing(t2)[:2], abs=1e-5)


def test_ball_track_predicts_the_crossing_height_after_a_bounce():
    track = BallTrack(TrackConfig(model="parabolic3d"), R)
    for i in range(int(T_LAND / DT) - 2):  # the ball still in its first flight
        track.add(T0_NS + round(i * DT * NS), *_bouncing(i * DT))
    x_line = LAND[0] - 0.5  # beyond the landing point
    now = T0_NS + round((int(T_LAND / DT) - 3) * DT * NS)
    t_until, y, z = track.crossing_x(x_line, now)
    tau = (x_line - LAND[0]) / V1[0]
    assert (y, z) == pytest.approx(_flight(tau, LAND, V1)[1:], abs=1e-6)
    assert t_until == pytest.approx(T_LAND + tau - (now - T0_NS) / NS, abs=1e-6)


def _roll_then_kick(track, kick_at=15, n=25, noise=0.01, seed=0):
    """A ball rolling at 3 m/s along -x, sent off at 4 m/s along +y at frame ``kick_at``."""
    rng = np.random.default_rng(seed)
    resets = []
    for i in range(n):
        t = i * DT
        x = -1.0 - 3.0 * min(t, kick_at * DT)
        y = 0.5 + 4.0 * max(0.0, t - kick_at * DT)
        e = rng.normal(0.0, noise, 2)
        resets.append(track.add(T0_NS + round(t * NS), x + e[0], y + e[1], R, sigma_m=noise))
    return resets


@pytest.mark.parametrize("model", MODELS)
def test_a_kick_resets_every_model(model):
    track = BallTrack(TrackConfig(model=model), R)
    resets = _roll_then_kick(track)
    assert resets.count(True) == 1 and 15 < resets.index(True) <= 18
    vx, vy, _ = track.velocity()
    assert (vx, vy) == pytest.approx((0.0, 4.0), abs=0.35)


@pytest.mark.parametrize("model", MODELS)
def test_a_single_outlier_resets_no_model(model):
    track = BallTrack(TrackConfig(model=model), R)
    rng = np.random.default_rng(3)
    for i in range(20):
        t = i * DT
        dx = 0.35 if i == 12 else 0.0  # one stray point 35 cm off
        e = rng.normal(0.0, 0.005, 2)
        assert not track.add(T0_NS + round(t * NS), -1.0 - 3.0 * t + dx + e[0], 0.5 + e[1], R, sigma_m=0.005)
    assert track.resets == 0
    assert track.velocity()[0] == pytest.approx(-3.0, abs=0.1)


def test_the_2d_linear_model_is_not_reset_by_height():
    track = BallTrack(TrackConfig(model="linear"), R)
    for i in range(15):
        track.add(T0_NS + round(i * DT * NS), *_flight(i * DT, P0, V0))
    assert track.resets == 0 and track.predict(T0_NS)[2] == R


def test_kalman_converges_on_a_straight_track():
    model = KalmanModel(10, R)
    rng = np.random.default_rng(5)
    sigmas = []
    for i in range(60):
        t = i * DT
        e = rng.normal(0.0, 0.02, 2)
        model.add(t, -1.0 - 2.5 * t + e[0], 0.3 + 0.8 * t + e[1], R, 0.02)
        sigmas.append(model.speed_sigma_mps())
    assert not model.airborne
    vx, vy, vz = model.velocity()
    assert (vx, vy, vz) == pytest.approx((-2.5, 0.8, 0.0), abs=0.1)
    assert sigmas[-1] < 0.25 * sigmas[2] and abs(sigmas[-1] - sigmas[-10]) < 0.01  # settled
    t = 59 * DT
    assert model.position_at(t)[:2] == pytest.approx((-1.0 - 2.5 * t, 0.3 + 0.8 * t), abs=0.03)


def test_kalman_3d_follows_a_lob_across_its_bounce():
    model = KalmanModel(10, R)
    n = int(T_LAND / DT) + 5
    for i in range(n):
        model.add(i * DT, *_bouncing(i * DT), 0.005)
    assert model.airborne
    t_now = (n - 1) * DT
    t2 = T_LAND + _land_time(R, V1[2])
    t, x, y = model.landing(t_now)
    assert t == pytest.approx(t2, abs=0.02) and (x, y) == pytest.approx(_bouncing(t2)[:2], abs=0.05)


def test_track_config_names_its_models():
    with pytest.raises(ValueError):
        TrackConfig(model="spline")


def _lie_then_kick(track, n_still=25, to=(0.0, 0.5), speed=5.0, n_after=4, jump=None, noise=0.0,
                   seed=0):
    """A ball lying at (3, 0) for ``n_still`` frames, then shot at ``speed`` towards ``to``, 13 ms
    after the last still frame; or, with ``jump``, lifted and laid down at ``jump`` (a ball
    placed anew). Returns per frame its time and whether the track had a moving ball after it."""
    rng = np.random.default_rng(seed)
    kick_t = (n_still - 1) * DT + 0.013
    d = np.subtract(to, (3.0, 0.0))
    u = d / np.linalg.norm(d)
    out = []
    for i in range(n_still + n_after):
        t = i * DT
        if jump is not None:
            x, y = (3.0, 0.0) if t < kick_t else jump
        else:
            x, y = np.add((3.0, 0.0), u * speed * max(0.0, t - kick_t))
        e = rng.normal(0.0, noise, 2)
        track.add(T0_NS + round(t * NS), x + e[0], y + e[1], R, sigma_m=max(noise, 0.005))
        out.append((t, track.ready and track.is_moving()))
    return out


@pytest.mark.parametrize("model", MODELS)
def test_a_kick_from_rest_starts_where_the_ball_lay(model):
    """The second frame after the kick gives the shot: the rest point is its first point, at the
    time the new points place it."""
    track = BallTrack(TrackConfig(model=model), R)
    frames = _lie_then_kick(track, n_after=2)
    assert track.resets == 1 and frames[-1][1] and not frames[-2][1]
    t_until, y, _ = track.crossing_x(0.0, T0_NS + round(frames[-1][0] * NS))
    assert y == pytest.approx(0.5, abs=1e-6)
    assert track.velocity()[:2] == pytest.approx(tuple(5.0 * np.array((-3.0, 0.5)) / math.hypot(3.0, 0.5)), abs=0.01)
    # without the rest point the same track needs a third frame
    plain = BallTrack(TrackConfig(model=model, kick_origin_m=None), R)
    assert not _lie_then_kick(plain, n_after=2)[-1][1]
    assert _lie_then_kick(BallTrack(TrackConfig(model=model, kick_origin_m=None), R), n_after=3)[-1][1]


def test_the_rest_point_steadies_the_first_direction_of_a_noisy_kick():
    """Over 200 noisy kicks (1 cm): with the rest point the first crossing comes a frame sooner
    and about as near the truth as the kick's own three points a frame later; at that frame,
    nearer."""
    def err(origin_m, n_after, seed):
        track = BallTrack(TrackConfig(kick_origin_m=origin_m), R)
        frames = _lie_then_kick(track, n_after=n_after, noise=0.01, seed=seed)
        assert frames[-1][1] and frames[-2][1] == (n_after - (origin_m is None) > 2)
        return abs(track.crossing_x(0.0, T0_NS + round(frames[-1][0] * NS))[1] - 0.5)
    sooner = np.percentile([err(0.2, 2, s) for s in range(200)], [50, 95])
    with_rest = np.percentile([err(0.2, 3, s) for s in range(200)], [50, 95])
    without = np.percentile([err(None, 3, s) for s in range(200)], [50, 95])
    assert np.all(sooner < 1.15 * without) and np.all(with_rest < 0.8 * without)


def test_a_ball_placed_anew_is_not_taken_for_a_kick_from_where_it_lay():
    track = BallTrack(TrackConfig(), R)
    frames = _lie_then_kick(track, n_after=3, jump=(2.0, 1.0))
    assert track.resets == 1 and not frames[-1][1]
    assert track.predict(T0_NS + round(frames[-1][0] * NS)) == pytest.approx((2.0, 1.0, R), abs=1e-6)


def _kick_seen_noisy(cfg: TrackConfig, ahead_m: float = 0.13):
    """A ball lying at (3, 0), shot at 8 m/s along -x 9 ms after its last still frame; seen 19 ms
    after that frame by a stereo fix ``ahead_m`` too far along (its error 9.5 cm, as at 2.4 m),
    then 21 ms later by a fisheye fix (3.2 cm): the two points' own line (about 2 m/s) passes
    nowhere near the rest point in time. Returns the track after the first and the second."""
    track = BallTrack(cfg, R)
    for i in range(25):
        track.add(T0_NS + round(i * DT * NS), 3.0, 0.0, R, sigma_m=0.01)
    t_kick = 24 * DT + 0.009
    t1, t2 = 24 * DT + 0.0188, 24 * DT + 0.0398
    track.add(T0_NS + round(t1 * NS), 3.0 - 8.0 * (t1 - t_kick) - ahead_m, 0.02, R, sigma_m=0.095)
    first = track.ready and track.is_moving()
    track.add(T0_NS + round(t2 * NS), 3.0 - 8.0 * (t2 - t_kick), 0.0, R, sigma_m=0.032)
    return first, track


def test_a_noisy_first_fix_still_starts_the_kick_where_the_ball_lay():
    """The path from the rest point that passes both points within their errors anchors the
    track: moving along the kick with the second point (the penalties of seed 2 traced: the
    keeper sent 25-75 ms sooner); without it (``kick_origin_sigmas`` None) no anchor yet."""
    first, track = _kick_seen_noisy(TrackConfig())
    assert not first and track.resets == 1 and track.ready and track.is_moving()
    vx, vy, _ = track.velocity()
    assert -10.0 < vx < -5.0 and abs(vy) < 0.5
    assert list(track._window)[0][1:3] == pytest.approx((3.0, 0.0), abs=1e-6)  # the rest point first
    _, plain = _kick_seen_noisy(TrackConfig(kick_origin_sigmas=None))
    assert plain.resets == 1 and not plain.ready
    # a fix that far off the path (1 m: 10 of its errors) anchors nothing
    _, off = _kick_seen_noisy(TrackConfig(), ahead_m=1.0)
    assert off.resets == 1 and not off.ready
    with pytest.raises(ValueError, match="kick_origin_sigmas"):
        TrackConfig(kick_origin_sigmas=0.0)


def test_a_ball_placed_anew_after_a_gap_is_not_a_slow_kick_from_where_it_lay():
    """A ball lying at (3, 0), unseen for 0.5 s, then seen lying 0.5 m away by two fixes 6 cm
    apart (their noise): a 1 m/s path from the rest point would pass both within their errors,
    but the old track was seen too long before them to time a kick."""
    def placed(cfg):
        track = BallTrack(cfg, R)
        for i in range(25):
            track.add(T0_NS + round(i * DT * NS), 3.0, 0.0, R, sigma_m=0.01)
        for j, (x, y, sigma) in enumerate(((2.6, 0.3, 0.1), (2.66, 0.3, 0.03))):
            track.add(T0_NS + round((24 * DT + 0.5 + j * 0.021) * NS), x, y, R, sigma_m=sigma)
        return track
    track = placed(TrackConfig())
    assert track.resets == 1 and not (track.ready and track.is_moving())
    assert placed(TrackConfig(kick_origin_max_gap_s=10.0)).is_moving()  # what the gap guards against


def test_a_young_track_bent_by_one_far_stereo_fix_is_no_kick_to_anchor():
    """A ball lying at (-1.62, -0.92), just placed: fisheye fixes (3.5 cm) every 40 ms, and a
    stereo fix 20 cm too far (its error 12 cm; taken while the head turned) as the third point.
    That three-point track "moves" at 3 m/s with a velocity error as large; the next stereo fix,
    on the ball, restarts it. Its velocity is no kick's start (less than two of its own errors
    off the new points'): no anchor, and the ball lies still. Anchored on it (the rule off, and
    the fit unweighted as it was then), the ball ran at the goal at 2 m/s, and the keeper took it
    for a shot (seed 3's staging 234). The weighted fit (``weighted_fit``, off by default) does
    not even restart: the far fix weighs a tenth of a fisheye one, and the young track never runs."""
    def played(cfg):
        track = BallTrack(cfg, R)
        for t, x, sigma in ((0.02, -1.62, 0.035), (0.06, -1.62, 0.035), (0.08, -1.42, 0.12),
                            (0.10, -1.62, 0.035), (0.12, -1.62, 0.11), (0.14, -1.62, 0.035)):
            track.add(T0_NS + round(t * NS), x, -0.92, R, sigma_m=sigma)
        return track
    track = played(TrackConfig())
    assert track.resets == 1 and math.hypot(*track.velocity()[:2]) < 0.3
    bent = played(TrackConfig(kick_origin_speed_sigmas=0.0))
    assert bent.resets == 1 and bent.velocity()[0] < -1.5  # what the rule guards against
    for cfg in (TrackConfig(weighted_fit=True), TrackConfig(kick_origin_speed_sigmas=0.0, weighted_fit=True)):
        weighted = played(cfg)
        assert weighted.resets == 0 and math.hypot(*weighted.velocity()[:2]) < 0.3
    with pytest.raises(ValueError, match="kick_origin_speed_sigmas"):
        TrackConfig(kick_origin_speed_sigmas=-1.0)


@pytest.mark.parametrize("model", MODELS)
def test_a_deflection_starts_where_the_ball_left_its_old_track(model):
    """A ball rolling along -x turned along +y: the point where it turned starts the new track,
    which is ready a frame sooner than from its own points, with the new velocity."""
    def first_ready(origin_m):
        for n in range(16, 25):
            track = BallTrack(TrackConfig(model=model, kick_origin_m=origin_m), R)
            _roll_then_kick(track, noise=0.0, n=n)
            vx, vy, _ = track.velocity()
            if track.resets and track.ready and vy > 1.0:
                return n, (vx, vy)
    n_plain, _ = first_ready(None)
    n_anchor, v = first_ready(0.2)
    assert n_anchor == n_plain - 1
    assert v == pytest.approx((0.0, 4.0), abs=0.05)


def _lie_then_lob(track, v0=(-6.5, -2.9, 3.0), n_after=3, n_still=12, kick_after_s=0.010):
    """A ball lying at (1, 1) for ``n_still`` frames, lobbed with ``v0`` ``kick_after_s`` after the
    last still frame, seen ``n_after`` times in its flight (noiseless); the kick's time in seconds."""
    kick_t = (n_still - 1) * DT + kick_after_s
    for i in range(n_still + n_after):
        t = i * DT
        x, y, z = (1.0, 1.0, R) if t < kick_t else _flight(t - kick_t, (1.0, 1.0, R), v0)
        track.add(T0_NS + round(t * NS), x, y, z, sigma_m=0.02)
    return kick_t


def test_a_lob_from_rest_is_in_the_air_from_its_origin_on():
    """Its origin on the floor and two points after it, only the second of them above the
    airborne margin: the track is in the air, not a rolling ball that the lob's next point
    would reset (the prediction bench, once it showed the ball lying before the kick, found
    lobs reset at their third frame and no landing 0.5 s before it)."""
    v0 = (-6.5, -2.9, 3.0)
    track = BallTrack(TrackConfig(), R)
    kick_t = _lie_then_lob(track, v0, n_after=2)
    assert track.resets == 1 and track.airborne
    kick_t = _lie_then_lob(track := BallTrack(TrackConfig(), R), v0, n_after=3)
    assert track.resets == 1 and track.airborne
    t_land = _land_time(R, v0[2])
    truth = _flight(t_land, (1.0, 1.0, R), v0)
    land = track.landing(T0_NS + round((kick_t + 3 * DT) * NS))
    assert land is not None and math.hypot(land[1] - truth[0], land[2] - truth[1]) < 0.05

