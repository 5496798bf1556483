"""Fisheye calibration from balls at known places on the floor (seed 4.4.2, 4.4.3).

Two models, both fitted from pairs (blob centre in the image, ball position in the robot
frame):

- ``PolarModel``, the seed's: the camera assumed level and its distortion circular, so the
  ball's bearing is the angle of the blob from the image centre (plus one fitted offset,
  and the image's handedness) and its ground range a function of the blob's distance from
  the centre, "built by measuring some values experimentally and interpolating for the
  values in between": a monotone curve through the medians of the measured points.
- the full OpenCV fisheye (Kannala-Brandt) model with the camera's pose: fx, fy, cx, cy,
  k1..k4 and the mount's rotation and position, fitted by Levenberg-Marquardt on the
  reprojection error of the balls' centres (numpy; 14 parameters). It gives a
  ``FisheyeModel`` and ``T_robot_fisheye`` that the ray-casting locator uses as it is.

``FisheyeCalibration`` holds either, with JSON ``to_dict``/``from_dict``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from kerberos.world import geometry as g
from kerberos.world.cameras import FisheyeModel

LM_ITERATIONS = 60
CURVE_POINTS = 24  # the polar curve's measured points (medians of as many range bins)


@dataclass(frozen=True, slots=True)
class PolarModel:
    """Seed 4.4.2: bearing from the image centre, range by interpolation between measured points."""

    cx_px: float
    cy_px: float
    handedness: float  # +1 or -1: image angle to bearing turns this way
    bearing_offset_rad: float
    radius_px: tuple[float, ...]  # increasing
    range_m: tuple[float, ...]

    def locate(self, u_px: float, v_px: float) -> tuple[float, float, float] | None:
        """(x_m, y_m, range_m) on the floor in the robot frame; None beyond the measured curve."""
        du, dv = u_px - self.cx_px, v_px - self.cy_px
        r = math.hypot(du, dv)
        if r > self.radius_px[-1]:
            return None
        rng = float(np.interp(r, self.radius_px, self.range_m))
        b = self.bearing_offset_rad + self.handedness * math.atan2(dv, du)
        return rng * math.cos(b), rng * math.sin(b), rng

    @classmethod
    def fit(cls, uv: np.ndarray, xy: np.ndarray, centre: tuple[float, float]) -> "PolarModel":
        """From blob centres (N, 2) and floor positions (N, 2), with the image centre given."""
        du, dv = uv[:, 0] - centre[0], uv[:, 1] - centre[1]
        ang, bearing = np.arctan2(dv, du), np.arctan2(xy[:, 1], xy[:, 0])
        best = None
        for hand in (1.0, -1.0):
            diff = bearing - hand * ang
            off = math.atan2(np.sin(diff).mean(), np.cos(diff).mean())
            spread = float(np.abs(np.angle(np.exp(1j * (diff - off)))).mean())
            if best is None or spread < best[0]:
                best = (spread, hand, off)
        r, rng = np.hypot(du, dv), np.hypot(xy[:, 0], xy[:, 1])
        order = np.argsort(r)
        bins = np.array_split(order, min(CURVE_POINTS, max(2, len(r) // 3)))
        rp = np.array([np.median(r[b]) for b in bins])
        rm = np.maximum.accumulate(np.array([np.median(rng[b]) for b in bins]))
        rp = np.concatenate([[0.0], rp])
        rm = np.concatenate([[0.0], rm])
        return cls(float(centre[0]), float(centre[1]), best[1], best[2], tuple(rp.tolist()), tuple(rm.tolist()))


def _params_to_model(p: np.ndarray, size: tuple[int, int], max_theta: float) -> tuple[FisheyeModel, np.ndarray]:
    fx, fy, cx, cy, k1, k2, k3, k4 = p[:8]
    R = cv2.Rodrigues(p[8:11].reshape(3, 1))[0]
    return (FisheyeModel(size[0], size[1], float(fx), float(fy), float(cx), float(cy),
                         (float(k1), float(k2), float(k3), float(k4)), max_theta),
            g.transform(R, p[11:14]))


# How far the drawing may be off (one sigma): a weak prior, so that the height of the camera
# and its focal length, which a floor seen from one place hardly tells apart, stay near the
# drawing where the balls do not say otherwise (fx, fy, cx, cy, k1..k4, rotation, position)
PRIOR_SIGMA = np.array([0.05, 0.05, 10.0, 10.0, 0.05, 0.05, 0.02, 0.02, 0.05, 0.05, 0.05, 0.02, 0.02, 0.02])


def _residuals(p: np.ndarray, size, max_theta, pts_robot: np.ndarray, uv: np.ndarray,
               p0: np.ndarray) -> np.ndarray:
    model, T_robot_cam = _params_to_model(p, size, max_theta)
    proj = model.project(g.apply(g.invert(T_robot_cam), pts_robot))
    r = (proj - uv).ravel()
    sigma = PRIOR_SIGMA.copy()
    sigma[:2] *= p0[:2]  # focal lengths: relative
    return np.concatenate([np.where(np.isfinite(r), r, 50.0), (p - p0) / sigma])


def fit_opencv(uv: np.ndarray, pts_robot: np.ndarray, start: FisheyeModel,
               T_robot_cam: np.ndarray) -> tuple[FisheyeModel, np.ndarray, float]:
    """Levenberg-Marquardt fit of the fisheye model and its pose, from the drawing's as a start.

    ``uv`` (N, 2) blob centres; ``pts_robot`` (N, 3) the balls' centres in the robot frame.
    Returns (model, T_robot_fisheye, RMS reprojection error px).
    """
    size = (start.width_px, start.height_px)
    p = np.concatenate([[start.fx_px, start.fy_px, start.cx_px, start.cy_px], start.dist,
                        cv2.Rodrigues(T_robot_cam[:3, :3])[0].ravel(), T_robot_cam[:3, 3]]).astype(np.float64)
    steps = np.array([0.1, 0.1, 0.05, 0.05, 1e-4, 1e-4, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5])
    lam = 1e-3
    p0 = p.copy()
    r = _residuals(p, size, start.max_theta_rad, pts_robot, uv, p0)
    cost = float(r @ r)
    for _ in range(LM_ITERATIONS):
        J = np.empty((len(r), len(p)))
        for i, h in enumerate(steps):
            q = p.copy()
            q[i] += h
            J[:, i] = (_residuals(q, size, start.max_theta_rad, pts_robot, uv, p0) - r) / h
        A, b = J.T @ J, J.T @ r
        while True:
            dp = -np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), b)
            q = p + dp
            rq = _residuals(q, size, start.max_theta_rad, pts_robot, uv, p0)
            cq = float(rq @ rq)
            if cq < cost:
                p, r, lam = q, rq, max(lam / 3, 1e-9)
                done = cost - cq < 1e-10 * max(cost, 1e-12)
                cost = cq
                break
            lam *= 4
            if lam > 1e8:
                done = True
                break
        if done:
            break
    model, T = _params_to_model(p, size, start.max_theta_rad)
    res = r[:2 * len(uv)]
    return model, T, math.sqrt(float(res @ res) / max(len(uv), 1))


@dataclass(frozen=True, slots=True, eq=False)
class FisheyeCalibration:
    """A calibrated fisheye: ``kind`` "polar" (``polar``) or "opencv" (``model``, ``T_robot_cam``)."""

    kind: str
    polar: PolarModel | None = None
    model: FisheyeModel | None = None
    T_robot_cam: np.ndarray | None = field(default=None)
    report: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        out = {"model": self.kind, "report": self.report}
        if self.polar is not None:
            p = self.polar
            out["polar"] = {"cx_px": p.cx_px, "cy_px": p.cy_px, "handedness": p.handedness,
                            "bearing_offset_rad": p.bearing_offset_rad, "radius_px": list(p.radius_px),
                            "range_m": list(p.range_m)}
        if self.model is not None:
            m = self.model
            out["opencv"] = {"size_px": [m.width_px, m.height_px], "fx_px": m.fx_px, "fy_px": m.fy_px,
                             "cx_px": m.cx_px, "cy_px": m.cy_px, "dist": list(m.dist),
                             "max_theta_rad": m.max_theta_rad, "T_robot_fisheye": np.asarray(self.T_robot_cam).tolist()}
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "FisheyeCalibration":
        """Inverse of ``to_dict``; a malformed file raises ValueError naming what is wrong."""
        try:
            kind = d["model"]
            if kind == "polar":
                p = d["polar"]
                polar = PolarModel(float(p["cx_px"]), float(p["cy_px"]), float(p["handedness"]),
                                   float(p["bearing_offset_rad"]), tuple(map(float, p["radius_px"])),
                                   tuple(map(float, p["range_m"])))
                return cls("polar", polar=polar, report=d.get("report", {}))
            if kind == "opencv":
                o = d["opencv"]
                w, h = o["size_px"]
                m = FisheyeModel(int(w), int(h), float(o["fx_px"]), float(o["fy_px"]), float(o["cx_px"]),
                                 float(o["cy_px"]), tuple(map(float, o["dist"])), float(o["max_theta_rad"]))
                T = np.array(o["T_robot_fisheye"], dtype=np.float64).reshape(4, 4)
                return cls("opencv", model=m, T_robot_cam=T, report=d.get("report", {}))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"fisheye calibration: {exc!r}") from None
        raise ValueError(f"fisheye calibration: model must be 'polar' or 'opencv', got {kind!r}")
