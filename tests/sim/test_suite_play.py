"""The saves bench's staging figures: sign changes, and when the stack has the placed ball."""

import dataclasses

from kerberos.sim.suite_play import SignWatch, on_placed_ball
from tests.world.test_planner import ws

PLACED_NS = 10_000_000_000


def _state(t_s: float, moving: bool, track_age_s: float, valid: bool = True):
    state = ws(t_ns=int(t_s * 1e9), ball=(1.0, 0.5) if valid else None, moving=moving)
    return dataclasses.replace(state, ball_track_age_s=track_age_s)


def test_the_last_shots_moving_ball_is_not_the_placed_one():
    # after the placing, still on the track of the shot before (begun 0.9 s before the placing)
    assert not on_placed_ball(_state(10.1, True, 1.0), PLACED_NS)


def test_a_still_ball_or_a_track_begun_after_the_placing_is():
    assert on_placed_ball(_state(10.1, False, 1.0), PLACED_NS)  # the stack sees it lie still
    assert on_placed_ball(_state(10.2, True, 0.15), PLACED_NS)  # moving, but on a new track


def test_nothing_before_the_placing_or_without_a_ball():
    assert not on_placed_ball(_state(9.98, False, 0.0), PLACED_NS)
    assert not on_placed_ball(_state(10.1, False, 0.0, valid=False), PLACED_NS)


def test_sign_changes_within_a_second_and_the_dead_band():
    w = SignWatch(0.04)
    for t_s, v in ((0.0, 0.1), (0.1, 0.03), (0.2, -0.1), (0.3, 0.1), (1.5, -0.1)):
        w.add(int(t_s * 1e9), v)
    assert w.changes == [int(0.2e9), int(0.3e9), int(1.5e9)]  # 0.03 is inside the band: no sign
    assert w.most_in_a_second() == 2
