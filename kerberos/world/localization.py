"""Self-localisation from the field's lines (seed 4.4.1 and 7.2.1): odometry corrected by vision.

The seed's keeper relied on odometry alone and its authors named a vision localisation "the
biggest priority point for the further development of Kerberos" (4.4.1): "the local view of
the lines of the field is fitted into a global map of the field". That is what this does, in
the way today's teams do it (the distance-map fit of the lines' points, as in Lauer, Lange and
Riedmiller's MSL localisation, 2005, rather than a Hough transform):

- ``FieldLineMap``: the field's white lines from the rules (``FieldConfig``), drawn once at
  start-up as centre lines on a grid, and for every cell the distance to the nearest line and
  its gradient (``cv2.distanceTransform``).
- ``fit_pose``: the floor points of the white-line pixels one fisheye frame saw (robot-local,
  ``kerberos.world.vision.locate``) are placed on the field with a prior pose and the pose is
  moved until they lie on lines: Gauss-Newton with Cauchy weights (a point far from every
  line, a wall's edge or a robot's marker, weighs little), a few iterations over a few hundred
  points, vectorised. Its information matrix says which directions the lines seen fix (the
  penalty area's front line alone fixes x and the heading, not y).
- ``OdometryFix``: the correction from the odometry's frame to the field's, a rigid motion about
  the keeper's home, kept by a Kalman filter. Odometry drifts as the keeper drives (its
  uncertainty grows with the distance driven and the turn); each fit is a measurement of the
  correction with the fit's covariance, gated, and the correction moves by a few millimetres a
  frame at most, so a ball's track never sees the keeper jump. The drive keeps its own
  odometry (the wheels' frame); the RPS turns every pose it uses into the field's frame and the
  planner turns its targets back into the odometry's.

Pure: no I/O, time passed in.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np

from kerberos.world.field import FieldConfig
from kerberos.world.geometry import wrap_angle


@dataclass(frozen=True, slots=True)
class LocalizationConfig:
    """The line fit and the correction's filter (``rps.localization``)."""

    enabled: bool = True
    map_res_m: float = 0.01  # the line map's grid
    robust_m: float = 0.05  # Cauchy scale of a point's distance to its line
    inlier_m: float = 0.04  # a point this near a line after the fit lies on it
    iterations: int = 5  # Gauss-Newton steps at most (from the last frame's pose: two or three do)
    min_points: int = 20  # on the field inside the border margin
    min_inliers: int = 15
    min_inlier_share: float = 0.5
    border_margin_m: float = 0.2  # points this near the border or beyond (walls, the goals) are not used
    independent_points: float = 10.0  # the fit's points are not independent errors: its covariance as for this many
    min_sigma_m: float = 0.01  # a point's error at least this
    start_sigma_m: float = 0.05  # where the keeper is put at the start: this sure
    start_sigma_deg: float = 2.0
    drift_per_m: float = 0.05  # odometry's error grows by this (1 sigma) per metre driven
    drift_deg_per_m: float = 3.0  # and its heading by this per metre driven (build 2001 in the simulator: about 2 a metre, traced)
    drift_deg_per_deg: float = 0.02  # and per degree turned
    gate_chi2: float = 16.3  # 3 degrees of freedom, 0.1 %
    reopen_after: int = 50  # refused fits in a row: the correction is thought lost, its uncertainty reset
    max_step_m: float = 0.004  # per fit the correction moves at most this far
    max_step_deg: float = 0.15  # and turns at most this
    # lost (pushed, or put down far off its spot): after this many fisheye frames in a row with no
    # fit taken, the poses around the odometry's are searched (0: never)
    relocalise_after: int = 25
    search_m: float = 0.6  # that far along x and y
    search_deg: float = 24.0  # and turned that far
    search_every: int = 5  # while lost, a search every this many frames (one costs a few fits)
    search_keep: int = 3  # the best-scoring poses of the grid refined by the fit
    relocalise_share: float = 0.6  # a found pose puts this share of the usable points on lines
    relocalise_min_inliers: int = 30
    relocalise_agree_m: float = 0.05  # two searches in a row find the same pose within this
    relocalise_agree_deg: float = 2.0

    def __post_init__(self) -> None:
        for name in ("map_res_m", "robust_m", "inlier_m", "independent_points", "min_sigma_m", "start_sigma_m",
                     "start_sigma_deg", "gate_chi2", "max_step_m", "max_step_deg", "search_m", "search_deg",
                     "relocalise_agree_m", "relocalise_agree_deg"):
            if not getattr(self, name) > 0:
                raise ValueError(f"rps.localization.{name} must be > 0, got {getattr(self, name)}")
        for name in ("drift_per_m", "drift_deg_per_m", "drift_deg_per_deg", "border_margin_m"):
            if getattr(self, name) < 0:
                raise ValueError(f"rps.localization.{name} must be >= 0, got {getattr(self, name)}")
        if self.iterations < 1 or self.min_points < 3 or self.min_inliers < 3 or self.reopen_after < 1:
            raise ValueError("rps.localization: need iterations >= 1, min_points and min_inliers >= 3, reopen_after >= 1")
        if not 0.0 <= self.min_inlier_share <= 1.0:
            raise ValueError(f"rps.localization.min_inlier_share must be in [0, 1], got {self.min_inlier_share}")
        if not 0.0 < self.relocalise_share <= 1.0:
            raise ValueError(f"rps.localization.relocalise_share must be in (0, 1], got {self.relocalise_share}")
        if self.relocalise_after < 0 or self.search_every < 1 or self.search_keep < 1 or self.relocalise_min_inliers < 3:
            raise ValueError("rps.localization: need relocalise_after >= 0, search_every and search_keep >= 1, "
                             "relocalise_min_inliers >= 3")


def line_segments(field: FieldConfig) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The white lines' centre lines (field frame, metres): outer lines, centre line, penalty areas.

    The rules' lines lie inside what they bound: the outer lines' outer edge on the border, the
    penalty area's lines inside the area.
    """
    hl, hw, lw = field.half_length_m, field.half_width_m, field.line_width_m
    h = lw / 2.0
    segs = []
    for s in (-1.0, 1.0):
        segs.append(((-hl, s * (hw - h)), (hl, s * (hw - h))))  # touch line
        segs.append(((s * (hl - h), -hw), (s * (hl - h), hw)))  # goal line
        x_goal, x_front = s * hl, s * (hl - field.penalty_area_depth_m)
        pw = field.penalty_area_width_m / 2.0
        for side in (-1.0, 1.0):
            segs.append(((x_goal, side * (pw - h)), (x_front + s * h, side * (pw - h))))
        segs.append(((x_front + s * h, -pw), (x_front + s * h, pw)))  # front line
    segs.append(((0.0, -hw), (0.0, hw)))  # centre line
    return segs


class FieldLineMap:
    """Distance (m) from any floor point to the nearest white line, and its gradient, on a grid."""

    def __init__(self, field: FieldConfig, res_m: float = 0.01, margin_m: float = 0.5) -> None:
        self.field, self.res_m = field, res_m
        self.x0, self.y0 = -field.half_length_m - margin_m, -field.half_width_m - margin_m
        w = int(math.ceil((field.length_m + 2 * margin_m) / res_m)) + 1
        h = int(math.ceil((field.width_m + 2 * margin_m) / res_m)) + 1
        img = np.full((h, w), 255, np.uint8)
        sh = 4  # sub-pixel bits of cv2's drawing

        def px(x: float, y: float) -> tuple[int, int]:
            return round((x - self.x0) / res_m * (1 << sh)), round((y - self.y0) / res_m * (1 << sh))

        for a, b in line_segments(field):
            cv2.line(img, px(*a), px(*b), 0, 1, cv2.LINE_8, sh)
        r = (field.centre_circle_radius_m - field.line_width_m / 2.0) / res_m
        cv2.circle(img, px(0.0, 0.0), round(r * (1 << sh)), 0, 1, cv2.LINE_8, sh)
        dist = cv2.distanceTransform(img, cv2.DIST_L2, cv2.DIST_MASK_PRECISE).astype(np.float64) * res_m
        gy, gx = np.gradient(dist, res_m)
        # (h * w, 3): distance and gradient of a cell in one row, one lookup for all three
        self.table = np.stack([dist, gx, gy], axis=-1).astype(np.float32).reshape(-1, 3)
        self.dist_flat = np.ascontiguousarray(self.table[:, 0])  # the distance alone (a search scores many poses)
        self.shape = (h, w)
        self._x0_cells, self._y0_cells = self.x0 / res_m - 0.5, self.y0 / res_m - 0.5

    def lookup(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(distance, d/dx, d/dy) at field points (the nearest cell; a point off the grid, which
        lies far off every line anyway, gets some cell of the grid's edge rows)."""
        v = np.take(self.table, self._cells(x_m, y_m), axis=0, mode="clip")
        return v[:, 0], v[:, 1], v[:, 2]

    def distance(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """The distance alone at field points, as ``lookup``."""
        return np.take(self.dist_flat, self._cells(x_m, y_m), mode="clip")

    def _cells(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        inv = 1.0 / self.res_m
        j = np.floor(x_m * inv - self._x0_cells).astype(np.intp)
        i = np.floor(y_m * inv - self._y0_cells).astype(np.intp)
        np.clip(j, 0, self.shape[1] - 1, out=j)
        return i * self.shape[1] + j


@dataclass(frozen=True, slots=True)
class PoseFit:
    """The pose that puts one frame's line points on the field's lines."""

    x_m: float
    y_m: float
    theta_rad: float
    cov: np.ndarray  # (3, 3): x, y, theta
    points: int
    inliers: int
    rms_m: float  # of the inliers


def usable_points(lines: FieldLineMap, local_xy: np.ndarray, prior: tuple[float, float, float],
                  border_margin_m: float) -> np.ndarray:
    """The points that the prior places on the field, away from its border (walls and goals)."""
    x, y, th = prior
    c, s = math.cos(th), math.sin(th)
    qx = x + c * local_xy[:, 0] - s * local_xy[:, 1]
    qy = y + s * local_xy[:, 0] + c * local_xy[:, 1]
    f = lines.field
    keep = (np.abs(qx) < f.half_length_m - border_margin_m) & (np.abs(qy) < f.half_width_m - border_margin_m)
    return local_xy[keep]


def fit_pose(lines: FieldLineMap, local_xy: np.ndarray, prior: tuple[float, float, float],
             cfg: LocalizationConfig) -> PoseFit | None:
    """Gauss-Newton with Cauchy weights from ``prior``; None with too few points on lines."""
    p = usable_points(lines, np.asarray(local_xy, np.float64).reshape(-1, 2), prior, cfg.border_margin_m)
    n = len(p)
    if n < cfg.min_points:
        return None
    x, y, th = prior
    c2 = cfg.robust_m ** 2
    for _ in range(cfg.iterations):
        c, s = math.cos(th), math.sin(th)
        rx, ry = c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]
        d, gx, gy = lines.lookup(x + rx, y + ry)
        w = 1.0 / (1.0 + d * d / c2)
        jac = np.stack([gx, gy, gx * -ry + gy * rx], axis=1)
        jw = jac * w[:, None]
        step = -_solve3(jw.T @ jac + _RIDGE, jw.T @ d)
        x, y, th = x + step[0], y + step[1], th + step[2]
        if abs(step[0]) + abs(step[1]) < 1e-3 and abs(step[2]) < 1e-3:  # a millimetre, 0.06 degrees
            break
    c, s = math.cos(th), math.sin(th)
    rx, ry = c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]
    d, gx, gy = lines.lookup(x + rx, y + ry)
    inl = d < cfg.inlier_m
    k = int(inl.sum())
    if k < cfg.min_inliers or k < cfg.min_inlier_share * n:
        return None
    jac = np.stack([gx, gy, gx * -ry + gy * rx], axis=1)[inl]
    hess = jac.T @ jac
    rms = float(np.sqrt(np.mean(d[inl] ** 2)))
    sigma2 = max(rms, cfg.min_sigma_m) ** 2 * k / cfg.independent_points
    cov = sigma2 * np.linalg.inv(hess + _RIDGE)
    return PoseFit(float(x), float(y), float(wrap_angle(th)), cov, n, k, rms)


_RIDGE = 1e-6 * np.eye(3)  # keeps a step finite along a direction no line fixes


def search_pose(lines: FieldLineMap, local_xy: np.ndarray, around: tuple[float, float, float],
                cfg: LocalizationConfig) -> PoseFit | None:
    """The pose near ``around`` (within ``search_m`` and ``search_deg``) that puts the most
    points on lines, for a keeper whose pose is lost; None unless one pose clearly does.

    Every pose of a grid (steps of 0.25 m and 10 degrees, within the fit's reach) is scored at
    once by the Cauchy weights of a subset of the points; the best ``search_keep`` poses at least
    a grid step apart are refined by ``fit_pose``. A found pose must put ``relocalise_share`` of
    the points it uses on lines, and no other refined pose (0.15 m or 5 degrees apart) may do
    nearly as well: a view that two poses explain is no answer.
    """
    p = np.asarray(local_xy, np.float64).reshape(-1, 2)
    if len(p) < cfg.min_points:
        return None
    step_m, step_rad = 0.25, math.radians(10.0)
    off = np.arange(-cfg.search_m, cfg.search_m + 1e-9, step_m)
    off -= off.mean()
    dth = np.arange(-math.radians(cfg.search_deg), math.radians(cfg.search_deg) + 1e-9, step_rad)
    dth -= dth.mean()
    gx, gy, gt = (g.ravel() for g in np.meshgrid(around[0] + off, around[1] + off, around[2] + dth, indexing="ij"))
    q = p[:: max(1, len(p) // 80)]  # 80 points score a pose as well as all of them
    c, s = np.cos(gt)[:, None], np.sin(gt)[:, None]
    qx = gx[:, None] + c * q[:, 0] - s * q[:, 1]
    qy = gy[:, None] + s * q[:, 0] + c * q[:, 1]
    d = lines.distance(qx.ravel(), qy.ravel()).reshape(qx.shape)
    f = lines.field
    inside = (np.abs(qx) < f.half_length_m - cfg.border_margin_m) & (np.abs(qy) < f.half_width_m - cfg.border_margin_m)
    score = np.where(inside, 1.0 / (1.0 + d * d / cfg.robust_m ** 2), 0.0).sum(axis=1)
    picked: list[int] = []
    for i in np.argsort(score)[::-1]:  # the best, each at least a grid step from those before
        if all(abs(gx[i] - gx[j]) > step_m / 2 or abs(gy[i] - gy[j]) > step_m / 2
               or abs(gt[i] - gt[j]) > step_rad / 2 for j in picked):
            picked.append(int(i))
            if len(picked) == cfg.search_keep:
                break
    deep = dataclasses.replace(cfg, iterations=max(cfg.iterations, 8))
    found: list[PoseFit] = []
    for i in picked:
        fit = fit_pose(lines, p, (float(gx[i]), float(gy[i]), float(gt[i])), deep)
        if fit is not None and fit.inliers >= cfg.relocalise_min_inliers and fit.inliers >= cfg.relocalise_share * fit.points:
            found.append(fit)
    if not found:
        return None
    found.sort(key=lambda r: (-r.inliers, r.rms_m))
    top = found[0]
    for other in found[1:]:
        apart = (math.hypot(other.x_m - top.x_m, other.y_m - top.y_m) > 0.15
                 or abs(wrap_angle(other.theta_rad - top.theta_rad)) > math.radians(5.0))
        if apart and other.inliers >= 0.9 * top.inliers:
            return None
    return top


def _solve3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x = b`` for a symmetric 3 x 3 ``a`` by its adjugate (numpy's solve costs more than the fit's
    arithmetic on a few hundred points)."""
    (a00, a01, a02), (_, a11, a12), (_, _, a22) = a.tolist()
    c00, c01, c02 = a11 * a22 - a12 * a12, a02 * a12 - a01 * a22, a01 * a12 - a02 * a11
    c11, c12, c22 = a00 * a22 - a02 * a02, a01 * a02 - a00 * a12, a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    b0, b1, b2 = b.tolist()
    return np.array([c00 * b0 + c01 * b1 + c02 * b2, c01 * b0 + c11 * b1 + c12 * b2,
                     c02 * b0 + c12 * b1 + c22 * b2]) / det


class OdometryFix:
    """The odometry's frame to the field's: a rigid motion about ``pivot`` (the keeper's home),
    kept by a Kalman filter over (dx_m, dy_m, dtheta_rad).

    ``to_field`` of an odometry pose is the pose on the field; ``to_odometry`` the inverse (for
    the drive's targets). ``drove`` grows the uncertainty with the odometry's motion; ``update``
    takes one ``PoseFit`` made at an odometry pose.
    """

    def __init__(self, pivot: tuple[float, float], cfg: LocalizationConfig) -> None:
        self.pivot, self.cfg = pivot, cfg
        self.c = np.zeros(3)
        self.P = np.diag([cfg.start_sigma_m ** 2, cfg.start_sigma_m ** 2, math.radians(cfg.start_sigma_deg) ** 2])
        self.refused_in_a_row = 0
        self.untaken_in_a_row = 0  # fits refused or not made: a lost pose, when it lasts
        self._candidate: tuple[float, float, float] | None = None  # the correction the last search said
        self.counts = {"fits_used": 0, "fits_refused": 0, "fits_none": 0, "reopened": 0, "searches": 0,
                       "relocalised": 0}

    @staticmethod
    def apply(c: tuple[float, float, float], pivot: tuple[float, float],
              pose: tuple[float, float, float]) -> tuple[float, float, float]:
        """An odometry pose on the field under correction ``c``."""
        dx, dy, dth = c
        rx, ry = pose[0] - pivot[0], pose[1] - pivot[1]
        cs, sn = math.cos(dth), math.sin(dth)
        return pivot[0] + cs * rx - sn * ry + dx, pivot[1] + sn * rx + cs * ry + dy, wrap_angle(pose[2] + dth)

    @staticmethod
    def invert(c: tuple[float, float, float], pivot: tuple[float, float],
               pose: tuple[float, float, float]) -> tuple[float, float, float]:
        """A field pose in the odometry's frame under correction ``c``."""
        dx, dy, dth = c
        rx, ry = pose[0] - pivot[0] - dx, pose[1] - pivot[1] - dy
        cs, sn = math.cos(-dth), math.sin(-dth)
        return pivot[0] + cs * rx - sn * ry, pivot[1] + sn * rx + cs * ry, wrap_angle(pose[2] - dth)

    @property
    def correction(self) -> tuple[float, float, float]:
        return float(self.c[0]), float(self.c[1]), float(self.c[2])

    def to_field(self, pose: tuple[float, float, float]) -> tuple[float, float, float]:
        return self.apply(self.correction, self.pivot, pose)

    def drove(self, distance_m: float, turn_rad: float) -> None:
        """The odometry moved: its error since the last fit grows."""
        q = self.cfg
        s_xy = q.drift_per_m * abs(distance_m)
        s_th = math.radians(q.drift_deg_per_m) * abs(distance_m) + q.drift_deg_per_deg * abs(turn_rad)
        self.P += np.diag([s_xy ** 2, s_xy ** 2, s_th ** 2])

    def measurement(self, odo_pose: tuple[float, float, float], fit: PoseFit) -> tuple[np.ndarray, np.ndarray]:
        """The correction a fit at ``odo_pose`` says, and its covariance."""
        dth = wrap_angle(fit.theta_rad - odo_pose[2])
        rx, ry = odo_pose[0] - self.pivot[0], odo_pose[1] - self.pivot[1]
        cs, sn = math.cos(dth), math.sin(dth)
        z = np.array([fit.x_m - self.pivot[0] - (cs * rx - sn * ry), fit.y_m - self.pivot[1] - (sn * rx + cs * ry), dth])
        a = np.eye(3)
        a[0, 2], a[1, 2] = sn * rx + cs * ry, -(cs * rx - sn * ry)  # d(dx, dy) / d(theta of the fit)
        return z, a @ fit.cov @ a.T

    def update(self, odo_pose: tuple[float, float, float], fit: PoseFit | None) -> bool:
        """Take one fit made with the keeper at ``odo_pose`` (odometry's frame); False: not used."""
        if fit is None:
            self.counts["fits_none"] += 1
            self.untaken_in_a_row += 1
            return False
        z, r = self.measurement(odo_pose, fit)
        nu = z - self.c
        nu[2] = wrap_angle(nu[2])
        s = self.P + r
        if float(nu @ np.linalg.solve(s, nu)) > self.cfg.gate_chi2:
            self.counts["fits_refused"] += 1
            self.refused_in_a_row += 1
            self.untaken_in_a_row += 1
            if self.refused_in_a_row >= self.cfg.reopen_after:  # lost: open the filter up again
                q = self.cfg
                self.P = np.diag([q.start_sigma_m ** 2] * 2 + [math.radians(q.start_sigma_deg) ** 2]) + self.P
                self.refused_in_a_row = 0
                self.counts["reopened"] += 1
            return False
        self.refused_in_a_row = self.untaken_in_a_row = 0
        self._candidate = None
        gain = self.P @ np.linalg.inv(s)
        step = gain @ nu
        # a few millimetres a frame at most: a ball's track must not see the keeper jump
        lim = min(1.0, self.cfg.max_step_m / max(math.hypot(step[0], step[1]), 1e-12),
                  math.radians(self.cfg.max_step_deg) / max(abs(step[2]), 1e-12))
        self.c = self.c + lim * step
        self.c[2] = wrap_angle(self.c[2])
        self.P = self.P - lim * gain @ self.P
        self.P = 0.5 * (self.P + self.P.T)
        self.counts["fits_used"] += 1
        return True

    @property
    def search_due(self) -> bool:
        """No fit taken for ``relocalise_after`` frames: time to search (``search_pose``), every
        ``search_every`` frames while it lasts."""
        q, n = self.cfg, self.untaken_in_a_row
        return 0 < q.relocalise_after <= n and (n - q.relocalise_after) % q.search_every == 0

    def relocalise(self, odo_pose: tuple[float, float, float], fit: PoseFit | None) -> bool:
        """Take a search's pose when the search before found the same one: the correction jumps
        there (the only time it may), its uncertainty the fit's. False: not (yet) taken."""
        self.counts["searches"] += 1
        if fit is None:
            self._candidate = None
            return False
        z, r = self.measurement(odo_pose, fit)  # the correction it says: the same while the keeper drives on
        last, self._candidate = self._candidate, (float(z[0]), float(z[1]), float(z[2]))
        if last is None or (math.hypot(z[0] - last[0], z[1] - last[1]) > self.cfg.relocalise_agree_m
                            or abs(wrap_angle(z[2] - last[2])) > math.radians(self.cfg.relocalise_agree_deg)):
            return False
        self.c = z
        self.c[2] = wrap_angle(self.c[2])
        q = self.cfg
        self.P = r + np.diag([q.min_sigma_m ** 2] * 2 + [math.radians(0.5) ** 2])
        self.refused_in_a_row = self.untaken_in_a_row = 0
        self._candidate = None
        self.counts["relocalised"] += 1
        return True
