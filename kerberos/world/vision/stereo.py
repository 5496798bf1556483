"""Stereo triangulation of a whole object (seed 4.3.3) on rectified coordinates.

The seed rectified the 8 colour images (SVS) and had to repair the colours the
interpolation invented (4.3.4). Here only the few points that matter are rectified:
the blob's centre of mass and the mid-points of its left and right bounding-box edges,
with ``cv2.undistortPoints(..., R=R1, P=P1)``. In rectified coordinates both cameras share
f, c_y and the image rows, the right camera sits at +b on the left camera's x axis, and
the seed's equation (8) holds: Z = f b / d with the disparity d = u_L - u_R.

Frames: "rectified" is the left camera's optical frame rotated by R1 (x right, y down,
z forward); "head" is the pan head frame of ``StereoRig``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from kerberos.world import geometry as g
from kerberos.world.cameras import PinholeModel, StereoRig
from kerberos.world.vision.blobs import Blob

_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 1e-10)


@dataclass(frozen=True, slots=True)
class RectifiedBlob:
    """A blob in rectified pixel coordinates: centre of mass and the two side edges (px)."""

    u_px: float
    v_px: float
    left_px: float  # rectified u of the left edge of the bounding box (pixel boundary)
    right_px: float  # rectified u of the right edge
    touches_left: bool  # bounding box on the raw image's left border: clipped there
    touches_right: bool

    @property
    def width_px(self) -> float:
        return self.right_px - self.left_px

    def shifted(self, du_px: float, dv_px: float) -> "RectifiedBlob":
        return RectifiedBlob(self.u_px + du_px, self.v_px + dv_px, self.left_px + du_px,
                             self.right_px + du_px, self.touches_left, self.touches_right)


@dataclass(frozen=True, slots=True)
class StereoFix:
    """A triangulated point: ``p_rect`` (3,) metres in the left rectified frame."""

    p_rect: np.ndarray
    disparity_px: float
    occlusion: str  # "none", "left" or "right": which side of the ball was hidden


def rectify_blob(blob: Blob, camera: PinholeModel, R: np.ndarray, P: np.ndarray) -> RectifiedBlob:
    """Undistort and rectify a raw-image blob's centre of mass and edge mid-points."""
    pts = np.array([[blob.cx_px, blob.cy_px],
                    [blob.x0 - 0.5, blob.cy_px],
                    [blob.x1 + 0.5, blob.cy_px]], dtype=np.float64).reshape(-1, 1, 2)
    out = cv2.undistortPoints(pts, camera.K, camera.D, R=R, P=P,
                              criteria=_UNDISTORT_CRITERIA).reshape(-1, 2)
    return RectifiedBlob(float(out[0, 0]), float(out[0, 1]), float(out[1, 0]), float(out[2, 0]),
                         blob.x0 <= 0, blob.x1 >= camera.width_px - 1)


def interpolate_ray(t_target_ns: int, prev: tuple[int, np.ndarray, np.ndarray] | None,
                    cur: tuple[int, np.ndarray, np.ndarray],
                    max_gap_ns: int) -> tuple[np.ndarray, np.ndarray]:
    """Move a camera ray (origin, unit direction) linearly to another capture time (seed 4.3.2).

    ``prev`` and ``cur`` are (t_ns, origin (3,), direction (3,)) of two successive right-camera
    rays in the robot frame. Their change moves ``cur`` to ``t_target_ns`` (the left capture
    time). Without ``prev``, or with one ``max_gap_ns`` or more older than ``cur`` (a frame was
    missed: the motion is no longer known) or not older at all, ``cur`` is returned. The step is
    clamped to one inter-frame interval so a late left frame cannot throw the ray far out.
    """
    t1, o1, d1 = cur
    if prev is None or not 0 < t1 - prev[0] < max_gap_ns:
        return o1, d1
    t0, o0, d0 = prev
    a = max(-1.0, min(1.0, (t_target_ns - t1) / (t1 - t0)))
    d = d1 + a * (d1 - d0)
    return o1 + a * (o1 - o0), d / np.linalg.norm(d)


class ClockOffsetEstimator:
    """The right camera's timestamp offset from the left's, from the images of a moving ball.

    The cameras' clocks are not the same clock: each stamp carries its camera's own offset
    (a few milliseconds), which no calibration board shows, since a board does not move. After
    rectification the ball lies on the same row in both images when both are taken at the same
    moment; moved to the left capture time along the right camera's last two rows, the right
    row still differs from the left by ``row_rate * offset`` (rows per second of the ball in the
    right image, times the offset). A least-squares line through (row rate, row difference)
    pairs gives the offset as its slope (the intercept takes up what the rectification leaves).
    Pairs fade with ``forget`` per pair, so a slow drift is followed. ``offset_ns`` is 0 until
    ``min_pairs`` pairs with a row rate of at least ``min_rate_pxps`` were seen, and never more
    than ``limit_ns``.
    """

    def __init__(self, min_rate_pxps: float = 30.0, min_pairs: int = 20, forget: float = 0.995,
                 limit_ns: int = 10_000_000) -> None:
        self.min_rate_pxps, self.min_pairs, self.forget, self.limit_ns = min_rate_pxps, min_pairs, forget, limit_ns
        self._n = self._sx = self._sy = self._sxx = self._sxy = 0.0
        self.pairs = 0
        self.offset_ns = 0

    def add(self, row_rate_pxps: float, row_diff_px: float) -> None:
        """One pair: the ball's row rate in the right image and left row minus moved right row."""
        if not abs(row_rate_pxps) >= self.min_rate_pxps or not math.isfinite(row_diff_px):
            return
        f = self.forget
        self._n, self._sx, self._sy = f * self._n + 1.0, f * self._sx + row_rate_pxps, f * self._sy + row_diff_px
        self._sxx = f * self._sxx + row_rate_pxps * row_rate_pxps
        self._sxy = f * self._sxy + row_rate_pxps * row_diff_px
        self.pairs += 1
        den = self._n * self._sxx - self._sx * self._sx
        if self.pairs >= self.min_pairs and den > 0.0:
            slope_s = (self._n * self._sxy - self._sx * self._sy) / den
            self.offset_ns = int(max(-self.limit_ns, min(self.limit_ns, round(slope_s * 1e9))))


def closest_point(o1: np.ndarray, d1: np.ndarray, o2: np.ndarray,
                  d2: np.ndarray) -> tuple[np.ndarray | None, float]:
    """Midpoint of the shortest segment between two rays (unit directions), and its length.

    (None, inf) when the rays are parallel or meet behind either origin.
    """
    w = o1 - o2
    b, d, e = float(d1 @ d2), float(d1 @ w), float(d2 @ w)
    den = 1.0 - b * b
    if den < 1e-12:
        return None, math.inf
    s1, s2 = (b * e - d) / den, (e - b * d) / den
    if s1 <= 0 or s2 <= 0:
        return None, math.inf
    p1, p2 = o1 + s1 * d1, o2 + s2 * d2
    return (p1 + p2) / 2.0, float(np.linalg.norm(p1 - p2))


def occlusion_side(left: RectifiedBlob, right: RectifiedBlob, min_diff_px: float = 2.0) -> str:
    """Which side of the ball is hidden, from the width difference of the two blobs.

    Rule: widths within ``min_diff_px`` mean no occlusion (the edges are only good to
    about a pixel each). An edge on the raw image border is clipped by the border: that
    side is the hidden one. Otherwise the occluder is nearer than the ball, so it has the
    larger disparity and the edge it makes moves further between the images than the
    ball's own edge: the side whose edge disparity is larger is hidden. Since
    W_l - W_r = d_right_edge - d_left_edge this is the seed's test on the widths: the
    ball is wider in the left image for an occlusion at the right.
    """
    diff = left.width_px - right.width_px
    if abs(diff) <= min_diff_px:
        return "none"
    clipped_left = left.touches_left or right.touches_left
    clipped_right = left.touches_right or right.touches_right
    if clipped_left != clipped_right:
        return "left" if clipped_left else "right"
    return "right" if diff > 0 else "left"


def corrected_right_u(left: RectifiedBlob, right: RectifiedBlob, side: str) -> float:
    """The seed's equation (10): the right centre of mass as if the left's part were visible.

    Rectangle model: with the right side hidden both blobs start at the ball's true left
    edge, so the centre moves by half the width difference, x_ccm = x_vcm + (W_l - W_r)/2;
    with the left side hidden the right edges are true and the sign flips.
    """
    half = (left.width_px - right.width_px) / 2.0
    if side == "right":
        return right.u_px + half
    if side == "left":
        return right.u_px - half
    return right.u_px


def triangulate(u_left_px: float, v_left_px: float, u_right_px: float, P1: np.ndarray,
                P2: np.ndarray) -> tuple[np.ndarray, float]:
    """Seed equations (8), (9): rectified left point and right u -> (p_rect (3,) m, disparity px).

    Disparity is d = u_L - u_R less the principal point offset of the two rectified
    cameras (zero with CALIB_ZERO_DISPARITY). Non-positive disparity gives NaNs.
    """
    f, cx, cy = P1[0, 0], P1[0, 2], P1[1, 2]
    baseline_m = -P2[0, 3] / P2[0, 0]
    d = (u_left_px - u_right_px) - (cx - P2[0, 2])
    if d <= 0.0:
        return np.full(3, np.nan), float(d)
    z = f * baseline_m / d
    return np.array([(u_left_px - cx) * z / f, (v_left_px - cy) * z / P1[1, 1], z]), float(d)


def head_point_from_rectified(p_rect: np.ndarray, rig: StereoRig) -> np.ndarray:
    """Left rectified frame (3,) -> head frame (3,): undo R1, then T_head_left."""
    p_left = rig.rectification()["R1"].T @ np.asarray(p_rect, dtype=np.float64)
    return g.apply(rig.T_head_left(), p_left)


def disparity_sigma_m(z_m: float, f_px: float, baseline_m: float, sigma_disp_px: float = 0.5) -> float:
    """Depth error from a disparity error (seed 4.3.2 quantisation): Z^2 / (f b) * sigma_d."""
    return z_m * z_m / (f_px * baseline_m) * sigma_disp_px


def stereo_fix(left: RectifiedBlob, right: RectifiedBlob, P1: np.ndarray, P2: np.ndarray,
               min_diff_px: float = 2.0) -> StereoFix:
    """Occlusion-corrected triangulation of one rectified blob pair (seed 4.3.3, 4.3.5)."""
    side = occlusion_side(left, right, min_diff_px)
    u_right = corrected_right_u(left, right, side)
    p, d = triangulate(left.u_px, left.v_px, u_right, P1, P2)
    return StereoFix(p, d, side)


def expected_diameter_px(distance_m: float, f_px: float, ball_radius_m: float) -> float:
    """Apparent diameter (px) of a ball seen near the optical axis: it spans 2 asin(R / D)."""
    if distance_m <= ball_radius_m:
        return math.inf
    return 2.0 * f_px * math.tan(math.asin(ball_radius_m / distance_m))
