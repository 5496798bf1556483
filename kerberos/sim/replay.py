"""Playing one suite shot in a ``SimWorld``: starting it, the dribbler's script, a keeper-less replay.

``start_shot`` puts a suite shot in play on a world: the ball leaves its spot (the shooter
stands behind it), or a dribbler carries it first (``DribbleScript``). ``replay`` plays the
same shot with the ball physics and the shot's robots alone, no keeper: the oracle verdict
"on target" of ``kerberos.sim.referee`` for shots that need more than a launch velocity.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

from kerberos.sim.keeper import SimKeeper
from kerberos.sim.physics import BallEvent, BallState
from kerberos.sim.referee import SHOT_TIMEOUT_S, ShotOutcome, ShotReferee
from kerberos.sim.scene import RobotBox
from kerberos.sim.world import SimWorld
from kerberos.world.field import Color, FieldConfig
from kerberos.world.robot import RobotConfig

PHYSICS_DT_NS = 2_000_000
DRIBBLER_GAP_M = 0.01  # between the ball and the dribbler's front
CONTACT_M = 0.002  # the held ball stops this near the keeper's body: blocked


def _box_distance(x: float, y: float, box) -> float:
    """Horizontal distance from a point to an upright box's footprint (0 inside)."""
    c, s = math.cos(box.theta_rad), math.sin(box.theta_rad)
    dx, dy = x - box.x_m, y - box.y_m
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    ex = max(0.0, abs(lx) - box.length_m / 2)
    ey = max(0.0, abs(ly) - box.width_m / 2)
    return math.hypot(ex, ey)


class DribbleScript:
    """The shooter carries the ball at its front along a straight line, then shoots or pushes on.

    Stepped by the world after each ball step. While it holds the ball, the ball is where
    the dribbler puts it; when the ball would touch the keeper the dribbler stops: the ball
    is stuck between the two (``stuck``). A keeper's kick on a ball it holds but that is not
    stuck wins the ball; on a stuck ball the kick is wasted (``wasted_kicks``): the ball has
    nowhere to go. At the end of a dribble the ball leaves with the shot's velocity.
    """

    def __init__(self, shot, field_cfg: FieldConfig) -> None:
        d = shot.dribble
        self.shot, self.r = shot.shot, field_cfg.ball_radius_m
        self.start = d.start_m
        end = d.to_m if d.push else shot.shot.from_m[:2]
        dx, dy = end[0] - d.start_m[0], end[1] - d.start_m[1]
        self.length_m = math.hypot(dx, dy)
        self.ux, self.uy = dx / self.length_m, dy / self.length_m
        self.speed, self.push = d.speed_mps, d.push
        self.s_m = 0.0
        self.held, self.stuck = True, False
        self.wasted_kicks = 0
        self.stuck_s = 0.0

    def ball(self, moving: bool = True) -> BallState:
        v = self.speed if moving else 0.0
        return BallState(self.start[0] + self.ux * self.s_m, self.start[1] + self.uy * self.s_m, self.r,
                         self.ux * v, self.uy * v, 0.0)

    def dribbler(self) -> RobotBox:
        b = self.ball()
        back = 0.225 + self.r + DRIBBLER_GAP_M
        return RobotBox(b.x_m - self.ux * back, b.y_m - self.uy * back, math.atan2(self.uy, self.ux),
                        marker=Color.MAGENTA)

    def step(self, world: SimWorld, events: list[BallEvent]) -> None:
        if not self.held:
            return
        dt = world.dt_ns * 1e-9
        if any(e.kind == "kick" for e in events):
            if not self.stuck:
                self.held = False  # the keeper won the ball
                return
            self.wasted_kicks += 1
        keeper = next((o for o in world.obstacles() if o.kind == "keeper"), None)
        s_next = min(self.s_m + self.speed * dt, self.length_m)
        self.stuck = False
        if keeper is not None:
            x, y = self.start[0] + self.ux * s_next, self.start[1] + self.uy * s_next
            gap = _box_distance(x, y, keeper) - self.r
            if gap < CONTACT_M:
                self.stuck = True
                s_next = max(0.0, min(self.s_m, s_next + gap - CONTACT_M))  # yields to a keeper pushing back
        self.s_m = s_next
        if self.stuck:
            self.stuck_s += dt
        if not self.push and self.s_m >= self.length_m:
            self.held = False
            world.ball = self.shot.ball()
            return
        world.ball = self.ball(moving=not self.stuck)
        world.shooter = self.dribbler()


def start_shot(world: SimWorld, shot) -> None:
    """Put suite shot ``shot`` in play now (the ball lies on its spot; see ``SimWorld.stage``)."""
    world.extras = tuple(shot.robots)
    if shot.dribble is None:
        world.place_shot(shot.shot)
        return
    script = DribbleScript(shot, world.field)
    world.place_shot(shot.shot)
    world.ball, world.shooter, world.script = script.ball(), script.dribbler(), script


class KeeperlessWorld(SimWorld):
    """A world whose keeper is not there for the ball (the on-target replay)."""

    def obstacles(self):
        return tuple(o for o in super().obstacles() if o.kind != "keeper")


@dataclass
class Replay:
    outcome: ShotOutcome
    touches: set[str] = field(default_factory=set)

    @property
    def goal(self) -> bool:
        return self.outcome.reason == "goal"


def replay(shot, field_cfg: FieldConfig = FieldConfig(), robot: RobotConfig = RobotConfig(),
           opponents: tuple[RobotBox, ...] = (), timeout_s: float = SHOT_TIMEOUT_S) -> Replay:
    """The shot with the ball physics and its robots alone (no keeper), to its end."""
    world = KeeperlessWorld(field_cfg, robot, SimKeeper(robot, field_cfg), 0, PHYSICS_DT_NS, opponents)
    start_shot(world, shot)
    referee = ShotReferee(shot.shot, 0, field_cfg, target=False, timeout_s=timeout_s)
    touches: set[str] = set()
    while True:
        world.advance_to(world.t_ns + PHYSICS_DT_NS)
        events = world.take_events()
        touches.update(e.kind for e in events)
        outcome = referee.update(world.t_ns, world.ball, events)
        if outcome is not None:
            return Replay(outcome, touches)


def keeperless_copy(world: SimWorld) -> KeeperlessWorld:
    """The world as it is now, its keeper taken away (the script and robots carry on)."""
    clone = copy.deepcopy(world, {id(world.board_ticks): []})  # not the hall's boards
    clone.__class__ = KeeperlessWorld
    return clone


def scores_without_keeper(world: SimWorld, until_ns: int) -> bool:
    """Would the ball, from now, score before ``until_ns`` if the keeper were not there?"""
    clone = keeperless_copy(world)
    line, f = world.field.our_goal_line_x_m, world.field
    while clone.t_ns < until_ns:
        clone.advance_to(clone.t_ns + PHYSICS_DT_NS)
        b = clone.ball
        if any(e.kind == "crossed_goal_line" and e.detail == "ours" for e in clone.take_events()):
            return True
        if b.x_m < line - f.ball_radius_m:
            return abs(b.y_m) < f.half_goal_width_m and b.z_m < f.goal_height_m
        if b.speed_mps() < 0.01:
            return False
    return False


def keeperless_path(world: SimWorld, horizon_s: float) -> list[tuple[int, float, float, float]]:
    """(t_ns, x, y, z) of the ball every physics step for ``horizon_s``, the keeper taken away."""
    clone = keeperless_copy(world)
    end = clone.t_ns + int(horizon_s * 1e9)
    path = []
    line = world.field.our_goal_line_x_m - world.field.ball_radius_m
    while clone.t_ns < end:
        clone.advance_to(clone.t_ns + PHYSICS_DT_NS)
        b = clone.ball
        path.append((clone.t_ns, b.x_m, b.y_m, b.z_m))
        if b.x_m < line or b.speed_mps() < 0.01:
            break
    return path
