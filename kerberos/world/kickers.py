"""Using the kickers (seed 6.2, 7.1): where the ball is against the keeper's side, and when to fire.

The seed fires "when the ball is inside this area": by the time the valve opens (the
command's latency) a fast ball has already bounced off the side, and a ball stuck between
the keeper and an opponent is kicked again and again, which costs air (7.1: "the moment of
kicking turned out to be very important"; "there should be no kicking in order to save air
pressure"). ``timed_kick`` fires so that the plate is out while the ball passes through its
reach: from the ball's motion relative to the side, the time it enters the zone and the
time it touches; a ball that is not coming at the side (at rest, stuck, or rolling along
it) is never kicked.

Robot frame: x along the drive direction, y to the left; the kickers are on the right side
(-y), which faces the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class SideView:
    """The ball against the kicker side: robot-frame position and velocity, and the gap."""

    lx_m: float
    ly_m: float
    lvx_mps: float
    lvy_mps: float  # > 0: coming at the kicker side
    gap_m: float  # ball centre to the side's face (the zone is 0 .. kicker_zone_m)


def side_view(ball_xy: tuple[float, float], ball_v: tuple[float, float], pose: tuple[float, float, float],
              half_width_m: float) -> SideView:
    """The ball in the frame of a keeper at ``pose`` (x, y, theta)."""
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    dx, dy = ball_xy[0] - x, ball_xy[1] - y
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    lvx, lvy = c * ball_v[0] + s * ball_v[1], -s * ball_v[0] + c * ball_v[1]
    return SideView(lx, ly, lvx, lvy, -ly - half_width_m)


def in_zone(v: SideView, ball_radius_m: float, zone_m: float, half_length_m: float) -> bool:
    """The seed's kick zone (6.2): in front of the kicker side, within reach, along the side."""
    return -ball_radius_m <= v.gap_m - ball_radius_m <= zone_m and abs(v.lx_m) <= half_length_m


def timed_kick(v: SideView, ball_radius_m: float, zone_m: float, plate_half_m: float,
               offsets_m: tuple[float, float], lead_s: float, window_s: float,
               min_approach_mps: float) -> float | None:
    """Robot-frame x where the ball will meet the plates, if a kick fired now meets it, else None.

    A kick fired now opens the plate ``lead_s`` later (the command's latency) for
    ``window_s``. It meets the ball when the ball enters the zone before the plate closes
    and has not yet touched the side (and bounced off) before it opens, and while in the zone
    with the plate out it passes in front of a plate: a ball coming across the side (a shot at
    the post beside the keeper) is met where it crosses a plate, not only where it would touch.
    """
    if v.lvy_mps < min_approach_mps or v.gap_m < ball_radius_m - 0.02:
        return None
    t_in = (v.gap_m - zone_m) / v.lvy_mps
    t_touch = (v.gap_m - ball_radius_m) / v.lvy_mps
    if t_in > lead_s + 0.5 * window_s or t_touch < lead_s - 0.5 * window_s:
        return None
    t_b = max(0.0, t_touch)
    t_a = max(0.0, min(max(t_in, lead_s), t_touch))
    hits = [t for off in offsets_m if (t := _first_within(v.lx_m, v.lvx_mps, off, plate_half_m, t_a, t_b)) is not None]
    return None if not hits else v.lx_m + v.lvx_mps * min(hits)


def _first_within(x0: float, vx: float, centre: float, half: float, t_a: float, t_b: float) -> float | None:
    """The first time in [t_a, t_b] at which x0 + vx t lies within ``half`` of ``centre``."""
    if abs(vx) < 1e-9:
        return t_a if abs(x0 - centre) <= half else None
    lo, hi = sorted(((centre - half - x0) / vx, (centre + half - x0) / vx))
    t = max(lo, t_a)
    return t if t <= min(hi, t_b) else None
