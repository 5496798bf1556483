"""The oracle keeper (issue 8): how many shots a keeper could save, shot by shot.

It is the simulator's, not the stack's: it knows the shot's true future the moment the
shot is taken and drives the simulated keeper's devices directly (``SimKeeper``'s wheel
speeds and kicker valves, applied at once: no sensing, no latency), under the same body:
the motors' speed and acceleration, the floor's grip (wheel slip), the kickers' reach and
the keeper's height. Nothing of it flows into the stack.

Before the shot it stands on its base line where the bisector of the goal's angle at the
true ball meets the line, and follows the ball there while a dribbler carries it. When the
shot is taken it plays candidate plans, each in a copy of the world up to the outcome, and
keeps the first that saves; a shot no plan saves is **unsaveable**. A plan drives along the
keeper's heading (its fastest way, seed 6.1) to a target, braking to stop there or rushing
through it, with or without the kickers (fired the moment the ball is at a plate). The
targets put the body where the ball, played without a keeper, passes through the band the
body can cover: so the bound holds for keepers that defend by moving along the goal, as the
seed's and the project's do.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

from kerberos.sim.keeper import SimKeeper
from kerberos.sim.physics import KICK_PLATE_TOP_M, BallState
from kerberos.sim.referee import REST_SPEED_MPS, SHOT_TIMEOUT_S, ShotOutcome, ShotReferee
from kerberos.sim.replay import PHYSICS_DT_NS, keeperless_path, scores_without_keeper, start_shot
from kerberos.sim.world import SimWorld
from kerberos.world.base_line import BaseLine
from kerberos.world.field import FieldConfig
from kerberos.world.geometry import wrap_angle
from kerberos.world.robot import RobotConfig

HEADING_RAD = math.pi / 2
BRAKE_MPS2 = 2.9  # the stop profile, under the floor's grip (3.2 m/s^2) so that it stops on target
HEADING_GAIN = 4.0
STOP_TOLERANCE_M = 0.004
PATH_HORIZON_S = 4.0
COVER_OFFSETS_M = (-0.1, 0.0, 0.1, 0.2, 0.3)  # targets this much short of the ball's y (towards the keeper)
KICK_PLANS = 4
KICK_MS = 100
PATH_SAMPLE_NS = 40_000_000
EARLY_CHECK_NS = 50_000_000  # the "outcome is certain" replay runs at most this often
AWAY_MPS = 0.1
RANK = {"goal": 0, "off_target": 1, "saved": 2}


@dataclass(frozen=True, slots=True)
class Plan:
    """Drive along the heading to ``target_y_m`` (``brake``: stop there; else rush on); kick or not."""

    target_y_m: float | None  # None: stand still
    brake: bool = True
    kick: bool = False


@dataclass
class OracleShot:
    """What the oracle did with one shot."""

    outcome: ShotOutcome
    plan: Plan
    saveable: bool
    plans_tried: int
    kicks: int = 0
    ball_path: list = field(default_factory=list)
    keeper_path: list = field(default_factory=list)


class OracleKeeper:
    """Drives a ``SimKeeper`` from the truth of a ``SimWorld``; see the module docstring."""

    def __init__(self, field_cfg: FieldConfig, robot: RobotConfig, line: BaseLine, reaction_s: float = 0.0,
                 deflection_blind: bool = False) -> None:
        """``reaction_s``: after the shot the keeper holds still this long before its plan starts
        (0: the bound; more: what a keeper that needs that long to see the shot could save).
        ``deflection_blind``: until the ball meets another robot the keeper knows only the path
        the shot would take without the other robots, and the true one from the touch on (what a
        keeper that cannot foresee a deflection could save)."""
        self.field, self.robot, self.line = field_cfg, robot, line
        self.reaction_ns = int(round(reaction_s * 1e9))
        self.deflection_blind = deflection_blind

    def start_pose(self, ball_xy_m: tuple[float, float]) -> tuple[float, float, float]:
        y = self.line.bisector_y(*ball_xy_m, self.field.half_goal_width_m)
        return self.line.x_at(y), y, HEADING_RAD

    # --- devices ------------------------------------------------------------------------

    def drive(self, world: SimWorld, target_y_m: float | None, brake: bool = True) -> None:
        """Wheel speeds for one physics step towards ``target_y_m`` along the heading."""
        k = world.keeper
        _, y, th = k.pose()
        v = 0.0
        if target_y_m is not None:
            along = (target_y_m - y) * math.sin(th)
            top = self.robot.max_wheel_speed_mps
            if not brake:
                v = math.copysign(top, along)
            elif abs(along) > STOP_TOLERANCE_M:
                v = math.copysign(min(top, math.sqrt(2.0 * BRAKE_MPS2 * abs(along))), along)
        w = HEADING_GAIN * wrap_angle(HEADING_RAD - th) * self.robot.wheel_base_m / 2.0
        k.set_wheel_speeds(v - w, v + w, world.t_ns)

    def kick(self, world: SimWorld) -> bool:
        """Fire the plate the ball is at, if it is coming at it; True when a kick was fired."""
        k, b, r = world.keeper, world.ball, self.robot
        x, y, th = k.pose()
        c, s = math.cos(th), math.sin(th)
        dx, dy = b.x_m - x, b.y_m - y
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        lvy = -s * b.vx_mps + c * b.vy_mps
        gap = -r.body_width_m / 2 - ly
        plate_half = r.body_length_m / 4 + 0.5 * self.field.ball_radius_m
        near = min((0, 1), key=lambda i: abs(lx - r.kicker_offsets_m[i]))
        if not (0.0 <= gap <= r.kicker_zone_m and abs(lx - r.kicker_offsets_m[near]) <= plate_half
                and b.z_m - self.field.ball_radius_m <= KICK_PLATE_TOP_M and lvy > 0.0):
            return False
        return k.fire(1 << near, KICK_MS, world.t_ns)

    # --- the shot -------------------------------------------------------------------------

    def plans(self, world: SimWorld) -> list[Plan]:
        """The plans worth trying, from where the ball would go without a keeper.

        Targets put the body's centre at, and up to ``COVER_OFFSETS_M`` short of (or a little
        past), the ball's y where it passes through the band the body covers: at its entry,
        a third, two thirds and its exit; the shortest travel first. Each is tried braking,
        the nearest ``KICK_PLANS`` with the kickers too, the nearest two also rushed through.
        """
        kx, ky, _ = world.keeper.pose()
        r, half = self.field.ball_radius_m, self.robot.body_width_m / 2
        band = [p for p in keeperless_path(world, PATH_HORIZON_S)
                if abs(p[1] - kx) <= half + r and p[3] <= self.robot.body_height_m + r]
        plans = [Plan(None)]
        if not band:
            return plans
        targets: set[float] = set()
        for _, _, by, _ in (band[round(f * (len(band) - 1))] for f in (0.0, 1 / 3, 2 / 3, 1.0)):
            toward = 1.0 if ky >= by else -1.0
            targets.update(round(by + toward * off, 2) for off in COVER_OFFSETS_M)
        near = sorted(targets, key=lambda y: abs(y - ky))
        plans += [Plan(y) for y in near]
        plans += [Plan(y, kick=True) for y in near[:KICK_PLANS]]
        plans += [Plan(y + math.copysign(2.0, y - ky), brake=False) for y in near[:2]]
        return plans

    def run_plan(self, world: SimWorld, referee: ShotReferee, plan: Plan,
                 record: bool = False, until_touch: bool = False) -> OracleShot:
        """Play ``plan`` on ``world`` (mutated) until the referee (or certainty) ends the shot;
        ``until_touch``: or until the ball meets another robot (then the outcome is None)."""
        shot = OracleShot(None, plan, False, 0)  # type: ignore[arg-type]
        next_check = 0
        start_ns = world.t_ns + self.reaction_ns
        while shot.outcome is None:
            acting = world.t_ns >= start_ns
            self.drive(world, plan.target_y_m if acting else None, plan.brake)
            if acting and plan.kick and self.kick(world):
                shot.kicks += 1
            world.advance_to(world.t_ns + PHYSICS_DT_NS)
            events = world.take_events()
            if until_touch and any(e.kind == "opponent_touch" for e in events):
                shot.outcome = referee.update(world.t_ns, world.ball, events)
                return shot
            if record and (not shot.ball_path or world.t_ns - shot.ball_path[-1][0] >= PATH_SAMPLE_NS):
                b, (kx, ky, _) = world.ball, world.keeper.pose()
                shot.ball_path.append((world.t_ns, b.x_m, b.y_m, b.z_m))
                shot.keeper_path.append((world.t_ns, kx, ky))
            shot.outcome = referee.update(world.t_ns, world.ball, events)
            if shot.outcome is None and world.t_ns >= next_check and settled(world, referee):
                shot.outcome = cleared(world, referee)
                next_check = world.t_ns + EARLY_CHECK_NS
        return shot

    def play(self, world: SimWorld, shot, on_target: bool, timeout_s: float = SHOT_TIMEOUT_S) -> OracleShot:
        """The whole suite shot ``shot`` on ``world``, whose ball lies staged on its spot.

        While a dribbler carries the ball the oracle knows only where it is: it either follows
        it on the bisector or stands where it is; both are played (on copies of the world,
        which stays as it was before the shot) and the better kept.
        """
        referee = ShotReferee(shot.shot, world.t_ns, self.field, target=on_target, timeout_s=timeout_s)
        start_shot(world, shot)
        if world.script is None or world.script.push:
            return self._shot(world, referee)
        best = None
        for follow in (True, False):
            fork, ref = copy.deepcopy(world, {id(world.board_ticks): []}), copy.deepcopy(referee)
            done = self._dribble(fork, ref, follow) or self._shot(fork, ref)
            if best is None or RANK[done.outcome.result] > RANK[best.outcome.result]:
                best = done
        return best

    def _dribble(self, world: SimWorld, referee: ShotReferee, follow: bool) -> OracleShot | None:
        """Until the dribbler shoots: on the bisector of the ball (``follow``) or standing."""
        script = world.script
        while script.held:
            b = world.ball
            y = self.line.bisector_y(b.x_m, b.y_m, self.field.half_goal_width_m) if follow else None
            self.drive(world, y)
            world.advance_to(world.t_ns + PHYSICS_DT_NS)
            if referee.update(world.t_ns, world.ball, world.take_events()) is not None:
                return OracleShot(referee.outcome, Plan(None), referee.outcome.result == "saved", 0)
        return None

    def _shot(self, world: SimWorld, referee: ShotReferee) -> OracleShot:
        """The shot has been taken: try the plans in copies, play the first that saves."""
        if self.deflection_blind and (world.opponents or world.extras):
            return self._blind_shot(world, referee)
        plan, tried = self._choose(world, referee)
        final = self.run_plan(world, referee, plan, record=True)
        final.plans_tried, final.saveable = tried, final.outcome.result == "saved"
        return final

    def _choose(self, world: SimWorld, referee: ShotReferee) -> tuple[Plan, int]:
        """The first plan that does not let the shot in (played on copies), and how many were tried."""
        plans = self.plans(world)
        memo = {id(world.board_ticks): []}
        for i, plan in enumerate(plans):
            fork, ref = copy.deepcopy(world, dict(memo)), copy.deepcopy(referee)
            result = self.run_plan(fork, ref, plan)
            if result.outcome.result != "goal" or i == len(plans) - 1:
                break
        return plan, i + 1

    def _blind_shot(self, world: SimWorld, referee: ShotReferee) -> OracleShot:
        """Plan on the path without the other robots; from the ball's first touch of one, anew."""
        blind = copy.deepcopy(world, {id(world.board_ticks): []})
        blind.opponents, blind.extras = (), ()
        plan, tried = self._choose(blind, copy.deepcopy(referee))
        before = self.run_plan(world, referee, plan, until_touch=True)
        if before.outcome is not None:  # the ball met no robot (or not before the shot was over)
            before.plans_tried, before.saveable = tried, before.outcome.result == "saved"
            return before
        plan, more = self._choose(world, referee)
        final = self.run_plan(world, referee, plan, record=True)
        final.plans_tried, final.saveable = tried + more, final.outcome.result == "saved"
        final.kicks += before.kicks
        return final


def settled(world: SimWorld, referee: ShotReferee) -> bool:
    """Time to ask whether the shot is over: after a keeper touch the ball moves away from our
    goal, or the ball has come to rest (and no dribbler holds it)."""
    b, script = world.ball, world.script
    if script is not None and script.held:
        return False
    return (referee.touched and b.vx_mps > AWAY_MPS) or b.speed_mps() < REST_SPEED_MPS


def cleared(world: SimWorld, referee: ShotReferee) -> ShotOutcome | None:
    """The outcome once it is certain: the ball will not score even without a keeper.

    The referee waits for a cleared ball to be 1.5 m out and for a ball at rest to stay so
    for 0.3 s; a bench need not. The outcome is called "cleared" or "stopped" as the referee
    would have.
    """
    until = referee.t0_ns + int(referee.timeout_s * 1e9)
    if scores_without_keeper(world, until):
        return None
    b: BallState = world.ball
    result = "saved" if referee.on_target else "off_target"
    reason = "stopped" if b.speed_mps() < REST_SPEED_MPS else "cleared"
    referee.outcome = ShotOutcome(result, reason, world.t_ns, (world.t_ns - referee.t0_ns) * 1e-9,
                                  referee.on_target, referee.touched, b.x_m, b.y_m, b.z_m)
    return referee.outcome


def oracle_world(field_cfg: FieldConfig, robot: RobotConfig, oracle: OracleKeeper, shot,
                 opponents=(), t0_ns: int = 0, physics_dt_ns: int = PHYSICS_DT_NS) -> SimWorld:
    """A world of the oracle's own for one shot: the ball staged, the keeper on its start pose."""
    keeper = SimKeeper(robot, field_cfg, oracle.start_pose(shot.spot_m), t0_ns)
    world = SimWorld(field_cfg, robot, keeper, t0_ns, physics_dt_ns, tuple(opponents))
    world.stage(shot.spot_m, shot.heading_rad, shot.robots)
    return world
