"""The saves suite (issue 8): a fixed, seeded set of shots at our goal in classes.

Each class has its own random stream (seeded from the suite seed and the class), so the
first ``k`` shots of a class are the same whatever the suite's size: ``stratified`` takes
the same share of every class. A ``SuiteShot`` is a ``Shot`` (where and how the ball
leaves) with what else the class needs: robots standing for this shot only (a deflector),
and a dribble before the shot (the shooter carries the ball at its front, then shoots, or
pushes it on into the goal: the seed's 7.1 "player trying to push the ball behind the goal
keeper").

Classes (field frame; our goal line at x = -L/2, distances in front of it):

| class | what |
|---|---|
| ground_slow | ground shots from 2.5-5.5 m arriving at 0.8-2 m/s |
| ground_fast | ground shots from 3-6 m arriving at 3.5-6 m/s |
| wing | ground shots from the wings (|y| 1.4-2.2 m, 0.6-3 m out), near and far post |
| close | ground shots from 1-2.2 m arriving at 2.5-5 m/s |
| lob_under | lobs meeting the keeper's front 0.25-0.55 m high (centre): under its height |
| lob_over | lobs over the keeper's height (> 0.72 m at its base line) dropping under the bar |
| deflected | shots off a robot standing 1-2.2 m out |
| dribbler | a robot dribbles from 2.6-3.4 m and shoots from 1.2-2 m, or pushes the ball into the goal |
| roller | balls rolling slowly (0.15-0.8 m/s at the line) into the goal area from 0.8-2.5 m |
| penalty | from the spot 3 m out: ground shots and chips |
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kerberos.sim.physics import GRAVITY_MPS2, ROLL_DECEL_MPS2, ROLL_DRAG_PER_S
from kerberos.sim.replay import replay
from kerberos.sim.scene import RobotBox
from kerberos.sim.shots import Shot, _bouncing_lob
from kerberos.world.field import Color, FieldConfig

CLASSES = ("ground_slow", "ground_fast", "wing", "close", "lob_under", "lob_over", "deflected",
           "dribbler", "roller", "penalty")
PER_CLASS = 30
PENALTY_SPOT_M = 3.0  # in front of our goal line, on the centre line
AIM_ABS_Y_M = 0.85  # aim points on the goal line: inside the posts (1.0 - post - ball ~ 0.84)
LOB_MAX_AT_LINE_M = 1.0 - 0.05 - 0.11 - 0.01  # the bar's underside, less the post radius and the ball
KEEPER_TOP_M = 0.55 + 0.11 + 0.06  # a lob_over is this high (centre) where it passes the base line
KEEPER_HALF_DEPTH_M = 0.225
LOB_UNDER_MAX_M = 0.55  # a lob_under's centre is at most this high at the keeper's front: it meets the face
BASE_LINE_DIST_M = 0.35
PUSH_FRACTION = 1.0 / 3.0  # of the dribbler class: pushes, no shot
OFF_TARGET_KEEP = 0.1  # deflected: a drawn shot that misses the goal is kept this often
DRAW_LIMIT = 400
_BEHIND_GOAL_X_M = FieldConfig().our_goal_line_x_m - 1.0
IN_MARGIN_M = 0.03  # a ground shot's arrival speed is where the whole ball is this far past the line


@dataclass(frozen=True, slots=True)
class Dribble:
    """The shooter carries the ball at its front from ``start_m`` to the shot's spot at ``speed_mps``.

    ``push``: there is no shot; the shooter pushes the ball on towards ``to_m`` (inside the goal).
    """

    start_m: tuple[float, float]
    speed_mps: float
    push: bool = False
    to_m: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True, slots=True)
class SuiteShot:
    index: int  # in the whole suite
    cls: str
    shot: Shot
    robots: tuple[RobotBox, ...] = ()  # standing for this shot only
    dribble: Dribble | None = None

    @property
    def spot_m(self) -> tuple[float, float]:
        """Where the ball lies before anything moves."""
        return self.dribble.start_m if self.dribble else self.shot.from_m[:2]

    @property
    def heading_rad(self) -> float:
        """Which way the shooter faces before anything moves."""
        if self.dribble:
            end = self.dribble.to_m if self.dribble.push else self.shot.from_m[:2]
            sx, sy = self.dribble.start_m
            return math.atan2(end[1] - sy, end[0] - sx)
        vx, vy, _ = self.shot.velocity_mps
        return math.atan2(vy, vx)


def build_suite(seed: int, field: FieldConfig = FieldConfig(), per_class: int = PER_CLASS) -> list[SuiteShot]:
    """The whole suite: ``per_class`` shots of every class, class by class."""
    suite: list[SuiteShot] = []
    for k, cls in enumerate(CLASSES):
        rng = np.random.default_rng([seed, k])
        for _ in range(per_class):
            shot, robots, dribble = _DRAW[cls](rng, field)
            suite.append(SuiteShot(len(suite), cls, shot, robots, dribble))
    return suite


def stratified(suite: list[SuiteShot], n: int | None) -> list[SuiteShot]:
    """``n`` shots of the suite with every class in the same share (the first ones of each)."""
    if n is None or n >= len(suite):
        return list(suite)
    by_class = {c: [s for s in suite if s.cls == c] for c in CLASSES}
    take = {c: n // len(CLASSES) for c in CLASSES}
    for c in CLASSES[:n % len(CLASSES)]:
        take[c] += 1
    chosen = [s for c in CLASSES for s in by_class[c][:take[c]]]
    return sorted(chosen, key=lambda s: s.index)


def play_order(shots: list[SuiteShot]) -> list[SuiteShot]:
    """The order a bench plays shots in: class by class, each class from its spot furthest right
    to its furthest left, so that the keeper has the least way to go between two shots (the
    staging between shots costs the bench most of its time). The same for every keeper."""
    rank = {c: i for i, c in enumerate(CLASSES)}
    return sorted(shots, key=lambda s: (rank.get(s.cls, len(rank)), _spot_angle(s), s.index))


def _spot_angle(shot: SuiteShot) -> float:
    x, y = shot.spot_m
    return math.atan2(y, x - _BEHIND_GOAL_X_M)  # seen from a point behind our goal (the seed's far rule)


# --- drawing shots ------------------------------------------------------------------------

def launch_speed(arrive_mps: float, dist_m: float) -> float:
    """Launch speed of a ball that still rolls ``arrive_mps`` after ``dist_m`` (rolling resistance)."""
    a, k = ROLL_DECEL_MPS2, ROLL_DRAG_PER_S

    def rolled(v0: float) -> float:  # distance from v0 down to arrive_mps under dv/dt = -(a + k v)
        return (v0 - arrive_mps) / k - a / k ** 2 * math.log((a + k * v0) / (a + k * arrive_mps))

    lo, hi = arrive_mps, 40.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rolled(mid) < dist_m else (lo, mid)
    return 0.5 * (lo + hi)


def _ground(field: FieldConfig, x0: float, y0: float, y_aim: float, arrive_mps: float) -> Shot:
    """A ground shot aimed at ``y_aim`` on the goal line, still rolling ``arrive_mps`` once it is in."""
    dx, dy = field.our_goal_line_x_m - x0, y_aim - y0
    dist = math.hypot(dx, dy)
    v = launch_speed(arrive_mps, dist * (1.0 + (field.ball_radius_m + IN_MARGIN_M) / -dx))
    return Shot((x0, y0, field.ball_radius_m), (v * dx / dist, v * dy / dist, 0.0), "ground")


def _lob_to(field: FieldConfig, x0: float, y0: float, y_aim: float, height_m: float, flight_s: float,
            at_x_m: float | None = None) -> Shot:
    """A lob aimed at ``y_aim`` on the goal line, reaching it after ``flight_s``, whose centre
    is ``height_m`` high where it passes x = ``at_x_m`` (default: the goal line)."""
    line = field.our_goal_line_x_m
    dx, dy = line - x0, y_aim - y0
    dist, r = math.hypot(dx, dy), field.ball_radius_m
    vh = dist / flight_s
    t_at = flight_s * (x0 - (line if at_x_m is None else at_x_m)) / (x0 - line)
    vz = (height_m - r + 0.5 * GRAVITY_MPS2 * t_at ** 2) / t_at
    return Shot((x0, y0, r), (vh * dx / dist, vh * dy / dist, vz), "lob")


def _height_at(shot: Shot, x_m: float) -> float:
    """Centre height of a lob's first flight where it passes x = ``x_m``."""
    (x0, _, z0), (vx, _, vz) = shot.from_m, shot.velocity_mps
    t = (x_m - x0) / vx
    return z0 + vz * t - 0.5 * GRAVITY_MPS2 * t * t


def _aim(rng) -> float:
    return float(rng.uniform(-AIM_ABS_Y_M, AIM_ABS_Y_M))


def _draw_ground_slow(rng, f):
    x0 = f.our_goal_line_x_m + rng.uniform(2.5, 5.5)
    return _ground(f, x0, rng.uniform(-1.5, 1.5), _aim(rng), rng.uniform(0.8, 2.0)), (), None


def _draw_ground_fast(rng, f):
    x0 = f.our_goal_line_x_m + rng.uniform(3.0, 6.0)
    return _ground(f, x0, rng.uniform(-1.5, 1.5), _aim(rng), rng.uniform(3.5, 6.0)), (), None


def _draw_wing(rng, f):
    side = float(rng.choice((-1.0, 1.0)))
    x0, y0 = f.our_goal_line_x_m + rng.uniform(0.6, 3.0), side * rng.uniform(1.4, 2.2)
    aim = side * rng.uniform(0.5, AIM_ABS_Y_M) if rng.random() < 0.5 else -side * rng.uniform(0.0, AIM_ABS_Y_M)
    return _ground(f, x0, y0, aim, rng.uniform(2.0, 5.0)), (), None


def _draw_close(rng, f):
    x0 = f.our_goal_line_x_m + rng.uniform(1.0, 2.2)
    return _ground(f, x0, rng.uniform(-1.0, 1.0), _aim(rng), rng.uniform(2.5, 5.0)), (), None


def _draw_lob_under(rng, f):
    """Lobs that pass the keeper's base line low enough to meet its body (1/3 bounce first)."""
    line = f.our_goal_line_x_m
    front_x = line + BASE_LINE_DIST_M + KEEPER_HALF_DEPTH_M  # where it meets the keeper first
    for _ in range(DRAW_LIMIT):
        d = rng.uniform(1.8, 5.0)
        x0, y0, aim = line + d, rng.uniform(-1.5, 1.5), _aim(rng)
        if d >= 3.0 and rng.random() < 1.0 / 3.0:
            dist = math.hypot(line - x0, aim - y0)
            vh, vz = _bouncing_lob(rng, dist, f.ball_radius_m)
            ux, uy = (line - x0) / dist, (aim - y0) / dist
            return Shot((x0, y0, f.ball_radius_m), (vh * ux, vh * uy, vz), "lob"), (), None
        flight = float(np.clip(d / rng.uniform(2.5, 6.0), 0.45, 0.9))
        shot = _lob_to(f, x0, y0, aim, rng.uniform(0.25, LOB_UNDER_MAX_M), flight, at_x_m=front_x)
        if f.ball_radius_m < _height_at(shot, line) < LOB_MAX_AT_LINE_M:
            return shot, (), None
    raise AssertionError("no low lob found")


def _draw_lob_over(rng, f):
    """Lobs over the keeper's height where they pass its base line, dropping under the bar."""
    line = f.our_goal_line_x_m
    base_x = line + BASE_LINE_DIST_M
    for _ in range(DRAW_LIMIT):
        x0 = line + rng.uniform(2.0, 5.5)
        shot = _lob_to(f, x0, rng.uniform(-1.5, 1.5), _aim(rng), rng.uniform(0.45, LOB_MAX_AT_LINE_M),
                       rng.uniform(0.55, 1.1))
        if _height_at(shot, base_x) > KEEPER_TOP_M:
            return shot, (), None
    raise AssertionError("no lob over the keeper found")


def _draw_deflected(rng, f):
    """A shot at the goal clipping a robot that stands in its path; the physics says where it goes."""
    line = f.our_goal_line_x_m
    for _ in range(DRAW_LIMIT):
        x0, y0 = line + rng.uniform(3.0, 5.5), rng.uniform(-1.8, 1.8)
        aim = _aim(rng)
        dx, dy = line - x0, aim - y0
        dist = math.hypot(dx, dy)
        ux, uy = dx / dist, dy / dist
        along = (x0 - line - rng.uniform(1.0, 2.2)) / -ux  # the robot stands 1-2.2 m out
        side = rng.choice((-1.0, 1.0)) * rng.uniform(0.25, 0.42)  # clips a side or a corner
        robot = RobotBox(float(x0 + ux * along - uy * side), float(y0 + uy * along + ux * side),
                         float(rng.uniform(-math.pi, math.pi)), marker=Color.CYAN)
        shot = _ground(f, x0, y0, aim, rng.uniform(3.0, 6.0))
        result = replay(SuiteShot(0, "deflected", shot, (robot,)), f)
        if "opponent_touch" in result.touches and (result.goal or rng.random() < OFF_TARGET_KEEP):
            return shot, (robot,), None
    raise AssertionError("no deflected shot found")


def _draw_dribbler(rng, f):
    line, r = f.our_goal_line_x_m, f.ball_radius_m
    if rng.random() < PUSH_FRACTION:
        start = (float(line + rng.uniform(1.8, 3.0)), float(rng.uniform(-1.2, 1.2)))
        side = float(rng.choice((-1.0, 1.0)))
        to = (line - 0.3, side * float(rng.uniform(0.3, 0.8)))
        shot = Shot((start[0], start[1], r), (0.0, 0.0, 0.0), "ground")
        return shot, (), Dribble(start, float(rng.uniform(0.8, 1.2)), push=True, to_m=to)
    start = (float(line + rng.uniform(2.6, 3.4)), float(rng.uniform(-1.2, 1.2)))
    x1, y1 = line + rng.uniform(1.2, 2.0), rng.uniform(-0.8, 0.8)
    shot = _ground(f, x1, y1, _aim(rng), rng.uniform(2.5, 5.0))
    return shot, (), Dribble(start, float(rng.uniform(1.0, 1.5)))


def _draw_roller(rng, f):
    x0 = f.our_goal_line_x_m + rng.uniform(0.8, 2.5)
    return _ground(f, x0, rng.uniform(-1.2, 1.2), _aim(rng), rng.uniform(0.15, 0.8)), (), None


def _draw_penalty(rng, f):
    x0 = f.our_goal_line_x_m + PENALTY_SPOT_M
    aim = float(rng.choice((-1.0, 1.0)) * rng.uniform(0.3, AIM_ABS_Y_M + 0.05))
    if rng.random() < 0.7:
        return _ground(f, x0, 0.0, aim, rng.uniform(3.5, 6.0)), (), None
    return _lob_to(f, x0, 0.0, aim, rng.uniform(0.3, 0.85), rng.uniform(0.5, 0.8)), (), None


_DRAW = {"ground_slow": _draw_ground_slow, "ground_fast": _draw_ground_fast, "wing": _draw_wing,
         "close": _draw_close, "lob_under": _draw_lob_under, "lob_over": _draw_lob_over,
         "deflected": _draw_deflected, "dribbler": _draw_dribbler, "roller": _draw_roller,
         "penalty": _draw_penalty}
