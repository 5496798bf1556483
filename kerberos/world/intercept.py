"""Where a shot meets the keeper, how sure that is, and where to stand to cover it (seed 6.1, 7.1).

The RPS's ball (position, velocity and their per-axis variances, ``WorldState``) is carried
forward by ``kerberos.world.ballistics`` across bounces and the roll. ``shot_crossing``
gives where the ball passes the keeper's body: the first of the body's front, middle and
back planes it passes low enough to meet it (a lob over the keeper's height is met where it
comes down, or not at all), and where it crosses the goal line and how high. ``cover_y``
turns the crossing and its uncertainty into the keeper's target: the point of the base line
whose body covers the most of the likely crossing interval that lies inside the goal mouth,
not the interval's middle point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from kerberos.world import ballistics as bl

SQRT2 = math.sqrt(2.0)
GRID = 61  # candidate targets along the base line


@dataclass(frozen=True, slots=True)
class Crossing:
    """A predicted shot, ``t_s`` after the state's time; y where it meets the keeper's plane."""

    t_s: float  # when it reaches the plane it is met at
    y_m: float  # ... and where
    z_m: float
    plane_x_m: float  # the plane it is met at (front, middle or back of the body); nan: none
    goal_t_s: float  # when it crosses the goal line, inf when it does not (stops short)
    goal_y_m: float
    goal_z_m: float
    sigma_goal_y_m: float  # standard deviation of goal_y_m
    slope: float  # dy/dx of its path (across the goal line)
    sigma_goal_z_m: float = 0.0  # standard deviation of goal_z_m

    @property
    def met(self) -> bool:
        return not math.isnan(self.plane_x_m)


def _axis_var(var_p: float, var_v: float, cov: float, t: float) -> float:
    return max(0.0, var_p + 2.0 * t * cov + t * t * var_v)


def crossing_sigma_y(ws, t_s: float, vx: float, vy: float) -> float:
    """Standard deviation of the y where the ball crosses a line x = const ``t_s`` ahead.

    y_c = y + vy t*, t* = (x_line - x) / vx: to first order var(y_c) = var(y + vy t) +
    (vy / vx)^2 var(x + vx t), from the state's per-axis variances and covariances.
    """
    var_y = _axis_var(ws.ball_var_y_m2, ws.ball_var_vy_m2ps2, ws.ball_cov_y_vy_m2ps, t_s)
    var_x = _axis_var(ws.ball_var_x_m2, ws.ball_var_vx_m2ps2, ws.ball_cov_x_vx_m2ps, t_s)
    k = vy / vx if abs(vx) > 1e-6 else 0.0
    return math.sqrt(var_y + k * k * var_x)


def shot_crossing(ws, keeper_x_m: float, half_depth_m: float, reach_z_m: float, goal_line_x_m: float,
                  ball_radius_m: float, cfg: bl.BallisticsConfig) -> Crossing | None:
    """The shot the state's ball is, or None when it is not coming towards the goal line.

    ``half_depth_m``: the body's half extent along x (plus the ball's radius: where it is
    met); ``reach_z_m``: the highest ball centre the body meets.
    """
    state = (0.0, ws.ball_x_m, ws.ball_y_m, max(ws.ball_z_m, ball_radius_m), ws.ball_vx_mps,
             ws.ball_vy_mps, ws.ball_vz_mps)
    goal = bl.crossing_x(state, goal_line_x_m, ball_radius_m, cfg)
    met = None
    for plane in (keeper_x_m + half_depth_m, keeper_x_m, keeper_x_m - half_depth_m):
        c = bl.crossing_x(state, plane, ball_radius_m, cfg) if ws.ball_x_m > plane else None
        if c is not None and c[2] <= reach_z_m:
            met = (*c, plane)
            break
    if goal is None and met is None:
        return None
    vx = ws.ball_vx_mps if abs(ws.ball_vx_mps) > 1e-6 else -1e-6
    slope = ws.ball_vy_mps / vx
    if goal is None:  # it stops before the goal line: the extrapolated point stands for it
        g = (math.inf, met[1] + slope * (goal_line_x_m - met[3]), ball_radius_m)
    else:
        g = goal
    t_ref = met[0] if met is not None else g[0]
    sigma = crossing_sigma_y(ws, t_ref if math.isfinite(t_ref) else 1.0, vx, ws.ball_vy_mps)
    t_goal = g[0] if math.isfinite(g[0]) else 1.0
    sigma_z = math.sqrt(_axis_var(ws.ball_var_z_m2, ws.ball_var_vz_m2ps2, ws.ball_cov_z_vz_m2ps, t_goal))
    if met is None:
        met = (g[0], g[1], g[2], math.nan)
    return Crossing(met[0], met[1], met[2], met[3], g[0], g[1], g[2], sigma, slope, sigma_z)


def _phi(u: float) -> float:
    return 0.5 * (1.0 + math.erf(u / SQRT2))


def covered(y_m: float, c: Crossing, half_cover_m: float, mouth_half_m: float, sigma_m: float,
            goal_line_x_m: float) -> float:
    """Probability that a keeper centred at ``y_m`` on ``c``'s plane stops a shot that would score.

    The keeper covers ball centres within ``half_cover_m`` of its centre on that plane
    (wider for a ball coming at an angle); only crossings inside the mouth count.
    """
    plane = c.plane_x_m if c.met else goal_line_x_m
    shift = c.slope * (goal_line_x_m - plane)  # from the plane to the goal line
    w = half_cover_m * (1.0 + min(abs(c.slope), 1.5))
    lo, hi = max(-mouth_half_m, y_m + shift - w), min(mouth_half_m, y_m + shift + w)
    if hi <= lo:
        return 0.0
    return _phi((hi - c.goal_y_m) / sigma_m) - _phi((lo - c.goal_y_m) / sigma_m)


def cover_y(c: Crossing, half_cover_m: float, mouth_half_m: float, lo_m: float, hi_m: float,
            sigma_floor_m: float, goal_line_x_m: float) -> float:
    """The target in [lo_m, hi_m] covering the most of the likely crossing interval.

    The interval is the crossing's own uncertainty widened by ``sigma_floor_m`` (the
    keeper's own position is not exact either); ties go to the middle of the best stretch.
    """
    sigma = math.hypot(c.sigma_goal_y_m, sigma_floor_m)
    step = (hi_m - lo_m) / (GRID - 1)
    scores = [covered(lo_m + i * step, c, half_cover_m, mouth_half_m, sigma, goal_line_x_m) for i in range(GRID)]
    best = max(scores)
    near = [i for i, s in enumerate(scores) if s >= best - 1e-3]
    return lo_m + step * 0.5 * (near[0] + near[-1])
