"""What the simulated cameras look at: the moving things of one frame and the static field.

The moving part of a frame is a ``Scene`` (ball, our keeper's pose, other robots). The
static part is built once from a ``FieldConfig``: the border walls and the goal boxes as
axis-aligned rectangles (``Rect``), and a top-down texture of the carpet with its white
lines (``draw_field_texture``). Colours are the RoboCup main colours of seed 1.2.1
(``NOMINAL_BGR``); all coordinates are in the field frame, metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from kerberos.world.field import NOMINAL_BGR, Color, FieldConfig

# Dull greys for everything beyond the border (hall, floor outside): no RoboCup colour.
HALL_BGR = (105, 105, 110)
OUTSIDE_FLOOR_BGR = (85, 85, 85)
# The hall's light: mostly overhead, a little from one side so faces differ slightly.
LIGHT_DIR = np.array([0.3, 0.2, 1.0]) / math.sqrt(0.3**2 + 0.2**2 + 1.0)
MARKER_BAND = (0.55, 0.85)  # marker band of a robot, as fractions of its height


@dataclass(frozen=True, slots=True)
class RobotBox:
    """An opponent or team-mate robot: a black box with a coloured marker band around it."""

    x_m: float
    y_m: float
    theta_rad: float
    length_m: float = 0.45
    width_m: float = 0.45
    height_m: float = 0.6
    marker: Color = Color.MAGENTA


@dataclass(frozen=True, slots=True)
class Scene:
    """Everything that moves, at one instant (the middle of the exposure)."""

    ball_xyz_m: tuple[float, float, float]  # field frame, ball centre
    ball_vel_mps: tuple[float, float, float]  # for motion blur
    keeper_xy_theta: tuple[float, float, float]  # our keeper's true pose (field)
    robots: tuple[RobotBox, ...] = ()


@dataclass(frozen=True, slots=True)
class Rect:
    """A double-sided axis-aligned rectangle: plane ``p[axis] = coord_m``.

    ``lo``/``hi`` bound the other two coordinates, in increasing axis order (for axis 0:
    (y, z); axis 1: (x, z); axis 2: (x, y)). ``bgr`` is the unshaded colour.
    """

    axis: int
    coord_m: float
    lo: tuple[float, float]
    hi: tuple[float, float]
    bgr: tuple[int, int, int]

    def shaded_bgr(self, camera_side: float) -> tuple[int, int, int]:
        """Colour of the face seen from the side of the plane where ``camera_side`` (sign) is."""
        normal = np.zeros(3)
        normal[self.axis] = 1.0 if camera_side >= 0 else -1.0
        return shade_bgr(self.bgr, lambert(normal))


def lambert(normal: np.ndarray) -> np.ndarray | float:
    """Brightness factor of surfaces with unit normals (..., 3): high ambient, soft light."""
    return 0.85 + 0.15 * (np.asarray(normal) @ LIGHT_DIR)


def shade_bgr(bgr: tuple[int, int, int], factor: float) -> tuple[int, int, int]:
    return tuple(int(min(255, round(c * float(factor)))) for c in bgr)


def wall_rects(field: FieldConfig) -> tuple[Rect, ...]:
    """The white border walls on the outer lines, goal mouths left open: 6 rectangles."""
    hl, hw, hg, h = field.half_length_m, field.half_width_m, field.half_goal_width_m, field.border_height_m
    white = NOMINAL_BGR[Color.WHITE]
    rects = [Rect(1, s * hw, (-hl, 0.0), (hl, h), white) for s in (1.0, -1.0)]
    for s in (1.0, -1.0):
        rects.append(Rect(0, s * hl, (hg, 0.0), (hw, h), white))
        rects.append(Rect(0, s * hl, (-hw, 0.0), (-hg, h), white))
    return tuple(rects)


def goal_rects(field: FieldConfig) -> tuple[Rect, ...]:
    """Both goal boxes (back wall, two side walls, top): 8 rectangles, ours at x = -L/2."""
    hl, hg, d, h = field.half_length_m, field.half_goal_width_m, field.goal_depth_m, field.goal_height_m
    rects = []
    for s, color in ((-1.0, field.our_goal_color_class()), (1.0, field.their_goal_color_class())):
        bgr = NOMINAL_BGR[color]
        x0, x1 = sorted((s * hl, s * (hl + d)))
        rects.append(Rect(0, s * (hl + d), (-hg, 0.0), (hg, h), bgr))  # back wall
        rects.append(Rect(1, hg, (x0, 0.0), (x1, h), bgr))
        rects.append(Rect(1, -hg, (x0, 0.0), (x1, h), bgr))
        rects.append(Rect(2, h, (x0, -hg), (x1, hg), bgr))  # top, its front edge is the crossbar
    return tuple(rects)


@dataclass(frozen=True, slots=True)
class TextureFrame:
    """Where a top-down texture lies: texel (row i, col j) centre is at
    x = x_min_m + (j + 0.5) * res_m, y = y_max_m - (i + 0.5) * res_m."""

    x_min_m: float
    y_max_m: float
    res_m: float

    def to_px(self, x_m: float, y_m: float) -> tuple[float, float]:
        return (x_m - self.x_min_m) / self.res_m - 0.5, (self.y_max_m - y_m) / self.res_m - 0.5


def draw_field_texture(field: FieldConfig, rng: np.random.Generator,
                       res_m: float = 0.01, margin_m: float = 0.3) -> tuple[np.ndarray, TextureFrame]:
    """Top-down picture of the floor: green carpet (with the goal floors), white lines, grey outside.

    Returns (texture (H, W, 3) uint8 BGR, its TextureFrame). The outer lines lie inside
    the field (their outer edge on the border); the penalty-area lines inside the area.
    """
    hl, hw = field.half_length_m, field.half_width_m
    x_max = hl + field.goal_depth_m + margin_m
    frame = TextureFrame(-x_max, hw + margin_m, res_m)
    shape = (int(math.ceil(2 * (hw + margin_m) / res_m)), int(math.ceil(2 * x_max / res_m)))
    carpet = np.zeros(shape, np.uint8)
    _fill(carpet, frame, -hl, hl, -hw, hw)
    for s in (-1.0, 1.0):
        _fill(carpet, frame, *sorted((s * hl, s * (hl + field.goal_depth_m))),
              -field.half_goal_width_m, field.half_goal_width_m)
    lines = _line_mask(field, frame, shape)
    # carpet: slow brightness waves (+-4 %) and a fine grain, so it is not a flat colour
    waves = cv2.resize(rng.normal(0.0, 0.04, (shape[0] // 50 + 2, shape[1] // 50 + 2)),
                       shape[::-1], interpolation=cv2.INTER_CUBIC)
    gain = (1.0 + waves + rng.normal(0.0, 0.015, shape))[..., None]
    green = np.asarray(NOMINAL_BGR[Color.GREEN], np.float64) * gain
    white = np.asarray(NOMINAL_BGR[Color.WHITE], np.float64) * (0.98 + 0.5 * waves[..., None])
    inside = (carpet.astype(np.float64) / 255.0)[..., None]
    m = (lines.astype(np.float64) / 255.0)[..., None]
    floor = np.asarray(OUTSIDE_FLOOR_BGR, np.float64)
    tex = floor * (1 - inside) + inside * (green * (1 - m) + white * m)
    return np.clip(tex, 0, 255).astype(np.uint8), frame


_SHIFT = 4  # cv2 drawing with 1/16 px precision


def _fill(mask: np.ndarray, frame: TextureFrame, x0: float, x1: float, y0: float, y1: float) -> None:
    """Fill the field-frame rectangle [x0, x1] x [y0, y1] (metres) of a texture mask, anti-aliased."""
    pts = [frame.to_px(x, y) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
    cv2.fillConvexPoly(mask, np.round(np.array(pts) * 16).astype(np.int32), 255, cv2.LINE_AA, _SHIFT)


def _line_mask(field: FieldConfig, frame: TextureFrame, shape: tuple[int, int]) -> np.ndarray:
    """White-line coverage (0..255) of every texel: outer lines, centre line and circle, penalty areas."""
    hl, hw, lw = field.half_length_m, field.half_width_m, field.line_width_m
    mask = np.zeros(shape, np.uint8)
    for s in (-1.0, 1.0):
        _fill(mask, frame, -hl, hl, *sorted((s * hw, s * (hw - lw))))  # touch lines
        _fill(mask, frame, *sorted((s * hl, s * (hl - lw))), -hw, hw)  # goal lines
        # penalty area: two side lines from the goal line and the front line
        x_goal, x_front = s * hl, s * (hl - field.penalty_area_depth_m)
        pw = field.penalty_area_width_m / 2.0
        _fill(mask, frame, *sorted((x_goal, x_front)), pw - lw, pw)
        _fill(mask, frame, *sorted((x_goal, x_front)), -pw, -pw + lw)
        _fill(mask, frame, *sorted((x_front, x_front + s * lw)), -pw, pw)
    _fill(mask, frame, -lw / 2, lw / 2, -hw, hw)
    cu, cv = frame.to_px(0.0, 0.0)
    r_px = (field.centre_circle_radius_m - lw / 2) / frame.res_m
    cv2.circle(mask, (round(cu * 16), round(cv * 16)), round(r_px * 16), 255,
               max(1, round(lw / frame.res_m)), cv2.LINE_AA, _SHIFT)
    return mask
