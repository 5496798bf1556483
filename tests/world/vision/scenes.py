"""A tiny ball "renderer" for synthetic scenes: the exact silhouette of a sphere, filled."""

from __future__ import annotations

import math

import cv2
import numpy as np

from kerberos.world import geometry as g
from kerberos.world.field import NOMINAL_BGR, Color
from kerberos.world.robot import RobotConfig


def ball_silhouette(center_cam: np.ndarray, radius_m: float, n: int = 128) -> np.ndarray:
    """Points (n, 3) of the circle where the viewing cone touches a sphere (camera at origin)."""
    c = np.asarray(center_cam, dtype=np.float64)
    d = float(np.linalg.norm(c))
    a = c / d
    e1 = np.cross(a, [0.0, 1.0, 0.0]) if abs(a[1]) < 0.9 else np.cross(a, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    rim = radius_m * math.sqrt(d * d - radius_m * radius_m) / d
    phi = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return c * (1.0 - (radius_m / d) ** 2) + rim * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)


def draw_ball(img: np.ndarray, model, center_cam, radius_m: float = 0.11,
              color=NOMINAL_BGR[Color.ORANGE]) -> np.ndarray:
    """Fill the projection of a ball (optical-frame centre, metres) into ``img`` in place."""
    px = model.project(ball_silhouette(center_cam, radius_m))
    px = px[np.all(np.isfinite(px), axis=1)]
    pts = np.round(px * 16.0).astype(np.int32).reshape(-1, 1, 2)
    cv2.fillPoly(img, [pts], color, lineType=cv2.LINE_8, shift=4)
    return img


def field_image(height_px: int, width_px: int) -> np.ndarray:
    img = np.empty((height_px, width_px, 3), np.uint8)
    img[:] = NOMINAL_BGR[Color.GREEN]
    return img


def stereo_pair(robot: RobotConfig, p_robot, pan_rad: float, radius_m: float = 0.11):
    """Left and right images (H, W, 3) of a ball at a robot-frame point seen by the head."""
    rig = robot.stereo_rig()
    p_head = g.apply(g.invert(robot.T_robot_head(pan_rad)), np.asarray(p_robot, dtype=np.float64))
    images = []
    for model, t_head_cam in ((rig.left, rig.T_head_left()), (rig.right, rig.T_head_right())):
        img = field_image(model.height_px, model.width_px)
        draw_ball(img, model, g.apply(g.invert(t_head_cam), p_head), radius_m)
        images.append(img)
    return images[0], images[1]


def fisheye_image(robot: RobotConfig, p_robot, radius_m: float = 0.11) -> np.ndarray:
    model = robot.fisheye_model()
    img = field_image(model.height_px, model.width_px)
    p_cam = g.apply(g.invert(robot.T_robot_fisheye()), np.asarray(p_robot, dtype=np.float64))
    return draw_ball(img, model, p_cam, radius_m)
