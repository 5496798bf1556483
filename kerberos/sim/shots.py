"""Shots at our goal: the seeded default mix and the scenario file format.

A shot is where the ball starts and the velocity it leaves with; the ball physics
(``kerberos.sim.physics``) does the rest. Scenario files are JSON::

    {"shots": [{"from_m": [x, y, z], "velocity_mps": [vx, vy, vz]}, ...]}

field frame, metres and m/s; ``load_scenario`` takes the already parsed document (or its
text) and raises ``ScenarioError`` naming the bad key or index.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from kerberos.sim.physics import (GRAVITY_MPS2, GROUND_RESTITUTION, GROUND_TANGENTIAL_KEEP,
                                  ROLL_DECEL_MPS2, ROLL_DRAG_PER_S, BallState)
from kerberos.world.field import FieldConfig

# the default mix (opponents shooting at our goal)
SHOT_DISTANCE_M = (1.5, 6.0)  # in front of our goal line
SHOT_MAX_ABS_Y_M = 2.0
ON_TARGET_FRACTION = 0.8
ON_TARGET_MAX_ABS_Y_M = 0.9  # aim point on the goal line
WIDE_ABS_Y_M = (1.2, 1.5)  # clear of the post (1.0 + post 0.05 + ball 0.11)
GROUND_FRACTION = 0.7
GROUND_SPEED_MPS = (2.5, 5.5)
GROUND_ARRIVE_MIN_MPS = 1.0  # a ground shot still rolls this fast at the goal line
LOB_HEIGHT_M = (0.2, 0.9)  # ball centre height passing the goal line
LOB_FLIGHT_S = (0.5, 1.0)  # flight time to the line of a lob flying straight in
LOB_HORIZONTAL_MPS = (2.5, 7.0)  # its horizontal speed is kept inside this
LOB_BOUNCE_FRACTION = 1.0 / 3.0  # of the lobs from far enough, these land once before
LOB_BOUNCE_MIN_DIST_M = 3.0
LOB_FIRST_FLIGHT_S = (0.6, 1.0)  # of a lob that bounces before the goal
MAX_SCENARIO_SPEED_MPS = 20.0
SCENARIO_KEYS = ("from_m", "velocity_mps")
KINDS = ("ground", "lob", "scenario")


class ScenarioError(ValueError):
    """A scenario document that does not follow the format; the message names the spot."""


@dataclass(frozen=True, slots=True)
class Shot:
    """Start point (m) and launch velocity (m/s) of the ball in the field frame."""

    from_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]
    kind: str = "scenario"

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"shot kind must be one of {KINDS}, got {self.kind!r}")

    def ball(self) -> BallState:
        """The ball at the moment of the shot."""
        return BallState(*self.from_m, *self.velocity_mps)


def seeded_shots(n: int, seed: int, field: FieldConfig = FieldConfig()) -> list[Shot]:
    """``n`` shots of the default mix, the same for the same seed and field."""
    rng = np.random.default_rng(seed)
    shots = []
    for _ in range(n):
        x0 = field.our_goal_line_x_m + rng.uniform(*SHOT_DISTANCE_M)
        y0 = rng.uniform(-SHOT_MAX_ABS_Y_M, SHOT_MAX_ABS_Y_M)
        if rng.random() < ON_TARGET_FRACTION:
            y_aim = rng.uniform(-ON_TARGET_MAX_ABS_Y_M, ON_TARGET_MAX_ABS_Y_M)
        else:
            y_aim = rng.choice((-1.0, 1.0)) * rng.uniform(*WIDE_ABS_Y_M)
        dx, dy = field.our_goal_line_x_m - x0, y_aim - y0
        dist = math.hypot(dx, dy)
        ux, uy = dx / dist, dy / dist
        r = field.ball_radius_m
        if rng.random() < GROUND_FRACTION:
            speed = max(rng.uniform(*GROUND_SPEED_MPS), _ground_speed_needed(dist))
            shots.append(Shot((x0, y0, r), (speed * ux, speed * uy, 0.0), "ground"))
            continue
        if dist >= LOB_BOUNCE_MIN_DIST_M and rng.random() < LOB_BOUNCE_FRACTION:
            vh, vz = _bouncing_lob(rng, dist, r)
        else:
            vh, vz = _direct_lob(rng, dist, r)
        shots.append(Shot((x0, y0, r), (vh * ux, vh * uy, vz), "lob"))
    return shots


def _ground_speed_needed(dist_m: float) -> float:
    """Launch speed that still rolls ``GROUND_ARRIVE_MIN_MPS`` after ``dist_m``.

    Takes the rolling resistance at the launch speed for the whole way (an upper bound),
    so the ball arrives at least that fast: v0^2 = v1^2 + 2 (a + k v0) d.
    """
    k, a, v1 = ROLL_DRAG_PER_S, ROLL_DECEL_MPS2, GROUND_ARRIVE_MIN_MPS
    return k * dist_m + math.sqrt((k * dist_m) ** 2 + v1 * v1 + 2 * a * dist_m)


def _direct_lob(rng: np.random.Generator, dist_m: float, r: float) -> tuple[float, float]:
    """(horizontal, vertical) launch speed of a lob passing the line in its first flight.

    After flight time T the ball is ``rise`` above its start: rise = vz T - g T^2 / 2.
    """
    vh = min(max(dist_m / rng.uniform(*LOB_FLIGHT_S), LOB_HORIZONTAL_MPS[0]), LOB_HORIZONTAL_MPS[1])
    flight_s = dist_m / vh
    rise = rng.uniform(*LOB_HEIGHT_M) - r
    return vh, (rise + 0.5 * GRAVITY_MPS2 * flight_s ** 2) / flight_s


def _bouncing_lob(rng: np.random.Generator, dist_m: float, r: float) -> tuple[float, float]:
    """(horizontal, vertical) launch speed of a lob that lands once before the line.

    First flight of T1: vz0 = g T1 / 2. The bounce keeps e of vz and c of the horizontal
    speed; the ball passes the line ``rise`` above the floor contact on the way down,
    tau = (e vz0 + sqrt((e vz0)^2 - 2 g rise)) / g after the bounce, and
    dist = vh (T1 + c tau). The height is drawn below what that bounce can reach.
    """
    e, c, g = GROUND_RESTITUTION, GROUND_TANGENTIAL_KEEP, GRAVITY_MPS2
    first_s = rng.uniform(*LOB_FIRST_FLIGHT_S)
    vz0 = 0.5 * g * first_s
    vz1 = e * vz0
    top = min(LOB_HEIGHT_M[1], r + 0.9 * vz1 * vz1 / (2 * g))
    rise = rng.uniform(LOB_HEIGHT_M[0], top) - r
    tau = (vz1 + math.sqrt(vz1 * vz1 - 2 * g * rise)) / g
    return dist_m / (first_s + c * tau), vz0


def load_scenario(doc: dict[str, Any] | str, field: FieldConfig = FieldConfig()) -> list[Shot]:
    """Validate a scenario document (parsed JSON or its text) and return its shots."""
    if isinstance(doc, str):
        try:
            doc = json.loads(doc)
        except json.JSONDecodeError as exc:
            raise ScenarioError(f"scenario is not valid JSON: {exc}") from exc
    if not isinstance(doc, dict):
        raise ScenarioError("scenario must be a JSON object with the key 'shots'")
    unknown = sorted(set(doc) - {"shots"})
    if unknown:
        raise ScenarioError(f"scenario: unknown key {unknown[0]!r} (allowed: 'shots')")
    if "shots" not in doc:
        raise ScenarioError("scenario: missing key 'shots'")
    entries = doc["shots"]
    if not isinstance(entries, list) or not entries:
        raise ScenarioError("scenario.shots must be a non-empty list")
    return [_load_shot(entry, i, field) for i, entry in enumerate(entries)]


def _load_shot(entry: Any, i: int, field: FieldConfig) -> Shot:
    where = f"shots[{i}]"
    if not isinstance(entry, dict):
        raise ScenarioError(f"{where} must be an object with keys {SCENARIO_KEYS}")
    for key in entry:
        if key not in SCENARIO_KEYS:
            raise ScenarioError(f"{where}: unknown key {key!r} (allowed: {SCENARIO_KEYS})")
    for key in SCENARIO_KEYS:
        if key not in entry:
            raise ScenarioError(f"{where}: missing key {key!r}")
    pos = _vector(entry["from_m"], f"{where}.from_m")
    vel = _vector(entry["velocity_mps"], f"{where}.velocity_mps")
    r = field.ball_radius_m
    if abs(pos[0]) > field.half_length_m - r or abs(pos[1]) > field.half_width_m - r:
        raise ScenarioError(f"{where}.from_m: {list(pos)} puts the ball outside the field "
                            f"(|x| <= {field.half_length_m - r}, |y| <= {field.half_width_m - r})")
    if pos[2] < r:
        raise ScenarioError(f"{where}.from_m: z = {pos[2]} is below the floor (a ball lying "
                            f"on the floor has its centre at z = {r})")
    if math.sqrt(sum(v * v for v in vel)) > MAX_SCENARIO_SPEED_MPS:
        raise ScenarioError(f"{where}.velocity_mps: faster than {MAX_SCENARIO_SPEED_MPS} m/s")
    return Shot(pos, vel, "scenario")


def _vector(value: Any, where: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        got = f"{len(value)} items" if isinstance(value, list) else type(value).__name__
        raise ScenarioError(f"{where} must be a list of 3 numbers, got {got}")
    out = []
    for j, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
            raise ScenarioError(f"{where}[{j}] must be a finite number, got {item!r}")
        out.append(float(item))
    return (out[0], out[1], out[2])
