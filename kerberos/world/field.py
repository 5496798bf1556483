"""The 2001 middle-size field (seed 1.2.1) and the RoboCup main colours.

Field coordinates: metres, origin at the centre spot, x along the field towards the
opponents' goal, y to the left, z up. Our goal line is at x = -length/2.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Color(enum.IntEnum):
    """The eight RoboCup main colours of the seed's "8 colour image" (4.2.1), plus unknown."""

    UNKNOWN = 0
    GREEN = 1  # the field itself
    WHITE = 2  # border and lines
    BLUE = 3  # one goal
    YELLOW = 4  # the other goal
    ORANGE = 5  # the ball
    BLACK = 6  # the robots
    CYAN = 7  # markers on one team
    MAGENTA = 8  # markers on the other team


# Nominal BGR appearance of each colour under the hall's light, used by the renderer
# and as the seed points of the default colour table.
NOMINAL_BGR: dict[Color, tuple[int, int, int]] = {
    Color.GREEN: (40, 140, 30),
    Color.WHITE: (235, 235, 235),
    Color.BLUE: (190, 60, 20),
    Color.YELLOW: (20, 210, 230),
    Color.ORANGE: (0, 110, 250),
    Color.BLACK: (25, 25, 25),
    Color.CYAN: (220, 210, 0),
    Color.MAGENTA: (170, 20, 200),
}


@dataclass(frozen=True, slots=True)
class FieldConfig:
    """Dimensions of the field inside the border, all configurable (defaults: 2001 rules)."""

    length_m: float = 9.0
    width_m: float = 5.0
    goal_width_m: float = 2.0
    goal_height_m: float = 1.0
    goal_depth_m: float = 0.5
    border_height_m: float = 0.5
    line_width_m: float = 0.05
    centre_circle_radius_m: float = 1.0
    penalty_area_depth_m: float = 1.0
    penalty_area_width_m: float = 3.0
    post_radius_m: float = 0.05
    ball_radius_m: float = 0.11
    our_goal_color: str = "blue"

    def __post_init__(self) -> None:
        for name in ("length_m", "width_m", "goal_width_m", "goal_height_m", "goal_depth_m",
                     "border_height_m", "ball_radius_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"field.{name} must be positive, got {getattr(self, name)}")
        if self.goal_width_m >= self.width_m:
            raise ValueError("field.goal_width_m must be smaller than field.width_m")
        if self.our_goal_color not in ("blue", "yellow"):
            raise ValueError("field.our_goal_color must be 'blue' or 'yellow'")

    @property
    def half_length_m(self) -> float:
        return self.length_m / 2.0

    @property
    def half_width_m(self) -> float:
        return self.width_m / 2.0

    @property
    def our_goal_line_x_m(self) -> float:
        return -self.length_m / 2.0

    @property
    def half_goal_width_m(self) -> float:
        return self.goal_width_m / 2.0

    def our_goal_color_class(self) -> Color:
        return Color.BLUE if self.our_goal_color == "blue" else Color.YELLOW

    def their_goal_color_class(self) -> Color:
        return Color.YELLOW if self.our_goal_color == "blue" else Color.BLUE
