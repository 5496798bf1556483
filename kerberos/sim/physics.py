"""The ball in the simulated hall: flight, bounces, rolling, border, goals and robot bodies.

Pure: ``step_ball`` is handed the time step ``dt_s`` and returns the new state with the
events of that step; nothing here reads a clock. Field frame as in
``kerberos.world.geometry`` (metres, origin centre spot, x towards the opponents, z up);
the ball state is its centre, so a ball lying on the floor has ``z_m == ball_radius_m``.

Model (constants below), applied at both ends of the field alike:

- flight under gravity (lobs); no drag, no spin;
- a ground impact keeps ``GROUND_RESTITUTION`` of the vertical and
  ``GROUND_TANGENTIAL_KEEP`` of the horizontal speed; an impact that would bounce slower
  than ``SETTLE_VZ_MPS`` ends in rolling;
- rolling decelerates by ``ROLL_DECEL_MPS2 + ROLL_DRAG_PER_S * speed``;
- border walls ``border_height_m`` high on the side lines and on the end lines beside
  the goal mouths; a ball whose centre is above the wall meets only its top edge, a
  higher ball flies over and leaves the field;
- goals: posts (vertical cylinders of ``post_radius_m`` at the mouth corners), the
  crossbar (horizontal cylinder at ``goal_height_m``) and the net (back at depth
  ``goal_depth_m``, sides, roof) that swallows most of the energy;
- bodies (``BoxObstacle``): upright boxes standing on the floor, possibly moving; the ball
  reflects off a box relative to the velocity of the touched point.

Events of a step are ``BallEvent``\\ s of kind 'ground_bounce', 'wall' (detail 'our_end',
'their_end', 'left', 'right'), 'post', 'bar', 'net', 'crossed_goal_line' (detail 'ours' or
'theirs': the whole ball passed the goal line between the posts under the bar),
'keeper_touch' and 'opponent_touch'. Whoever applies ``apply_kick`` adds a 'kick' event.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from kerberos.world.field import FieldConfig
from kerberos.world.robot import RobotConfig

GRAVITY_MPS2 = 9.81
GROUND_RESTITUTION = 0.6
GROUND_TANGENTIAL_KEEP = 0.8
SETTLE_VZ_MPS = 0.25
ROLL_DECEL_MPS2 = 0.4
ROLL_DRAG_PER_S = 0.05
WALL_RESTITUTION = 0.6
WALL_TANGENTIAL_KEEP = 0.9
POST_RESTITUTION = 0.6
NET_RESTITUTION = 0.1  # the net catches the ball
NET_TANGENTIAL_KEEP = 0.3
BODY_RESTITUTION = 0.4  # keeper and opponent bodies
BODY_TANGENTIAL_KEEP = 0.8
MAX_SUBSTEP_S = 0.002
MAX_MOVE_PER_SUBSTEP_M = 0.01  # well under post radius + ball radius: no tunnelling
KICK_MIN_SPEED_MPS = 3.0  # power 0 (tank nearly empty)
KICK_MAX_SPEED_MPS = 5.0  # power 1 (full tank)
KICK_PLATE_TOP_M = 0.20  # the kickers sit in the lowest layer (seed 2.3.1)
_GROUND_EPS_M = 1e-4


@dataclass(frozen=True, slots=True)
class BallState:
    """Ball centre (m) and velocity (m/s) in the field frame."""

    x_m: float
    y_m: float
    z_m: float
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    vz_mps: float = 0.0

    def position(self) -> np.ndarray:
        """Centre, shape (3,), metres."""
        return np.array([self.x_m, self.y_m, self.z_m])

    def velocity(self) -> np.ndarray:
        """Velocity, shape (3,), m/s."""
        return np.array([self.vx_mps, self.vy_mps, self.vz_mps])

    def speed_mps(self) -> float:
        return math.sqrt(self.vx_mps ** 2 + self.vy_mps ** 2 + self.vz_mps ** 2)


@dataclass(frozen=True, slots=True)
class BoxObstacle:
    """An upright box on the floor: a robot body. Pose and velocity in the field frame."""

    x_m: float
    y_m: float
    theta_rad: float = 0.0
    length_m: float = 0.45  # along the box's own x
    width_m: float = 0.45
    height_m: float = 0.55
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    omega_radps: float = 0.0
    kind: str = "opponent"  # 'keeper' or 'opponent'


@dataclass(frozen=True, slots=True)
class BallEvent:
    """Something the ball hit during a step; ``speed_mps`` is the normal impact speed."""

    kind: str
    detail: str
    x_m: float
    y_m: float
    z_m: float
    speed_mps: float = 0.0


class _Ball:
    """Mutable working copy used inside one ``step_ball`` call (floats beat numpy at 3-D)."""

    __slots__ = ("x", "y", "z", "vx", "vy", "vz")

    def __init__(self, s: BallState) -> None:
        self.x, self.y, self.z = s.x_m, s.y_m, s.z_m
        self.vx, self.vy, self.vz = s.vx_mps, s.vy_mps, s.vz_mps

    def frozen(self) -> BallState:
        return BallState(self.x, self.y, self.z, self.vx, self.vy, self.vz)


def step_ball(state: BallState, dt_s: float, field: FieldConfig,
              obstacles: Sequence[BoxObstacle] = ()) -> tuple[BallState, list[BallEvent]]:
    """Advance the ball by ``dt_s`` seconds; obstacles move with their velocity meanwhile.

    Substeps so that the ball moves at most ``MAX_MOVE_PER_SUBSTEP_M`` and at most
    ``MAX_SUBSTEP_S`` each. Returns the new state and the events in the order they happened.
    """
    if dt_s < 0:
        raise ValueError(f"dt_s must be >= 0, got {dt_s}")
    b = _Ball(state)
    events: list[BallEvent] = []
    t = 0.0
    while t < dt_s - 1e-12:
        speed = math.sqrt(b.vx * b.vx + b.vy * b.vy + b.vz * b.vz)
        h = min(MAX_SUBSTEP_S, dt_s - t)
        if speed > 0:
            h = min(h, MAX_MOVE_PER_SUBSTEP_M / speed)
        _substep(b, h, t, field, obstacles, events)
        t += h
    return b.frozen(), events


def _substep(b: _Ball, h: float, t: float, f: FieldConfig, obstacles: Sequence[BoxObstacle],
             events: list[BallEvent]) -> None:
    r = f.ball_radius_m
    u_before = abs(b.x)
    _move(b, h, r)
    _ground(b, r, events)
    for box in obstacles:
        _hit_box(b, box, t + h, r, events)
    _goal(b, f, events)
    _border(b, f, events)
    # the whole ball passed a goal line inside the mouth (seed's "goal" of the rules)
    line = f.half_length_m + r
    if u_before <= line < abs(b.x) and abs(b.y) < f.half_goal_width_m and b.z < f.goal_height_m:
        _event(events, "crossed_goal_line", "ours" if b.x < 0 else "theirs", b, 0.0)


def _move(b: _Ball, h: float, r: float) -> None:
    on_ground = b.z <= r + _GROUND_EPS_M and abs(b.vz) <= SETTLE_VZ_MPS
    if on_ground:
        b.z, b.vz = r, 0.0
        speed = math.hypot(b.vx, b.vy)
        loss = (ROLL_DECEL_MPS2 + ROLL_DRAG_PER_S * speed) * h
        keep = 0.0 if loss >= speed else (speed - loss) / speed
        b.vx *= keep
        b.vy *= keep
    else:
        b.z += b.vz * h - 0.5 * GRAVITY_MPS2 * h * h  # exact for constant gravity
        b.vz -= GRAVITY_MPS2 * h
    b.x += b.vx * h
    b.y += b.vy * h


def _ground(b: _Ball, r: float, events: list[BallEvent]) -> None:
    if b.z >= r or b.vz >= 0.0:
        if b.z < r:
            b.z = r
        return
    impact = -b.vz
    b.z = r
    b.vz = GROUND_RESTITUTION * impact
    b.vx *= GROUND_TANGENTIAL_KEEP
    b.vy *= GROUND_TANGENTIAL_KEEP
    if b.vz < SETTLE_VZ_MPS:
        b.vz = 0.0
    _event(events, "ground_bounce", "", b, impact)


def _event(events: list[BallEvent], kind: str, detail: str, b: _Ball, speed: float) -> None:
    events.append(BallEvent(kind, detail, b.x, b.y, b.z, speed))


def _bounce(b: _Ball, nx: float, ny: float, nz: float, depth: float, e: float, keep: float,
            ovx: float = 0.0, ovy: float = 0.0, ovz: float = 0.0) -> float:
    """Push the ball out along unit normal n and reflect its velocity relative to (ovx..).

    Returns the normal approach speed (0 when the ball was already separating).
    """
    b.x += nx * depth
    b.y += ny * depth
    b.z += nz * depth
    rx, ry, rz = b.vx - ovx, b.vy - ovy, b.vz - ovz
    vn = rx * nx + ry * ny + rz * nz
    if vn >= 0.0:
        return 0.0
    tx, ty, tz = rx - vn * nx, ry - vn * ny, rz - vn * nz
    b.vx = ovx + keep * tx - e * vn * nx
    b.vy = ovy + keep * ty - e * vn * ny
    b.vz = ovz + keep * tz - e * vn * nz
    return -vn


def _hit_segment(b: _Ball, a: tuple[float, float, float], c: tuple[float, float, float],
                 radius: float, r: float, e: float, keep: float) -> float:
    """Collide with a cylinder of ``radius`` around segment a-c (posts, bar, wall edges)."""
    dx, dy, dz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    seg2 = dx * dx + dy * dy + dz * dz
    px, py, pz = b.x - a[0], b.y - a[1], b.z - a[2]
    s = min(1.0, max(0.0, (px * dx + py * dy + pz * dz) / seg2))
    qx, qy, qz = px - s * dx, py - s * dy, pz - s * dz
    dist = math.sqrt(qx * qx + qy * qy + qz * qz)
    if dist >= r + radius or dist < 1e-12:
        return 0.0
    return _bounce(b, qx / dist, qy / dist, qz / dist, r + radius - dist, e, keep)


def _goal(b: _Ball, f: FieldConfig, events: list[BallEvent]) -> None:
    """Posts, crossbar and net of the goal at the ball's end of the field."""
    r, L2, gw2, gh = f.ball_radius_m, f.half_length_m, f.half_goal_width_m, f.goal_height_m
    su = 1.0 if b.x >= 0 else -1.0
    u = su * b.x
    if u < L2 - r - f.post_radius_m - 0.05:  # far from this goal: nothing to touch
        return
    detail = "theirs" if su > 0 else "ours"
    xl = su * L2
    for sy in (-1.0, 1.0):
        hit = _hit_segment(b, (xl, sy * gw2, 0.0), (xl, sy * gw2, gh), f.post_radius_m, r,
                           POST_RESTITUTION, 1.0)
        if hit:
            _event(events, "post", detail, b, hit)
    hit = _hit_segment(b, (xl, -gw2, gh), (xl, gw2, gh), f.post_radius_m, r, POST_RESTITUTION, 1.0)
    if hit:
        _event(events, "bar", detail, b, hit)
    u = su * b.x
    if abs(b.y) >= gw2 or u <= L2 or u >= L2 + f.goal_depth_m + r:
        return
    net = (NET_RESTITUTION, NET_TANGENTIAL_KEEP)
    hits = []
    if b.z < gh:  # inside the goal
        if u + r > L2 + f.goal_depth_m:
            hits.append(_bounce(b, -su, 0.0, 0.0, u + r - L2 - f.goal_depth_m, *net))
        if abs(b.y) + r > gw2:
            sy = 1.0 if b.y >= 0 else -1.0
            hits.append(_bounce(b, 0.0, -sy, 0.0, abs(b.y) + r - gw2, *net))
        if b.z + r > gh:
            hits.append(_bounce(b, 0.0, 0.0, -1.0, b.z + r - gh, *net))
    elif b.z - r < gh and u < L2 + f.goal_depth_m:  # on the roof, from above
        hits.append(_bounce(b, 0.0, 0.0, 1.0, gh + r - b.z, *net))
    for hit in hits:
        if hit:
            _event(events, "net", detail, b, hit)


def _border(b: _Ball, f: FieldConfig, events: list[BallEvent]) -> None:
    """Side walls and the end walls beside the goal mouths, faces and top edges."""
    r, L2, W2, gw2, hw = f.ball_radius_m, f.half_length_m, f.half_width_m, f.half_goal_width_m, \
        f.border_height_m
    wall = (WALL_RESTITUTION, WALL_TANGENTIAL_KEEP)
    sy = 1.0 if b.y >= 0 else -1.0
    su = 1.0 if b.x >= 0 else -1.0
    side = "left" if sy > 0 else "right"
    end = "their_end" if su > 0 else "our_end"
    y, u = abs(b.y), abs(b.x)
    hit_side = hit_end = 0.0
    if b.z < hw and W2 - r < y < W2 and u <= L2:
        hit_side = _bounce(b, 0.0, -sy, 0.0, y + r - W2, *wall)
    elif b.z >= hw and y > W2 - 2 * r:
        hit_side = _hit_segment(b, (-L2, sy * W2, hw), (L2, sy * W2, hw), 0.0, r, *wall)
    if hit_side:
        _event(events, "wall", side, b, hit_side)
    y, u = abs(b.y), abs(b.x)
    if b.z < hw and y >= gw2 and L2 - r < u < L2 and y <= W2:
        hit_end = _bounce(b, -su, 0.0, 0.0, u + r - L2, *wall)
    elif b.z >= hw and u > L2 - 2 * r and y > gw2 - r:
        hit_end = _hit_segment(b, (su * L2, sy * gw2, hw), (su * L2, sy * W2, hw), 0.0, r, *wall)
    if hit_end:
        _event(events, "wall", end, b, hit_end)


def _hit_box(b: _Ball, box: BoxObstacle, t: float, r: float, events: list[BallEvent]) -> None:
    """Reflect off an upright box at its pose ``t`` seconds into the step."""
    cx, cy = box.x_m + box.vx_mps * t, box.y_m + box.vy_mps * t
    th = box.theta_rad + box.omega_radps * t
    c, s = math.cos(th), math.sin(th)
    dx, dy = b.x - cx, b.y - cy
    lx, ly, lz = c * dx + s * dy, -s * dx + c * dy, b.z
    hx, hy, hz = box.length_m / 2, box.width_m / 2, box.height_m
    qx, qy, qz = min(hx, max(-hx, lx)), min(hy, max(-hy, ly)), min(hz, max(0.0, lz))
    ex, ey, ez = lx - qx, ly - qy, lz - qz
    dist = math.sqrt(ex * ex + ey * ey + ez * ez)
    if dist >= r:
        return
    if dist > 1e-9:
        nlx, nly, nz, depth = ex / dist, ey / dist, ez / dist, r - dist
    else:  # centre inside the box (it drove onto the ball): leave by the shallowest face
        pen = [(hx - abs(lx), math.copysign(1.0, lx), 0.0, 0.0), (hy - abs(ly), 0.0,
               math.copysign(1.0, ly), 0.0), (hz - lz, 0.0, 0.0, 1.0)]
        p, nlx, nly, nz = min(pen)
        depth = p + r
    nx, ny = c * nlx - s * nly, s * nlx + c * nly
    px, py = cx + c * qx - s * qy, cy + s * qx + c * qy  # touched point, field frame
    ovx = box.vx_mps - box.omega_radps * (py - cy)
    ovy = box.vy_mps + box.omega_radps * (px - cx)
    hit = _bounce(b, nx, ny, nz, depth, BODY_RESTITUTION, BODY_TANGENTIAL_KEEP, ovx, ovy)
    if hit:
        _event(events, "keeper_touch" if box.kind == "keeper" else "opponent_touch", box.kind,
               b, hit)


def kick_power_from_pressure(pressure_bar: float, full_bar: float, min_bar: float) -> float:
    """Kick power in [0, 1]: falls linearly from a full tank to the refusal pressure."""
    return min(1.0, max(0.0, (pressure_bar - min_bar) / (full_bar - min_bar)))


def apply_kick(ball: BallState, keeper_pose: tuple[float, float, float], kicker_side: str,
               power: float, robot: RobotConfig = RobotConfig(),
               field: FieldConfig = FieldConfig()) -> BallState | None:
    """Hit the ball with one kicker plate of the keeper's field-facing (right) side (seed 6.2).

    The ball is hittable when its centre is in front of the right side (robot -y) by at most
    ``kicker_zone_m``, within the plate's half of the side along robot x (plus half a ball)
    and low enough for the plate. It leaves away from the keeper at 3-5 m/s (``power`` 0-1).
    Returns None when out of reach, or when the ball already moves away faster than the
    plate, so calling this every step while the plate is out kicks once.
    """
    if kicker_side not in ("left", "right"):
        raise ValueError(f"kicker_side must be 'left' or 'right', got {kicker_side!r}")
    offset = robot.kicker_offsets_m[0 if kicker_side == "left" else 1]
    x, y, th = keeper_pose
    c, s = math.cos(th), math.sin(th)
    dx, dy = ball.x_m - x, ball.y_m - y
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    half_side = robot.body_width_m / 2
    gap = -half_side - ly  # ball centre in front of the right side face
    along = lx - offset
    plate_half = robot.body_length_m / 4 + 0.5 * field.ball_radius_m
    if not (0.0 <= gap <= robot.kicker_zone_m and abs(along) <= plate_half
            and ball.z_m - field.ball_radius_m <= KICK_PLATE_TOP_M):
        return None
    speed = KICK_MIN_SPEED_MPS + (KICK_MAX_SPEED_MPS - KICK_MIN_SPEED_MPS) * min(1.0, max(0.0, power))
    norm = math.hypot(along, ly)
    dlx, dly = along / norm, ly / norm  # away from a point on the axis behind the plate
    dfx, dfy = c * dlx - s * dly, s * dlx + c * dly
    if ball.vx_mps * dfx + ball.vy_mps * dfy >= speed:
        return None
    return BallState(ball.x_m, ball.y_m, ball.z_m, speed * dfx, speed * dfy, ball.vz_mps)
