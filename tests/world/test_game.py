"""The coach's commands on a lossy link: applied once, in order, per session, for this boot only."""

import dataclasses

from kerberos.world.drive import Pose
from kerberos.world.game import MAX_AHEAD, CommandLedger, GameKeeper, obey
from kerberos.world.messages import CoachCommand, Decision, DriveCommand, KickCommand, PanCommand
from kerberos.world.planner import PlannerOutput

BOOT = 77


def cmd(seq, command="start", session=5, boot=BOOT, our=0, their=0):
    return CoachCommand(t_ns=seq, session=session, seq=seq, boot=boot, command=command, our_score=our, their_score=their)


def test_duplicates_and_reordering_apply_each_command_once_in_order():
    ledger = CommandLedger(BOOT)
    arrivals = [cmd(2), cmd(1), cmd(2), cmd(4), cmd(1), cmd(3), cmd(4), cmd(5), cmd(5)]
    applied = [c.seq for a in arrivals for c in ledger.take(a)]
    assert applied == [1, 2, 3, 4, 5]
    assert ledger.applied == 5 and ledger.ignored == 4 and ledger.refused == 0 and ledger.acked(5) == 5


def test_a_replay_and_a_command_for_another_life_of_the_robot_do_nothing():
    ledger = CommandLedger(BOOT)
    assert [c.seq for c in ledger.take(cmd(1, "stop"))] == [1]
    assert ledger.take(cmd(1, "stop")) == []  # the same bytes again: a replay
    assert ledger.take(cmd(1, "stop", boot=BOOT + 1)) == []  # an earlier life's command
    assert ledger.take(cmd(2 + MAX_AHEAD)) == []  # too far ahead to be a real gap
    assert (ledger.applied, ledger.ignored, ledger.refused) == (1, 1, 2)


def test_sessions_are_apart_and_a_new_coach_starts_its_own():
    ledger = CommandLedger(BOOT)
    assert [c.seq for c in ledger.take(cmd(1, session=1))] == [1]
    assert [c.seq for c in ledger.take(cmd(1, session=2))] == [1]  # a restarted coach: a new session
    assert ledger.acked(1) == 1 and ledger.acked(2) == 1 and ledger.acked(3) == 0


def test_the_game_keeper_follows_start_stop_kickoff_and_score():
    g = GameKeeper(BOOT)
    assert g.state(0).phase == "playing"  # a robot that hears no coach plays
    g.on_command(cmd(1, "stop"))
    assert g.state(1).phase == "stopped"
    g.on_command(cmd(3, "kickoff"))  # waits for 2
    assert g.state(2).phase == "stopped"
    g.on_command(cmd(2, "score", our=2, their=1))
    s = g.state(3)
    assert (s.phase, s.our_score, s.their_score, s.acked_seq, s.applied) == ("kickoff", 2, 1, 3, 3)


def _output():
    cause = dict(cause_camera="left", cause_seq=1, cause_t_ns=1)
    d = Decision(t_ns=1, obs_source="stereo", obs_frame_seq=1, situation="close", target_x_m=-4.15, target_y_m=0.6,
                 intercept_t_s=0.4, kick="left", pan_target_rad=-1.5, drive_mode="fast", **cause)
    return PlannerOutput(decision=d, drive=DriveCommand(t_ns=1, target_x_m=-4.15, target_y_m=0.6, target_theta_rad=1.57,
                                                        mode="fast", max_speed_mps=1.8, **cause),
                         pan=PanCommand(t_ns=1, target_rad=-1.5, **cause),
                         kick=KickCommand(t_ns=1, kicker="left", duration_ms=100, **cause))


def test_stopped_means_wheels_to_zero_and_no_kick_and_kickoff_goes_to_base():
    out, base = _output(), Pose(-4.15, 0.0, 1.57)
    assert obey(out, "playing", base, 1.0) is out
    stopped = obey(out, "stopped", base, 1.0)
    assert stopped.drive.mode == "halt" and stopped.kick is None and stopped.decision.kick == "none"
    assert stopped.pan == out.pan  # the head still follows the ball
    kickoff = obey(out, "kickoff", base, 1.0)
    assert (kickoff.drive.mode, kickoff.drive.target_y_m, kickoff.drive.max_speed_mps) == ("position", 0.0, 1.0)
    assert kickoff.kick is None and dataclasses.replace(kickoff.decision).situation == "idle"
