"""The two ball locators of the seed (figures 11 and 12) as pure cores for the actors.

Both run colour filtering -> red improvement -> blob extraction -> best ball blob, then
their own geometry, and return a ``BallObservation`` in robot-local coordinates. Every
matrix, map and table that does not change per frame is built once in ``__init__``.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from kerberos.world.field import Color, FieldConfig
from kerberos.world.messages import MAX_LINE_POINTS, BallObservation, pack_points_mm
from kerberos.world.robot import RobotConfig
from kerberos.world.vision import fisheye as fe
from kerberos.world.vision import stereo as st
from kerberos.world.vision.blobs import Blob, best_ball_blob, find_blobs, red_improvement
from kerberos.world.vision.calibration import StereoCalibration
from kerberos.world.vision.candidates import BallClassifier, BallFinder
from kerberos.world.vision.colors import ColorTable, mask_from_lut
from kerberos.world.vision.fisheye_calib import FisheyeCalibration


_OPEN_KERNEL = np.ones((3, 3), np.uint8)
_LINE_KERNEL = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 9))


def not_seen(source: str, t_ns: int, seq: int, bearing_rad: float = 0.0, area_px: int = 0,
             miss: str = "no_blob") -> BallObservation:
    """An observation of a frame in which no ball was found (or that could not be used), and why."""
    return BallObservation(source=source, frame_seq=seq, t_ns=t_ns, seen=False, x_m=0.0, y_m=0.0, z_m=0.0,
                           distance_m=0.0, bearing_rad=bearing_rad, sigma_m=0.0, blob_area_px=area_px,
                           disparity_px=0.0, miss=miss)


def _max_range_m(field: FieldConfig) -> float:
    """Farther than any ball on the field can be from the keeper: the diagonal plus the goal."""
    return math.hypot(field.length_m + field.goal_depth_m, field.width_m)


class StereoBallLocator:
    """Seed 4.3.5: ball blob in both images -> rectified, synchronised, occlusion-corrected
    triangulation -> robot-local ball centre. Keeps the last right blob for the sync step."""

    def __init__(self, robot: RobotConfig, field: FieldConfig, table: ColorTable, *,
                 min_area_px: int = 6, min_roundness: float = 45.0, sigma_disp_px: float = 0.5,
                 frame_period_ns: int, min_occlusion_px: float = 2.0,
                 size_ratio: tuple[float, float] = (0.4, 2.5),
                 max_ray_gap_m: float = 0.02, max_ray_gap_rel: float = 0.01,
                 max_pan_rate_radps: float = 2.0, sync_free_ns: int = 5_000_000,
                 calibration: StereoCalibration | None = None,
                 classifier: BallClassifier | None = None) -> None:
        self.robot, self.field = robot, field
        # a measured rig (kerberos calibrate stereo) or the nominal one of the robot's geometry
        self.rig = calibration.stereo_rig() if calibration is not None else robot.stereo_rig()
        rect = self.rig.rectification()
        self._R1, self._R2, self._P1, self._P2 = rect["R1"], rect["R2"], rect["P1"], rect["P2"]
        self.f_px = float(self._P1[0, 0])
        self.baseline_m = float(-self._P2[0, 3] / self._P2[0, 0])
        self.max_range_m = _max_range_m(field)
        self._finder = BallFinder(table, min_area_px=min_area_px, min_roundness=min_roundness,
                                  classifier=classifier)
        self.min_area_px, self.min_roundness = min_area_px, min_roundness
        self.sigma_disp_px, self.min_occlusion_px = sigma_disp_px, min_occlusion_px
        self.max_gap_ns = 2 * frame_period_ns
        self.size_ratio = size_ratio
        self._prev_right: tuple[int, np.ndarray, np.ndarray] | None = None
        self._prev_right_row: tuple[int, float] | None = None  # (raw stamp, rectified row) of the last right blob
        self.clock = st.ClockOffsetEstimator()  # right stamps minus left stamps, learnt from moving balls
        self._Pinv1, self._Pinv2 = np.linalg.inv(self._P1[:, :3]), np.linalg.inv(self._P2[:, :3])
        self._T_head_left, self._T_head_right = self.rig.T_head_left(), self.rig.T_head_right()
        self.max_gap_m, self.max_gap_rel = max_ray_gap_m, max_ray_gap_rel
        self.max_pan_rate_radps, self.sync_free_ns = max_pan_rate_radps, sync_free_ns

    def ball_blob(self, bgr: np.ndarray) -> Blob | None:
        """Colour filter, red improvement, blobs, then the best ball blob (the seed's) or the
        classifier's choice among the candidates, of one raw image (H, W, 3)."""
        return self._finder.ball(bgr)

    def locate(self, left: np.ndarray, left_t_ns: int, right: np.ndarray, right_t_ns: int,
               pan_left_rad: float, pan_right_rad: float, seq: int,
               pan_rate_radps: float = 0.0) -> BallObservation:
        """Ball from one stereo pair (raw BGR uint8 images); ``t_ns`` of the result is the left capture.

        The two cameras are not synchronised and the head may pan between their captures,
        so each blob becomes a ray in the robot frame with the pan angle of its own
        capture; the right ray is moved to the left capture time along the right camera's
        last two rays (seed 4.3.2, "synchronization"), then the rays are intersected.
        A pair taken while the head turns faster than ``max_pan_rate_radps`` is smeared
        (seed 4.3.6) and a first sighting too far from the left capture cannot be
        synchronised: both give no observation.
        """
        blob_l, blob_r = self.ball_blob(left), self.ball_blob(right)
        prev, prev_row = self._prev_right, self._prev_right_row
        self._prev_right = self._prev_right_row = None
        raw_right_t_ns, right_t_ns = right_t_ns, right_t_ns - self.clock.offset_ns  # on the left camera's clock
        if blob_r is None or blob_l is None:
            return not_seen("stereo", left_t_ns, seq,
                            miss="no_blob" if blob_l is blob_r else "no_blob_left" if blob_l is None else "no_blob_right")
        if _cut_by_border(blob_l, left.shape) or _cut_by_border(blob_r, right.shape):
            # a ball cut by the image border has no trustworthy centre of mass; the seed's
            # correction (eq. 10) models occlusion by objects, and the fisheye sees it anyway
            return not_seen("stereo", left_t_ns, seq, area_px=blob_l.area_px, miss="border")
        rl = st.rectify_blob(blob_l, self.rig.left, self._R1, self._P1)
        rr = st.rectify_blob(blob_r, self.rig.right, self._R2, self._P2)
        self._learn_clock(rl.v_px, left_t_ns, rr.v_px, raw_right_t_ns, prev_row, pan_rate_radps)
        # widths within a pixel or two (or a fifth of the ball, for blur and noise) are no occlusion
        side = st.occlusion_side(rl, rr, max(self.min_occlusion_px, 0.2 * min(rl.width_px, rr.width_px)))
        u_right = st.corrected_right_u(rl, rr, side)
        ray_r = self._ray(u_right, rr.v_px, self._Pinv2, self._R2, self._T_head_right, pan_right_rad)
        self._prev_right = (right_t_ns, *ray_r)
        if abs(pan_rate_radps) > self.max_pan_rate_radps:
            return not_seen("stereo", left_t_ns, seq, area_px=blob_l.area_px, miss="pan_fast")
        synced = prev is not None and 0 < right_t_ns - prev[0] < self.max_gap_ns
        if not synced and abs(right_t_ns - left_t_ns) > self.sync_free_ns:
            return not_seen("stereo", left_t_ns, seq, area_px=blob_l.area_px, miss="unsynced")
        o_r, d_r = st.interpolate_ray(left_t_ns, prev, self._prev_right, self.max_gap_ns)
        o_l, d_l = self._ray(rl.u_px, rl.v_px, self._Pinv1, self._R1, self._T_head_left, pan_left_rad)
        p, gap = st.closest_point(o_l, d_l, o_r, d_r)
        if p is None:
            return not_seen("stereo", left_t_ns, seq, area_px=blob_l.area_px, miss="rays_apart")
        head = self.robot.T_robot_head(pan_left_rad)[:3, 3]
        dist = float(np.linalg.norm(p - head))
        # the same ball gives rays that meet; a blob far too big or small for its distance is not the ball
        seen_px = max(rl.width_px, blob_l.height_px)
        expected_px = st.expected_diameter_px(dist, self.f_px, self.field.ball_radius_m)
        lo, hi = self.size_ratio
        if gap > self.max_gap_m + self.max_gap_rel * dist:
            return not_seen("stereo", left_t_ns, seq, area_px=blob_l.area_px, miss="rays_apart")
        if dist > self.max_range_m or not lo * expected_px <= seen_px <= hi * expected_px:
            return not_seen("stereo", left_t_ns, seq, area_px=blob_l.area_px, miss="implausible")
        x, y, z = (float(c) for c in p)
        depth = float(d_l @ (p - o_l))  # along the left ray: what the disparity measures
        sigma = st.disparity_sigma_m(depth, self.f_px, self.baseline_m, self.sigma_disp_px)
        return BallObservation(source="stereo", frame_seq=seq, t_ns=left_t_ns, seen=True, x_m=x, y_m=y, z_m=z,
                               distance_m=dist, bearing_rad=math.atan2(y, x), sigma_m=sigma,
                               blob_area_px=blob_l.area_px,
                               disparity_px=self.f_px * self.baseline_m / (depth * float(d_l @ self._axis(pan_left_rad))))

    def _learn_clock(self, v_left: float, left_t_ns: int, v_right: float, right_t_ns: int,
                     prev_row: tuple[int, float] | None, pan_rate_radps: float) -> None:
        """Feed the clock offset estimator with this pair's rows (raw stamps: what it learns is
        their offset), while the head holds still; keep this right row for the next pair."""
        self._prev_right_row = (right_t_ns, v_right)
        if prev_row is None or not 0 < right_t_ns - prev_row[0] < self.max_gap_ns or abs(pan_rate_radps) > 0.05:
            return
        rate = (v_right - prev_row[1]) / ((right_t_ns - prev_row[0]) / 1e9)
        self.clock.add(rate, v_left - (v_right + rate * (left_t_ns - right_t_ns) / 1e9))

    def _axis(self, pan_rad: float) -> np.ndarray:
        """The left camera's optical axis in the robot frame."""
        return (self.robot.T_robot_head(pan_rad) @ self._T_head_left)[:3, 2]

    def _ray(self, u: float, v: float, P_inv: np.ndarray, R: np.ndarray, T_head_cam: np.ndarray,
             pan_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """Rectified pixel -> (origin, unit direction) in the robot frame at that pan angle."""
        d_cam = R.T @ (P_inv @ np.array([u, v, 1.0]))
        T = self.robot.T_robot_head(pan_rad) @ T_head_cam
        d = T[:3, :3] @ d_cam
        return T[:3, 3], d / np.linalg.norm(d)


def _cut_by_border(blob: Blob, shape: tuple[int, ...]) -> bool:
    h, w = shape[:2]
    return blob.x0 <= 0 or blob.y0 <= 0 or blob.x1 >= w - 1 or blob.y1 >= h - 1


class FisheyeBallLocator:
    """Seed 4.4.2: ball blob in the fisheye image -> ray -> floor point, robot-local."""

    def __init__(self, robot: RobotConfig, field: FieldConfig, table: ColorTable, *,
                 min_area_px: int = 3, min_roundness: float = 40.0, sigma_px: float = 0.5,
                 area_ratio: tuple[float, float] = (0.25, 8.0), body_margin_m: float = 0.0,
                 air_radius: tuple[float, float] = (1.06, 0.6), size_rel_sigma: float = 0.015,
                 calibration: FisheyeCalibration | None = None, robots: bool = True,
                 robot_table: ColorTable | None = None, robot_min_area_px: int = 12,
                 robot_half_size_m: float = 0.225, robot_merge_m: float = 0.45, robot_range_m: float = 6.0,
                 robot_body_margin_m: float = 0.05, lines: bool = True, line_range_m: float = 4.0,
                 line_contrast: float = 40.0, line_max_points: int = MAX_LINE_POINTS) -> None:
        """``air_radius`` (ratio, pixels): a blob whose radius (sqrt(area / pi)) is more than
        ratio times a floor ball's at its floor point plus the pixels is a ball in the air, placed
        by its size. Measured: rendered balls on the floor are within 3 % of the expected radius
        (p5-p95), blobs of drawn discs half a pixel larger; a ball 0.2 m above rolling height is
        11-13 % larger, 0.35 m above 27 %. ``size_rel_sigma``: that distance's error, relative
        (rendered balls 0.25-0.6 m high: 0.5-2.4 % at p95), to which a quarter pixel of the
        radius is added (a segmentation that draws the ball half a pixel large).

        ``robots``: also find the other robots in the frame (``fe.robot_footprints``): black and
        marker-coloured (``robot_table``'s BLACK, CYAN, MAGENTA; the HSV table's by default, since a
        table calibrated for the ball need not know them) blobs of ``robot_min_area_px`` or more
        after an opening, whose floor lies within ``robot_range_m``, not seeing the own body (its
        top face grown by ``robot_body_margin_m``); a robot's centre ``robot_half_size_m`` (half the
        rules' 45 cm side) behind its nearest edge.

        ``lines``: also the floor points of the field's white lines within ``line_range_m``
        (``line_points``), at most ``line_max_points``, for the RPS's self-localisation
        (``kerberos.world.localization``): pixels brighter in their darkest channel (white, not
        the carpet's green, a goal's blue or the ball's orange) than the opening of a 9 x 9 disc
        around them by ``line_contrast`` (a top-hat: a thin bright line, not a wide white wall)."""
        self.robot, self.field = robot, field
        # a calibrated OpenCV model and pose, or the drawing's; the seed's polar model
        # replaces only the last step (pixel -> floor point), masks come from the model
        opencv = calibration is not None and calibration.kind == "opencv"
        self.model = calibration.model if opencv else robot.fisheye_model()
        self.T_robot_cam = calibration.T_robot_cam if opencv else robot.T_robot_fisheye()
        self.polar = calibration.polar if calibration is not None and calibration.kind == "polar" else None
        self.max_range_m = _max_range_m(field)
        self.min_area_px, self.min_roundness = min_area_px, min_roundness
        self.sigma_px, self.area_ratio = sigma_px, area_ratio
        self.air_radius, self.size_rel_sigma = air_radius, size_rel_sigma
        self._half_body = (robot.body_length_m / 2.0 + body_margin_m, robot.body_width_m / 2.0 + body_margin_m)
        self._ball_lut = table.color_lut(Color.ORANGE)
        rays = fe.robot_rays(self.model.pixel_rays(), self.T_robot_cam)  # (H, W, 3), NaN outside the lens
        origin = self.T_robot_cam[:3, 3]
        ground, hit = fe.ground_points(rays, origin, field.ball_radius_m, self.max_range_m)
        lens = np.all(np.isfinite(rays), axis=-1)
        # pixels whose floor point is under the robot see the robot itself, never the ball
        self.valid = (lens & ~(hit & self._in_body(ground[..., 0], ground[..., 1]))).astype(np.uint8)
        self.expected_area_px = fe.expected_ball_area_px(rays, origin, field.ball_radius_m, self.max_range_m)
        self.metres_per_px = fe.ground_metres_per_pixel(ground)
        self.sr_per_px = fe.solid_angle_per_pixel(rays)
        self._origin = origin
        self.robots, self.lines = robots, lines
        self._robot_args = (robot_min_area_px, robot_half_size_m, robot_merge_m)
        self._line_contrast, self._line_max = line_contrast, line_max_points
        if robots or lines:
            # a robot is black with its team's marker band around it: both, so that the band does
            # not split it into two blobs (the part above the band maps to floor far behind it)
            t = robot_table or ColorTable.from_hsv()
            self._dark_lut = np.maximum.reduce([t.color_lut(c) for c in (Color.BLACK, Color.CYAN, Color.MAGENTA)])
            floor, on_floor = fe.ground_points(rays, origin, 0.0, max(robot_range_m, line_range_m))
            # the own body, seen from above the lens: a ray that meets the body's top face within
            # its footprint (grown by the margin) sees the body, never the floor beyond
            top, _ = fe.ground_points(rays, origin, robot.body_height_m, robot_range_m)
            m = robot_body_margin_m
            with np.errstate(invalid="ignore"):
                own = (np.abs(top[..., 0]) <= self._half_body[0] + m) & (np.abs(top[..., 1]) <= self._half_body[1] + m)
            usable = lens & on_floor & ~own
            self._floor_xy = np.where(usable[..., None], floor, 0.0).astype(np.float32)
            self._floor_range = np.where(usable, np.hypot(floor[..., 0], floor[..., 1]), np.inf).astype(np.float32)
            self._robot_valid = (usable & (self._floor_range <= robot_range_m)).astype(np.uint8)
            line_px = usable & (self._floor_range <= line_range_m)
            self._line_flat = np.flatnonzero(line_px)  # row-major order
            self._line_xy = self._floor_xy.reshape(-1, 2)[self._line_flat]  # (k, 2)

    def _in_body(self, x_m, y_m):
        with np.errstate(invalid="ignore"):
            return (np.abs(x_m) <= self._half_body[0]) & (np.abs(y_m) <= self._half_body[1])

    def _plausible(self, blob: Blob) -> bool:
        """Size for where it is: a far ball is a few pixels, a near one hundreds."""
        expected = self.expected_area_px[int(round(blob.cy_px)), int(round(blob.cx_px))]
        if not np.isfinite(expected):  # above the horizon: a ball in the air, any size
            return True
        lo, hi = self.area_ratio
        return lo * expected <= blob.area_px <= hi * expected

    def ball_blob(self, bgr: np.ndarray) -> Blob | None:
        """Colour filter (lens and own body masked), red improvement, blobs, best ball blob."""
        mask = red_improvement(mask_from_lut(self._ball_lut, bgr) & self.valid)
        blobs = [b for b in find_blobs(mask, self.min_area_px) if self._plausible(b)]
        return best_ball_blob(blobs, self.min_area_px, self.min_roundness)

    def robot_positions(self, img: np.ndarray) -> tuple[tuple[float, float], ...]:
        """The other robots in one fisheye image: footprint centres, robot frame, nearest first."""
        if not self.robots:
            return ()
        dark = mask_from_lut(self._dark_lut, img) & self._robot_valid
        # a robot is a solid blob; the sensor's noise in the black around the lens circle (which a
        # calibrated model may place inside it) is specks, which the opening takes out
        dark = cv2.morphologyEx(dark, cv2.MORPH_OPEN, _OPEN_KERNEL)
        return fe.robot_footprints(dark, self._floor_xy, self._floor_range, *self._robot_args, max_robots=8)

    def line_points(self, img: np.ndarray) -> np.ndarray:
        """Floor points (robot frame, (k, 2) float32) of the white lines in one fisheye image,
        at most ``line_max_points``, spread evenly over the line pixels found."""
        if not self.lines:
            return np.empty((0, 2), np.float32)
        b, g, r = cv2.split(img)
        darkest = cv2.min(cv2.min(b, g), r)  # (numpy's min over the channels takes 30 times as long)
        hat = cv2.morphologyEx(darkest, cv2.MORPH_TOPHAT, _LINE_KERNEL)
        on = np.flatnonzero(np.take(hat, self._line_flat) > self._line_contrast)
        if len(on) > self._line_max:
            on = on[np.linspace(0, len(on) - 1, self._line_max).astype(np.intp)]
        return self._line_xy[on]

    def locate(self, img: np.ndarray, t_ns: int, seq: int) -> BallObservation:
        """The ball, the other robots (``robot_positions``) and the lines (``line_points``) in one
        fisheye image."""
        obs = self.locate_ball(img, t_ns, seq)
        found = self.robot_positions(img)
        lines = self.line_points(img)
        extra = {}
        if found:
            extra["obstacles_xy_m"] = found
        if len(lines):
            extra["lines_xy_mm"] = pack_points_mm(lines)
        return dataclasses.replace(obs, **extra) if extra else obs

    def locate_ball(self, img: np.ndarray, t_ns: int, seq: int) -> BallObservation:
        """Ball from one fisheye image (H, W, 3) BGR uint8.

        A ball on the floor is where its pixel's ray meets the floor (seed 4.4.2). A ball in the
        air projects there too far out, and looks bigger than a ball lying at that floor point:
        a blob larger by ``air_radius``, or above the horizon, is placed along its ray at the
        distance its size gives. (With the seed's polar model there is no ray: above its
        measured curve only the bearing is known, and the result is not seen, with ``bearing_rad``.)
        """
        blob = self.ball_blob(img)
        if blob is None:
            return not_seen("fisheye", t_ns, seq)
        if self.polar is not None:
            return self._locate_polar(blob, t_ns, seq)
        fix = fe.fisheye_fix(self.model, self.T_robot_cam, blob.cx_px, blob.cy_px,
                             self.field.ball_radius_m, self.max_range_m)
        if fix is None:
            return not_seen("fisheye", t_ns, seq, area_px=blob.area_px, miss="outside_lens")
        iy, ix = int(round(blob.cy_px)), int(round(blob.cx_px))
        radius_px, floor_radius_px = math.sqrt(blob.area_px / math.pi), math.sqrt(self.expected_area_px[iy, ix] / math.pi)
        if not fix.on_ground or radius_px > self.air_radius[0] * floor_radius_px + self.air_radius[1]:
            return self._locate_by_size(blob, fix.bearing_rad, iy, ix, t_ns, seq, above_horizon=not fix.on_ground)
        if self._in_body(fix.x_m, fix.y_m):
            return not_seen("fisheye", t_ns, seq, area_px=blob.area_px, miss="in_body")
        sigma = self.sigma_px * float(self.metres_per_px[int(round(blob.cy_px)), int(round(blob.cx_px))])
        return BallObservation(source="fisheye", frame_seq=seq, t_ns=t_ns, seen=True, x_m=fix.x_m, y_m=fix.y_m,
                               z_m=self.field.ball_radius_m, distance_m=fix.range_m, bearing_rad=fix.bearing_rad,
                               sigma_m=sigma if math.isfinite(sigma) else 0.0, blob_area_px=blob.area_px,
                               disparity_px=0.0)

    def _locate_by_size(self, blob: Blob, bearing_rad: float, iy: int, ix: int, t_ns: int, seq: int,
                        above_horizon: bool) -> BallObservation:
        """A ball in the air: along its pixel's ray, as far as its apparent area says (above the
        horizon, near the lens's rim, three times less sure: 10 % at the median, measured)."""
        r = self.field.ball_radius_m
        dist = fe.distance_from_area(blob.area_px, float(self.sr_per_px[iy, ix]), r)
        ray = fe.pixel_ray(self.model, self.T_robot_cam, blob.cx_px, blob.cy_px)
        if dist is None or ray is None or dist > self.max_range_m:
            return not_seen("fisheye", t_ns, seq, bearing_rad=bearing_rad, area_px=blob.area_px, miss="in_air")
        x, y, z = (float(c) for c in self._origin + dist * ray)
        if z < r or self._in_body(x, y):  # bigger than a ball at rest, yet not above the floor: not the ball
            return not_seen("fisheye", t_ns, seq, bearing_rad=bearing_rad, area_px=blob.area_px, miss="implausible")
        return BallObservation(source="fisheye", frame_seq=seq, t_ns=t_ns, seen=True, x_m=x, y_m=y, z_m=z,
                               distance_m=math.hypot(x, y), bearing_rad=math.atan2(y, x),
                               sigma_m=dist * (self.size_rel_sigma + 0.25 / math.sqrt(blob.area_px / math.pi))
                               * (3.0 if above_horizon else 1.0),
                               blob_area_px=blob.area_px, disparity_px=0.0)

    def _locate_polar(self, blob: Blob, t_ns: int, seq: int) -> BallObservation:
        """Seed 4.4.2: bearing from the image centre, range from the measured curve."""
        fix = self.polar.locate(blob.cx_px, blob.cy_px)
        if fix is None:  # beyond the farthest measured ball: in the air, or too far to trust
            bearing = self.polar.bearing_offset_rad + self.polar.handedness * math.atan2(
                blob.cy_px - self.polar.cy_px, blob.cx_px - self.polar.cx_px)
            return not_seen("fisheye", t_ns, seq, bearing_rad=math.remainder(bearing, 2 * math.pi),
                            area_px=blob.area_px, miss="in_air")
        x, y, rng = fix
        if self._in_body(x, y):
            return not_seen("fisheye", t_ns, seq, area_px=blob.area_px, miss="in_body")
        sigma = self.sigma_px * float(self.metres_per_px[int(round(blob.cy_px)), int(round(blob.cx_px))])
        return BallObservation(source="fisheye", frame_seq=seq, t_ns=t_ns, seen=True, x_m=x, y_m=y,
                               z_m=self.field.ball_radius_m, distance_m=rng, bearing_rad=math.atan2(y, x),
                               sigma_m=sigma if math.isfinite(sigma) else 0.0, blob_area_px=blob.area_px,
                               disparity_px=0.0)
