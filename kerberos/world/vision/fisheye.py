"""Ball localisation with the fisheye camera (seed 4.4.2), by ray casting.

The seed assumed a perfectly level camera and turned the image radius into a ground
distance with a measured polar calibration function; its error was ~5 degrees in angle
and ~10 % in distance (4.4.3). Here the calibrated ``FisheyeModel`` gives the ray of the
blob's centre of mass, ``RobotConfig.T_robot_fisheye()`` turns it into the robot frame
(any tilt of the mount included) and the ray is cut with the plane z = ball radius, where
the centre of a ball on the ground is. The bearing of the ray is right even for a ball in
the air (the seed used it to point the stereo head); the ground point then is not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from kerberos.world.cameras import FisheyeModel
from kerberos.world.vision.blobs import label_components

_MIN_DOWN = 1e-6  # a ray must point at least this much down (unit z) to reach the floor


@dataclass(frozen=True, slots=True)
class FisheyeFix:
    """Where a fisheye pixel's ray meets the ball plane, robot frame (metres, radians)."""

    on_ground: bool  # False: the ray passes the horizon or meets the plane beyond max range
    x_m: float
    y_m: float
    range_m: float  # ground distance from the robot centre
    bearing_rad: float  # direction of the ray seen from above, valid also when not on_ground


def robot_rays(rays_cam: np.ndarray, T_robot_cam: np.ndarray) -> np.ndarray:
    """Rotate optical-frame unit rays (..., 3) into the robot frame (..., 3)."""
    return np.asarray(rays_cam, dtype=np.float64) @ T_robot_cam[:3, :3].T


def ground_points(rays_robot: np.ndarray, origin_m: np.ndarray, plane_z_m: float,
                  max_range_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Cut robot-frame rays (..., 3) from ``origin_m`` (3,) with the plane z = plane_z_m.

    Returns the robot-frame ground points (..., 2) (NaN where there is no hit) and the
    hit mask (...): the ray points down and meets the plane within ``max_range_m`` of the
    robot centre (near the horizon a pixel covers metres of floor; beyond the field
    the answer means nothing).
    """
    r = np.asarray(rays_robot, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        down = r[..., 2] < -_MIN_DOWN
        s = np.where(down, (plane_z_m - origin_m[2]) / np.where(down, r[..., 2], -1.0), np.nan)
        xy = origin_m[:2] + s[..., None] * r[..., :2]
        hit = down & (s > 0) & (np.hypot(xy[..., 0], xy[..., 1]) <= max_range_m)
    xy[~hit] = np.nan
    return xy, hit


def fisheye_fix(model: FisheyeModel, T_robot_cam: np.ndarray, u_px: float, v_px: float,
                plane_z_m: float, max_range_m: float) -> FisheyeFix | None:
    """Ground point and bearing of one fisheye pixel (sub-pixel); None outside the lens circle."""
    ray = pixel_ray(model, T_robot_cam, u_px, v_px)
    if ray is None:
        return None
    bearing = math.atan2(ray[1], ray[0]) if math.hypot(ray[0], ray[1]) > 1e-9 else 0.0
    origin = T_robot_cam[:3, 3]
    xy, hit = ground_points(ray, origin, plane_z_m, max_range_m)
    if not bool(hit):
        return FisheyeFix(False, 0.0, 0.0, 0.0, bearing)
    x, y = float(xy[0]), float(xy[1])
    return FisheyeFix(True, x, y, math.hypot(x, y), math.atan2(y, x))


def distance_from_area(area_px: float, sr_per_px: float, ball_radius_m: float) -> float | None:
    """Camera-to-centre distance of a ball seen ``area_px`` large where a pixel covers ``sr_per_px``.

    The inverse of ``expected_ball_area_px``'s law: the ball subtends 2 pi (1 - cos a) sr with
    sin a = R / D. None when the area says nothing (no pixels, or more than a half sphere).
    """
    omega = area_px * sr_per_px
    c = 1.0 - omega / (2.0 * math.pi)
    if not (omega > 0.0 and 0.0 < c < 1.0):
        return None
    return ball_radius_m / math.sqrt(1.0 - c * c)


def pixel_ray(model: FisheyeModel, T_robot_cam: np.ndarray, u_px: float, v_px: float) -> np.ndarray | None:
    """Unit ray (3,) of one fisheye pixel (sub-pixel) in the robot frame; None outside the lens."""
    ray_cam = model.rays(np.array([[u_px, v_px]]))[0]
    if not np.all(np.isfinite(ray_cam)):
        return None
    ray = robot_rays(ray_cam, T_robot_cam)
    return ray / np.linalg.norm(ray)


def solid_angle_per_pixel(rays: np.ndarray) -> np.ndarray:
    """Solid angle (sr) each pixel sees, from the unit rays of all pixels (H, W, 3) -> (H, W)."""
    du = np.gradient(rays, axis=1)
    dv = np.gradient(rays, axis=0)
    return np.linalg.norm(np.cross(du, dv), axis=-1)


def expected_ball_area_px(rays_robot: np.ndarray, origin_m: np.ndarray, ball_radius_m: float,
                          max_range_m: float) -> np.ndarray:
    """Apparent area (px) of a ball lying on the floor where each pixel looks, (H, W, 3) -> (H, W).

    The ball subtends 2 pi (1 - cos asin(R / D)) sr at distance D; divided by the pixel's
    solid angle. NaN where the pixel does not see the floor.
    """
    xy, hit = ground_points(rays_robot, origin_m, ball_radius_m, max_range_m)
    d = np.sqrt((xy[..., 0] - origin_m[0]) ** 2 + (xy[..., 1] - origin_m[1]) ** 2
                + (ball_radius_m - origin_m[2]) ** 2)
    with np.errstate(invalid="ignore"):
        omega = 2.0 * np.pi * (1.0 - np.sqrt(1.0 - np.minimum(1.0, (ball_radius_m / d) ** 2)))
        area = omega / solid_angle_per_pixel(rays_robot)
    area[~hit] = np.nan
    return area


def ground_metres_per_pixel(ground_xy: np.ndarray) -> np.ndarray:
    """Floor distance (m) one pixel step covers, the larger of the u and v steps: (H, W, 2) -> (H, W)."""
    du = np.linalg.norm(np.gradient(ground_xy, axis=1), axis=-1)
    dv = np.linalg.norm(np.gradient(ground_xy, axis=0), axis=-1)
    return np.fmax(du, dv)



def robot_footprints(dark: np.ndarray, floor_xy_m: np.ndarray, floor_range_m: np.ndarray, min_area_px: int,
                     half_size_m: float, merge_m: float, max_robots: int) -> tuple[tuple[float, float], ...]:
    """Robots in a fisheye image: the footprint centres (robot frame, nearest first) of dark blobs.

    ``dark``: (H, W) uint8, nonzero where a robot's black may be (lens, own body and the sky
    already masked out); ``floor_xy_m`` (H, W, 2) and ``floor_range_m`` (H, W): where each
    pixel's ray meets the floor (z = 0) and how far that is (inf: no floor). Seen from above,
    a robot's lowest, nearest edge is the pixel of its blob with the nearest floor point; its
    centre lies ``half_size_m`` further along that bearing. A blob within ``merge_m`` of a
    nearer one is the same robot (``dark`` should hold the marker band too: the part above it
    maps to floor far behind the robot).
    """
    labelled = label_components(dark)
    if labelled is None:
        return ()
    x0, y0, labels, stats, _ = labelled
    found = []
    for i in np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] >= max(1, min_area_px)) + 1:
        x, y, w, h = (int(v) for v in stats[i, :4])
        rng = np.where(labels[y:y + h, x:x + w] == i, floor_range_m[y0 + y:y0 + y + h, x0 + x:x0 + x + w], np.inf)
        j = int(np.argmin(rng))
        r = float(rng.flat[j])
        if not math.isfinite(r) or r <= 0.0:
            continue
        px, py = (float(c) for c in floor_xy_m[y0 + y + j // w, x0 + x + j % w])
        found.append((r, px * (r + half_size_m) / r, py * (r + half_size_m) / r))
    found.sort()
    kept: list[tuple[float, float]] = []
    for _, cx, cy in found:
        if all(math.hypot(cx - kx, cy - ky) > merge_m for kx, ky in kept):
            kept.append((cx, cy))
    return tuple(kept[:max_robots])
