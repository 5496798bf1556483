"""The game as a robot plays it: the coach's commands applied once, in order, and obeyed.

The coordinator (seed 5.1.2) "sends start and stop commands" over a wireless link that
drops, duplicates and reorders. A ``CommandLedger`` applies each command exactly once, in the
order of its sequence number within its coach session, and only in the robot process (boot)
it was meant for; ``GameKeeper`` turns applied commands into the game state the planner
obeys (``obey``). A robot that never hears a coach plays.

Error contract: a command for another boot, or too far ahead of what was applied, is refused
(counted); a duplicate or an old one (a replay) is ignored (counted). Nothing here raises.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from dataclasses import dataclass, field

from kerberos.world.drive import Pose
from kerberos.world.messages import CoachCommand, GameState

MAX_AHEAD = 64  # a command more than this far ahead of the applied ones is refused
SESSIONS_KEPT = 16  # coach sessions remembered (a coach restart is a new session)
PHASE_OF = {"start": "playing", "stop": "stopped", "kickoff": "kickoff"}


@dataclass
class _Session:
    applied_seq: int = 0  # every command up to this one is applied
    waiting: dict[int, CoachCommand] = field(default_factory=dict)  # arrived ahead of a missing one


class CommandLedger:
    """Exactly once, in order, per coach session, for this boot only."""

    def __init__(self, boot: int) -> None:
        self.boot = boot
        self._sessions: OrderedDict[int, _Session] = OrderedDict()
        self.applied = self.ignored = self.refused = 0

    def take(self, cmd: CoachCommand) -> list[CoachCommand]:
        """The commands to apply now, in order (maybe none, maybe several that waited)."""
        if cmd.boot != self.boot:
            self.refused += 1  # meant for another life of this robot: a replay
            return []
        s = self._session(cmd.session)
        if cmd.seq <= s.applied_seq or cmd.seq in s.waiting:
            self.ignored += 1  # a retry of the coach, or a replay
            return []
        if cmd.seq > s.applied_seq + MAX_AHEAD:
            self.refused += 1
            return []
        s.waiting[cmd.seq] = cmd
        out = []
        while s.applied_seq + 1 in s.waiting:
            s.applied_seq += 1
            out.append(s.waiting.pop(s.applied_seq))
        self.applied += len(out)
        return out

    def acked(self, session: int) -> int:
        s = self._sessions.get(session)
        return s.applied_seq if s else 0

    def _session(self, session: int) -> _Session:
        s = self._sessions.get(session)
        if s is None:
            s = self._sessions[session] = _Session()
            while len(self._sessions) > SESSIONS_KEPT:
                self._sessions.popitem(last=False)
        self._sessions.move_to_end(session)
        return s


class GameKeeper:
    """The robot's game state, changed only by the coach's applied commands."""

    def __init__(self, boot: int) -> None:
        self.ledger = CommandLedger(boot)
        self.phase = "playing"
        self.our_score = self.their_score = 0
        self.session = 0

    def on_command(self, cmd: CoachCommand) -> bool:
        """Take one command as it arrived; True when it changed anything."""
        applied = self.ledger.take(cmd)
        if cmd.boot == self.ledger.boot:
            self.session = cmd.session
        for c in applied:
            if c.command == "score":
                self.our_score, self.their_score = c.our_score, c.their_score
            else:
                self.phase = PHASE_OF[c.command]
        return bool(applied)

    def state(self, now_ns: int) -> GameState:
        lg = self.ledger
        return GameState(t_ns=now_ns, boot=lg.boot, phase=self.phase, our_score=self.our_score,
                         their_score=self.their_score, coach_session=self.session,
                         acked_seq=lg.acked(self.session), applied=lg.applied, refused=lg.refused)


def obey(out, phase: str, base: Pose, position_speed_mps: float):
    """The planner's output (``PlannerOutput``) as the game allows it.

    ``stopped``: the wheels to zero at once (drive mode ``halt``) and no kick, until start;
    ``kickoff``: to the base position at positioning speed, no kick. The head still follows
    the ball, so the keeper knows where it is when play resumes.
    """
    if phase == "playing":
        return out
    if phase == "stopped":
        drive = dataclasses.replace(out.drive, mode="halt", max_speed_mps=0.0,
                                    target_x_m=out.decision.target_x_m, target_y_m=out.decision.target_y_m)
    else:
        drive = dataclasses.replace(out.drive, mode="position", target_x_m=base.x_m, target_y_m=base.y_m,
                                    target_theta_rad=base.theta_rad, max_speed_mps=position_speed_mps)
    decision = dataclasses.replace(out.decision, situation="idle", kick="none", drive_mode=drive.mode,
                                   target_x_m=drive.target_x_m, target_y_m=drive.target_y_m, intercept_t_s=-1.0)
    return dataclasses.replace(out, drive=drive, kick=None, decision=decision)
