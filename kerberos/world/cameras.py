"""Camera models shared by the vision code and the renderer.

``PinholeModel`` is OpenCV's pinhole model with radial/tangential distortion
(k1, k2, p1, p2, k3); ``FisheyeModel`` is OpenCV's fisheye (Kannala-Brandt) model with
k1..k4, implemented here in numpy so that rays beyond 90 degrees from the axis work
(``cv2.fisheye.undistortPoints`` returns normalised coordinates, which cannot).

All pixel coordinates are (u_px, v_px) with (0, 0) at the centre of the top-left pixel.
Rays are unit vectors in the camera's optical frame (x right, y down, z forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from kerberos.world import geometry as g

_NEWTON_STEPS = 12  # enough for |theta| < 1.8 rad with the distortions used here


@dataclass(frozen=True, slots=True)
class PinholeModel:
    """Pinhole camera with OpenCV distortion coefficients (k1, k2, p1, p2, k3)."""

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    dist: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    @classmethod
    def from_fov(cls, width_px: int, height_px: int, hfov_deg: float,
                 dist: tuple[float, float, float, float, float] = (0.0,) * 5) -> "PinholeModel":
        f = (width_px / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(width_px, height_px, f, f, (width_px - 1) / 2.0, (height_px - 1) / 2.0, dist)

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]])

    @property
    def D(self) -> np.ndarray:
        return np.asarray(self.dist, dtype=np.float64)

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Project (N, 3) points in the optical frame to distorted pixels (N, 2).

        Points behind the camera (z <= 0) come back as NaN.
        """
        pts = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
        out = np.full((len(pts), 2), np.nan)
        front = pts[:, 2] > 1e-6
        if front.any():
            px, _ = cv2.projectPoints(pts[front], np.zeros(3), np.zeros(3), self.K, self.D)
            out[front] = px.reshape(-1, 2)
        return out

    def undistort_normalized(self, pixels: np.ndarray) -> np.ndarray:
        """Distorted pixels (N, 2) to ideal normalised coordinates (x/z, y/z), shape (N, 2)."""
        px = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        return cv2.undistortPoints(px, self.K, self.D).reshape(-1, 2)

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """Unit rays (N, 3) through distorted pixels (N, 2)."""
        n = self.undistort_normalized(pixels)
        r = np.column_stack([n, np.ones(len(n))])
        return r / np.linalg.norm(r, axis=1, keepdims=True)

    def pixel_rays(self) -> np.ndarray:
        """Unit ray of every pixel centre, shape (height, width, 3). Compute once, at start-up."""
        return self.rays(_pixel_grid(self.width_px, self.height_px)).reshape(self.height_px, self.width_px, 3)


@dataclass(frozen=True, slots=True)
class FisheyeModel:
    """OpenCV fisheye model: r_d = f * theta_d, theta_d = theta (1 + k1 t^2 + k2 t^4 + k3 t^6 + k4 t^8)."""

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    dist: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    max_theta_rad: float = math.radians(95.0)

    @classmethod
    def from_fov(cls, width_px: int, height_px: int, fov_deg: float,
                 dist: tuple[float, float, float, float] = (0.0,) * 4) -> "FisheyeModel":
        half = math.radians(fov_deg) / 2.0
        f = (min(width_px, height_px) / 2.0) / _theta_d(half, dist)
        return cls(width_px, height_px, f, f, (width_px - 1) / 2.0, (height_px - 1) / 2.0, dist, half)

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]])

    @property
    def D(self) -> np.ndarray:
        return np.asarray(self.dist, dtype=np.float64)

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Project (N, 3) optical-frame points to pixels (N, 2); NaN beyond max_theta_rad."""
        pts = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
        rho = np.hypot(pts[:, 0], pts[:, 1])
        theta = np.arctan2(rho, pts[:, 2])
        td = _theta_d(theta, self.dist)
        scale = np.where(rho > 1e-12, td / np.maximum(rho, 1e-12), 0.0)
        u = self.fx_px * pts[:, 0] * scale + self.cx_px
        v = self.fy_px * pts[:, 1] * scale + self.cy_px
        out = np.column_stack([u, v])
        out[theta > self.max_theta_rad] = np.nan
        return out

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """Unit rays (N, 3) through pixels (N, 2); NaN where the pixel lies outside the lens circle."""
        px = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        a = (px[:, 0] - self.cx_px) / self.fx_px
        b = (px[:, 1] - self.cy_px) / self.fy_px
        td = np.hypot(a, b)
        theta = _theta_from_theta_d(td, self.dist)
        phi = np.arctan2(b, a)
        s = np.sin(theta)
        r = np.column_stack([s * np.cos(phi), s * np.sin(phi), np.cos(theta)])
        r[theta > self.max_theta_rad] = np.nan
        return r

    def pixel_rays(self) -> np.ndarray:
        """Unit ray of every pixel centre, shape (height, width, 3); NaN outside the lens circle."""
        return self.rays(_pixel_grid(self.width_px, self.height_px)).reshape(self.height_px, self.width_px, 3)


def _theta_d(theta, dist):
    k1, k2, k3, k4 = dist
    t2 = np.asarray(theta) * np.asarray(theta)
    return theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))


def _theta_from_theta_d(td: np.ndarray, dist) -> np.ndarray:
    """Invert theta_d(theta) by Newton's method, vectorised."""
    k1, k2, k3, k4 = dist
    theta = td.copy()
    for _ in range(_NEWTON_STEPS):
        t2 = theta * theta
        f = theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - td
        df = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))
        theta = theta - f / df
    return theta


def _pixel_grid(width_px: int, height_px: int) -> np.ndarray:
    u, v = np.meshgrid(np.arange(width_px, dtype=np.float64), np.arange(height_px, dtype=np.float64))
    return np.column_stack([u.ravel(), v.ravel()])


@dataclass(frozen=True, slots=True)
class StereoRig:
    """Two pinhole cameras on the pan head, side by side along the head's y axis.

    The head frame looks along +x with z up; the left camera sits at +baseline/2 on y.
    ``rectify`` gives OpenCV's rectification so that triangulation follows the seed's
    equation (8) on rectified coordinates: Z = f * b / disparity.
    """

    left: PinholeModel
    right: PinholeModel
    baseline_m: float
    # small mounting errors of the right camera relative to the left (radians), as in
    # the seed's "camera positions" error (4.3.2); calibration measures them.
    right_rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # a calibrated rig: the measured pose of the left camera in the right one's frame
    # (4x4, OpenCV's R, T of stereoCalibrate); it replaces the nominal mount of the right
    # camera, the left one keeps its nominal place on the head
    measured_T_right_left: np.ndarray | None = field(default=None, compare=False, repr=False)
    # a head calibration: the measured pose of the left camera on the head (4x4), which takes
    # in the head's true tilt and the pan's true zero; without it the nominal mount
    measured_T_head_left: np.ndarray | None = field(default=None, compare=False, repr=False)
    _rect: dict = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def calibrated(cls, left: PinholeModel, right: PinholeModel, T_right_left: np.ndarray,
                   rectification: dict[str, np.ndarray], T_head_left: np.ndarray | None = None) -> "StereoRig":
        """A rig from stereo calibration: measured intrinsics, pose and rectification (R1, R2, P1, P2, Q),
        and where it was measured, the left camera's pose on the head."""
        T = np.array(T_right_left, dtype=np.float64)
        T.setflags(write=False)
        head = None
        if T_head_left is not None:
            head = np.array(T_head_left, dtype=np.float64)
            head.setflags(write=False)
        rect = {k: np.array(rectification[k], dtype=np.float64) for k in ("R1", "R2", "P1", "P2", "Q")}
        return cls(left, right, float(np.linalg.norm(T[:3, 3])), measured_T_right_left=T,
                   measured_T_head_left=head, _rect=rect)

    def T_head_left(self) -> np.ndarray:
        if self.measured_T_head_left is not None:
            return np.array(self.measured_T_head_left)
        return g.transform(g.R_BODY_OPTICAL, (0.0, self.baseline_m / 2.0, 0.0))

    def T_head_right(self) -> np.ndarray:
        if self.measured_T_right_left is not None:
            return self.T_head_left() @ g.invert(self.measured_T_right_left)
        r, p, y = self.right_rpy_rad
        mount = g.rot_z(y) @ g.rot_y(p) @ g.rot_x(r)
        return g.transform(mount @ g.R_BODY_OPTICAL, (0.0, -self.baseline_m / 2.0, 0.0))

    def T_right_left(self) -> np.ndarray:
        if self.measured_T_right_left is not None:
            return np.array(self.measured_T_right_left)
        return g.invert(self.T_head_right()) @ self.T_head_left()

    def rectification(self) -> dict:
        """OpenCV stereoRectify of the rig (cached; a calibrated rig brings its own): R1, R2, P1, P2, Q."""
        if not self._rect:
            t = self.T_right_left()
            size = (self.left.width_px, self.left.height_px)
            r1, r2, p1, p2, q, _, _ = cv2.stereoRectify(
                self.left.K, self.left.D, self.right.K, self.right.D, size,
                np.ascontiguousarray(t[:3, :3]), t[:3, 3].reshape(3, 1).copy(),
                flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
            self._rect.update(R1=r1, R2=r2, P1=p1, P2=p2, Q=q)
        return self._rect
