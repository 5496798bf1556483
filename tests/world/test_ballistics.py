"""Ballistics (flight, bounces, roll) against the simulator's physics, and the residual gate."""

import math

import pytest

from kerberos.sim.physics import BallState, step_ball
from kerberos.world import ballistics as bl
from kerberos.world.field import FieldConfig
from kerberos.world.gate import ACCEPT, HOLD, RESET, ResidualGate

R = 0.11
CFG = bl.BallisticsConfig()


def _simulate(state, until_s, step=0.002):
    """(t, BallState, ground impacts) every step of the simulator, no robots."""
    field, ball, t, out, impacts = FieldConfig(), BallState(*state), 0.0, [], []
    while t < until_s - 1e-9:
        ball, events = step_ball(ball, step, field)
        t += step
        impacts += [(t, e.x_m, e.y_m) for e in events if e.kind == "ground_bounce"]
        out.append((t, ball))
    return out, impacts


def test_state_at_follows_the_simulator_through_bounces_and_the_roll():
    start = (-1.0, 0.3, R, -2.5, -0.3, 3.5)  # lands, bounces twice more, then rolls
    path, impacts = _simulate(start, 2.5)
    assert len(impacts) >= 2
    # the simulator finds an impact at its 2 ms substep: impact times drift by a few ms
    for t, ball in path[::25]:
        _, x, y, z, vx, vy, vz = bl.state_at((0.0, *start), t, R, CFG)
        assert (x, y, z) == pytest.approx((ball.x_m, ball.y_m, ball.z_m), abs=0.02), t
        if min(abs(t - i[0]) for i in impacts) > 0.02:
            assert (vx, vy) == pytest.approx((ball.vx_mps, ball.vy_mps), abs=0.02), t
    for (t_sim, x_sim, y_sim), land in zip(impacts, _landings((0.0, *start))):
        assert land == pytest.approx((t_sim, x_sim, y_sim), abs=0.012)


def _landings(state):
    out, after = [], -math.inf
    while (land := bl.landing(state, R, CFG, after)) is not None and len(out) < 3:
        out.append(land)
        after = land[0] + 1e-6
    return out


def test_crossing_of_a_lob_and_of_a_decelerating_roll():
    lob = (0.0, -1.0, 0.3, R, -4.0, -0.3, 3.5)
    path, _ = _simulate(lob[1:], 1.0)
    t_c, y_c, z_c = bl.crossing_x(lob, -4.15, R, CFG)
    t_sim, ball = next((t, b) for t, b in path if b.x_m <= -4.15)
    assert t_c == pytest.approx(t_sim, abs=0.003)
    assert (y_c, z_c) == pytest.approx((ball.y_m, ball.z_m), abs=0.01)
    roll = (0.0, -2.0, 0.5, R, -3.0, -0.4, 0.0)
    path, _ = _simulate(roll[1:], 1.5)
    t_c, y_c, z_c = bl.crossing_x(roll, -4.15, R, CFG)
    t_sim, ball = next((t, b) for t, b in path if b.x_m <= -4.15)
    assert t_c == pytest.approx(t_sim, abs=0.003) and t_c > 2.15 / 3.0  # it slowed down
    assert y_c == pytest.approx(ball.y_m, abs=0.005) and z_c == R


def test_no_crossing_away_from_the_line_or_when_the_ball_stops_short():
    assert bl.crossing_x((0.0, -2.0, 0.0, R, 3.0, 0.0, 0.0), -4.15, R, CFG) is None
    assert bl.crossing_x((0.0, -2.0, 0.0, R, -0.5, 0.0, 0.0), -4.15, R, CFG) is None  # stops in ~0.6 m
    assert bl.landing((0.0, -2.0, 0.0, R, -3.0, 0.0, 0.0), R, CFG) is None  # rolls: no landing


def test_a_fall_at_the_floor_bounces_instead_of_rolling():
    kind, _, dur = next(bl.segments((0.0, 0.0, 0.0, R - 0.01, -1.0, 0.0, -3.0), R, CFG))
    assert kind == "flight" and dur == 0.0
    _, _, _, z, _, _, vz = bl.state_at((0.0, 0.0, 0.0, R - 0.01, -1.0, 0.0, -3.0), 0.05, R, CFG)
    assert vz == pytest.approx(0.6 * 3.0 - 9.81 * 0.05, abs=1e-9) and z > R


def test_config_is_validated():
    with pytest.raises(ValueError):
        bl.BallisticsConfig(restitution=1.5)
    with pytest.raises(ValueError):
        bl.BallisticsConfig(g_mps2=0.0)


def _gate():
    return ResidualGate(reset_residual_m=0.5, suspect_residual_m=0.15, reset_sigmas=3.0)


def test_gate_holds_a_suspect_and_resets_on_a_second_one_to_the_same_side():
    gate = _gate()
    assert gate.check((1, 0.0, 0.0, R), (0.01, 0.0, 0.0)).action == ACCEPT
    assert gate.check((2, 0.2, 0.0, R), (0.2, 0.0, 0.0)).action == HOLD
    v = gate.check((3, 0.4, 0.05, R), (0.35, 0.05, 0.0))
    assert v.action == RESET and [p[0] for p in v.restart] == [2, 3]


def test_gate_two_outliers_to_opposite_sides_are_no_kick():
    gate = _gate()
    assert gate.check((2, 0.2, 0.0, R), (0.2, 0.0, 0.0)).action == HOLD
    assert gate.check((3, -0.2, 0.0, R), (-0.2, 0.0, 0.0)).action == HOLD  # the newer one waits
    assert gate.check((4, 0.0, 0.0, R), (0.0, 0.01, 0.0)).action == ACCEPT
    assert gate.pending is None


def test_gate_far_off_resets_at_once_and_widens_with_the_points_error():
    gate = _gate()
    v = gate.check((1, 0.7, 0.0, R), (0.7, 0.0, 0.0))
    assert v.action == RESET and [p[0] for p in v.restart] == [1]
    assert gate.check((2, 0.7, 0.0, R), (0.7, 0.0, 0.0), sigma_m=0.3).action == ACCEPT
