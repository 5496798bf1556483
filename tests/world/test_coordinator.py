"""The coordinator level of the RPS: views, acknowledgements and retries, link figures, team ball."""

import dataclasses

from kerberos.world.coordinator import Coordinator, CoordinatorConfig
from tests.support.messages import robot_view as view

MS = 1_000_000
SESSION = 9


def test_commands_are_sent_again_until_acknowledged():
    c = Coordinator(CoordinatorConfig(retry_s=0.2), SESSION)
    c.on_view(view(seq=1), 0)
    c.command("stop", 1 * MS)
    first = c.due(1 * MS)
    assert [(r, x.command, x.seq, x.boot) for r, x in first] == [("k1", "stop", 1, 3)]
    assert c.due(100 * MS) == []  # not yet
    assert [x.seq for _, x in c.due(250 * MS)] == [1]  # again
    c.on_view(view(seq=2, acked=1), 300 * MS)
    assert c.due(600 * MS) == [] and c.robots["k1"].outbox.acked == 1
    assert c.snapshot(600 * MS)["game"]["phase"] == "stopped"


def test_a_robot_heard_that_does_not_hear_the_coach_is_named_once_its_command_waited_stuck_s():
    c = Coordinator(CoordinatorConfig(retry_s=0.2, stuck_s=3.0, stale_s=1.0), SESSION)
    c.on_view(view(seq=1), 0)
    c.command("stop", 100 * MS)
    seq = 1
    for t in range(100, 3100, 40):  # views keep coming, none acknowledges
        seq += 1
        c.on_view(view(seq=seq, t_ns=t * MS), t * MS)
        c.due(t * MS)
        assert c.unheard(t * MS) == {}  # not yet 3 s
    assert c.unheard(3100 * MS) == {"k1": 3.0}
    assert c.unheard(4200 * MS) == {}  # no view for over a second: that robot is gone, not deaf
    for t in range(4300, 7300, 40):
        seq += 1
        c.on_view(view(seq=seq, t_ns=t * MS), t * MS)
        assert c.unheard(t * MS) == {}  # heard again: what waited in the gap counts from 4.3 s
    assert c.unheard(7300 * MS) == {"k1": 3.0}
    c.on_view(view(seq=seq + 1, t_ns=7400 * MS, acked=1), 7400 * MS)
    assert c.unheard(9000 * MS) == {} and c.robots["k1"].outbox.ack_delays_s == [7.3]


def test_the_session_starts_over_for_a_robot_whose_command_subscriber_the_link_does_not_know():
    c = Coordinator(CoordinatorConfig(deaf_s=2.0, start_over_every_s=5.0, stale_s=1.0), SESSION)
    seq = 0
    for t in range(0, 2000, 40):
        seq += 1
        c.on_view(view(seq=seq, t_ns=t * MS), t * MS)
        assert c.start_over(t * MS, {"k1": t < 1000}) == []  # known at first, then not, for under 2 s
    for t in range(2000, 3000, 40):
        seq += 1
        c.on_view(view(seq=seq, t_ns=t * MS), t * MS)
        assert c.start_over(t * MS, {"k1": False}) == []
    assert c.start_over(3000 * MS, {"k1": False}) == ["k1"]  # 2 s unknown while views came
    assert c.start_over(5000 * MS, {"k1": False}) == []  # not again within 5 s (and no view for 2 s: gone)
    assert c.report()["k1"]["start_overs"] == 1


def test_the_session_starts_over_for_a_robot_heard_before_and_silent_longer_than_a_lease():
    """After a blackout longer than the link's lease a session kept across it may stay deaf:
    one that hears nothing of a robot for ``silent_s`` starts over, every ``start_over_every_s``,
    until the robot has been silent ``silent_max_s`` (switched off)."""
    c = Coordinator(CoordinatorConfig(silent_s=4.0, silent_max_s=30.0, start_over_every_s=5.0), SESSION)
    for t in range(0, 1000, 40):
        c.on_view(view(seq=t // 40 + 1, t_ns=t * MS), t * MS)
    last = 960
    starts = [t for t in range(1000, 40_000, 100) if c.start_over(t * MS, {"k1": True})]
    assert 4000 <= starts[0] - last < 4100  # silent 4 s (the first tick after)
    assert all(b - a == 5000 for a, b in zip(starts, starts[1:]))  # then every 5 s ...
    assert starts[-1] <= last + 30_000 < starts[-1] + 5000  # ... while silent at most 30 s
    assert c.report()["k1"]["start_overs"] == len(starts)
    c.on_view(view(seq=100, t_ns=40_000 * MS), 40_000 * MS)  # heard again: nothing to do
    assert c.start_over(40_100 * MS, {"k1": True}) == []


def test_a_restarted_robot_gets_the_game_anew_with_its_new_boot():
    c = Coordinator(CoordinatorConfig(), SESSION)
    c.on_view(view(seq=1, boot=3), 0)
    c.command("stop", 0)
    c.on_view(view(seq=2, boot=3, acked=1), 10 * MS)
    c.on_view(view(seq=1, boot=4), 20 * MS)  # a new life: seq counts from 1 again
    again = c.due(30 * MS)
    assert [(x.command, x.seq, x.boot) for _, x in again] == [("stop", 1, 4), ("score", 2, 4)]


def test_late_views_are_not_shown_and_the_link_figures_count_what_is_missing():
    c = Coordinator(CoordinatorConfig(), SESSION)
    for seq in (1, 2, 3, 5, 6, 9, 10):  # 4, 7, 8 lost
        c.on_view(view(seq=seq, t_ns=seq * 40 * MS), seq * 40 * MS + 2 * MS)
    assert not c.on_view(view(seq=2, t_ns=80 * MS), 500 * MS)  # reordered: older than what is shown
    link = c.robots["k1"].link
    assert abs(link.loss() - 0.3) < 1e-9
    r = c.report()["k1"]
    assert r["views"] == 7 and abs(r["view_age_p50_s"] - 0.002) < 1e-6


def test_each_robot_gets_the_freshest_ball_another_robot_sees():
    c = Coordinator(CoordinatorConfig(team_ball_hz=10.0, team_ball_max_age_s=1.0), SESSION)
    c.on_view(view("k1", ball=(1.0, 2.0), age=0.1), 0)
    c.on_view(view("k2", ball=None), 0)
    c.on_view(view("k3", ball=(3.0, -1.0), age=0.5, source="fisheye"), 0)
    balls = dict(c.team_balls(50 * MS))
    assert (balls["k2"].from_robot, balls["k2"].x_m) == ("k1", 1.0)  # k1's is fresher than k3's
    assert balls["k1"].from_robot == "k3" and abs(balls["k1"].age_s - 0.55) < 1e-9
    assert c.team_balls(80 * MS) == []  # 10 Hz
    # a ball k1 only has from the network is not sent on as k1's sighting
    c.on_view(dataclasses.replace(view("k1", seq=2, ball=(1.0, 2.0)), ball_source="network"), 200 * MS)
    assert dict(c.team_balls(200 * MS))["k2"].from_robot == "k3"


def test_the_robots_a_keeper_sees_are_in_the_snapshot():
    c = Coordinator(CoordinatorConfig(), session=9)
    c.on_view(dataclasses.replace(view(), obstacles_xy_m=((-3.0, 0.5), (-1.2, -1.4))), 10 * MS)
    assert c.snapshot(20 * MS)["robots"][0]["obstacles"] == [[-3.0, 0.5], [-1.2, -1.4]]
