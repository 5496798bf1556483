"""Rigid transforms between the frames of the seed: field (global), robot (local), head, camera.

Conventions
-----------
- field: origin at the centre spot, x towards the opponents' goal, y left, z up (metres).
- robot: origin on the floor under the robot centre, x forward (the drive direction),
  y left, z up. A pose (x_m, y_m, theta_rad) places the robot frame in the field.
- camera: OpenCV optical frame, x right in the image, y down, z along the optical axis.

A transform is a 4x4 float64 homogeneous matrix ``T_a_b`` mapping points in frame b
into frame a: ``p_a = T_a_b @ p_b``.
"""

from __future__ import annotations

import math

import numpy as np

# Optical frame axes expressed in a "looking along +x, z up" body frame: the camera's
# z (optical axis) is the body's x, the image x is the body's -y and the image y is -z.
R_BODY_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def rot_z(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_x(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def transform(rotation: np.ndarray, translation: np.ndarray | tuple[float, float, float]) -> np.ndarray:
    """Build a 4x4 transform from a 3x3 rotation and a translation (metres)."""
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = np.asarray(translation, dtype=np.float64)
    return t


def invert(t: np.ndarray) -> np.ndarray:
    """Inverse of a rigid 4x4 transform."""
    out = np.eye(4)
    r = t[:3, :3]
    out[:3, :3] = r.T
    out[:3, 3] = -r.T @ t[:3, 3]
    return out


def apply(t: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to points of shape (..., 3)."""
    pts = np.asarray(points, dtype=np.float64)
    return pts @ t[:3, :3].T + t[:3, 3]


def field_from_robot(x_m: float, y_m: float, theta_rad: float) -> np.ndarray:
    """T_field_robot for a robot pose on the floor."""
    return transform(rot_z(theta_rad), (x_m, y_m, 0.0))


def wrap_angle(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi
