"""The keeper's base line (seed 6.1, figure 15), straight or curved near the posts (7.1).

The seed's keeper moves over a straight line ``dist_m`` in front of the goal line and never
passes its ends. "Originally the plan was to make the trajectory a little curved at the
edges", and in the match a player pushed the ball between the keeper and the post (7.1):
with ``curve_depth_m`` > 0 the line bends back towards the goal line over its last
``curve_length_m`` (a quarter ellipse), so that at its ends the keeper's back stands on the
goal line and its side against the post. Pure geometry, field frame, metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class BaseLine:
    """``x_at(y)`` for |y| <= ``half_length_m``; the line of the keeper's centre."""

    goal_line_x_m: float
    dist_m: float  # the straight part, this far in front of the goal line
    half_length_m: float  # the keeper's centre never passes |y| = this
    curve_depth_m: float = 0.0  # at its ends the line is this much nearer the goal line
    curve_length_m: float = 0.0  # ... bending over this much of its length

    def __post_init__(self) -> None:
        if self.curve_depth_m < 0 or self.curve_length_m < 0 or self.curve_length_m > self.half_length_m:
            raise ValueError("base line: need 0 <= curve_length_m <= half_length_m and curve_depth_m >= 0")

    @property
    def x_m(self) -> float:
        """The straight part (and the base position's) x."""
        return self.goal_line_x_m + self.dist_m

    def clamp_y(self, y_m: float) -> float:
        return max(-self.half_length_m, min(self.half_length_m, y_m))

    def x_at(self, y_m: float) -> float:
        """x of the line at ``y_m`` (clamped to the ends)."""
        y = abs(self.clamp_y(y_m))
        start = self.half_length_m - self.curve_length_m
        if self.curve_depth_m <= 0 or self.curve_length_m <= 0 or y <= start:
            return self.x_m
        u = (y - start) / self.curve_length_m  # 0 where the bend starts, 1 at the end
        return self.x_m - self.curve_depth_m * (1.0 - math.sqrt(max(0.0, 1.0 - u * u)))

    def bisector_y(self, ball_x_m: float, ball_y_m: float, half_goal_m: float) -> float:
        """Where the bisector of the angle the goal mouth subtends at the ball meets the line.

        A keeper there leaves both corners equally open (the seed's "far" rule aims from a
        point behind the goal, which is the same for a ball in front of the goal's centre).
        A ball level with or behind the goal line gets the end of the line on its side.
        """
        gx = self.goal_line_x_m
        if ball_x_m <= gx + 1e-6:
            return self.clamp_y(math.copysign(self.half_length_m, ball_y_m))
        a = math.atan2(half_goal_m - ball_y_m, gx - ball_x_m)
        b = math.atan2(-half_goal_m - ball_y_m, gx - ball_x_m)
        mid = a + 0.5 * math.remainder(b - a, 2 * math.pi)
        dx, dy = math.cos(mid), math.sin(mid)
        y = ball_y_m
        for _ in range(3):  # the line's x depends on y where it is curved
            x = self.x_at(y)
            if dx >= -1e-9:
                return self.clamp_y(math.copysign(self.half_length_m, ball_y_m))
            y = ball_y_m + dy * (x - ball_x_m) / dx
        return self.clamp_y(y)
