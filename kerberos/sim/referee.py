"""What counts as a goal, a save and a shot off target in the simulator.

Rules, with L the field length, r the ball radius, "our goal line" x = -L/2:

1. A shot starts at its launch time t0 and ends at the FIRST of these (checked in this
   order at every update):

   - ``goal``: the whole ball crossed our goal line between the posts under the crossbar:
     centre x < -L/2 - r with |y| < goal_width/2 and z < goal_height (or the physics
     reported 'crossed_goal_line' for our goal during the step);
   - ``wide``: the ball hit the end wall beside our goal, or it is behind our goal line
     (x < -L/2 - r) anywhere else, or it left the field over a wall
     (|y| > W/2 + r or x > L/2 + r);
   - ``cleared``: after a keeper touch or a kick (events 'keeper_touch' or 'kick') the
     ball is back in the field, moving away from our goal (vx > 0) and more than
     ``CLEAR_DISTANCE_M`` = 1.5 m in front of our goal line;
   - ``stopped``: the ball's speed stayed below ``REST_SPEED_MPS`` = 0.05 m/s for
     ``REST_TIME_S`` = 0.3 s;
   - ``timeout``: ``SHOT_TIMEOUT_S`` = 6 s passed.

2. Classification of a finished shot:

   - ``goal`` if it ended as a goal;
   - otherwise, it was ON TARGET when an oracle replay of the same shot with the ball
     physics alone (same static obstacles, no keeper) ends as a goal (``on_target``);
     an on-target shot that did not score is ``saved``, any other is ``off_target``.
     A keeper touch does not make an off-target shot a save.

3. Save rate = saves / (saves + goals); off-target shots do not count. It is undefined
   (None) when there were neither saves nor goals.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

from kerberos.sim.physics import BallEvent, BallState, BoxObstacle, step_ball
from kerberos.sim.shots import Shot
from kerberos.world.field import FieldConfig

CLEAR_DISTANCE_M = 1.5
REST_SPEED_MPS = 0.05
REST_TIME_S = 0.3
SHOT_TIMEOUT_S = 6.0
ORACLE_STEP_S = 0.01
TOUCH_EVENTS = frozenset({"keeper_touch", "kick"})
REASONS = ("goal", "wide", "cleared", "stopped", "timeout")
RESULTS = ("goal", "saved", "off_target")


@dataclass(frozen=True, slots=True)
class ShotOutcome:
    """How one shot ended (``reason``) and what it counts as (``result``)."""

    result: str  # 'goal' | 'saved' | 'off_target'
    reason: str  # 'goal' | 'wide' | 'cleared' | 'stopped' | 'timeout'
    t_ns: int  # when the shot ended
    duration_s: float
    on_target: bool
    keeper_touched: bool
    x_m: float  # ball centre at the end
    y_m: float
    z_m: float


class ShotReferee:
    """Watches one shot from ``t0_ns``; ``update`` returns its outcome once it has ended.

    ``target`` is the oracle's verdict (rule 2); when None it is computed here by
    replaying ``shot`` with ``obstacles`` (static ones: pass the opponents, not the keeper).
    """

    def __init__(self, shot: Shot, t0_ns: int, field: FieldConfig = FieldConfig(),
                 obstacles: Sequence[BoxObstacle] = (), target: bool | None = None,
                 timeout_s: float = SHOT_TIMEOUT_S) -> None:
        self.field = field
        self.t0_ns = t0_ns
        self.timeout_s = timeout_s
        self.on_target = on_target(shot, field, obstacles, timeout_s) if target is None else target
        self.touched = False
        self._slow_since_ns: int | None = None
        self.outcome: ShotOutcome | None = None

    def update(self, t_ns: int, ball: BallState, events: Iterable[BallEvent] = ()) -> ShotOutcome | None:
        """Feed the ball at ``t_ns`` and the events since the last update."""
        if self.outcome is not None:
            return self.outcome
        reason = self._reason(t_ns, ball, list(events))
        if reason is None:
            return None
        if reason == "goal":
            result = "goal"
        else:
            result = "saved" if self.on_target else "off_target"
        self.outcome = ShotOutcome(result, reason, t_ns, (t_ns - self.t0_ns) * 1e-9,
                                   self.on_target, self.touched, ball.x_m, ball.y_m, ball.z_m)
        return self.outcome

    def _reason(self, t_ns: int, ball: BallState, events: list[BallEvent]) -> str | None:
        f = self.field
        r, line = f.ball_radius_m, f.our_goal_line_x_m
        if any(e.kind == "crossed_goal_line" and e.detail == "ours" for e in events):
            return "goal"
        behind = ball.x_m < line - r
        if behind and abs(ball.y_m) < f.half_goal_width_m and ball.z_m < f.goal_height_m:
            return "goal"
        if behind or abs(ball.y_m) > f.half_width_m + r or ball.x_m > f.half_length_m + r:
            return "wide"
        if any(e.kind == "wall" and e.detail == "our_end" for e in events):
            return "wide"
        self.touched = self.touched or any(e.kind in TOUCH_EVENTS for e in events)
        if self.touched and ball.vx_mps > 0 and ball.x_m > line + CLEAR_DISTANCE_M:
            return "cleared"
        if ball.speed_mps() < REST_SPEED_MPS:
            if self._slow_since_ns is None:
                self._slow_since_ns = t_ns
            if (t_ns - self._slow_since_ns) * 1e-9 >= REST_TIME_S:
                return "stopped"
        else:
            self._slow_since_ns = None
        if (t_ns - self.t0_ns) * 1e-9 >= self.timeout_s:
            return "timeout"
        return None


def on_target(shot: Shot, field: FieldConfig = FieldConfig(),
              obstacles: Sequence[BoxObstacle] = (), timeout_s: float = SHOT_TIMEOUT_S) -> bool:
    """Oracle: would the shot score with the ball physics alone (no keeper)?"""
    referee = ShotReferee(shot, 0, field, target=False, timeout_s=timeout_s)
    ball = shot.ball()
    step_ns = round(ORACLE_STEP_S * 1e9)
    t_ns = 0
    while True:
        ball, events = step_ball(ball, ORACLE_STEP_S, field, obstacles)
        t_ns += step_ns
        outcome = referee.update(t_ns, ball, events)
        if outcome is not None:
            return outcome.reason == "goal"


def save_rate(outcomes: Iterable[ShotOutcome]) -> float | None:
    """Saves / (saves + goals), None when there were neither (rule 3)."""
    results = [o.result for o in outcomes]
    saves, goals = results.count("saved"), results.count("goal")
    return None if saves + goals == 0 else saves / (saves + goals)
