"""Camera renderer of the simulator: real BGR images for the stereo pair and the fisheye.

Every pixel's ray through the (distorted) camera model is computed once; per frame the rays
are turned into the field frame with the camera pose and cast against the scene: the floor
(a mip-mapped top-down texture of carpet and lines), the border walls and goal boxes of
seed 1.2.1, the robots and the ball, nearest hit wins (a depth buffer). Then the camera's
faults are added: motion blur of the ball (several sub-positions over the exposure), a
horizontal smear when the head pans fast, sensor noise from a seeded noise bank.

Colours are kept packed as uint32 (bytes B, G, R, 255) per active pixel while casting, so
a texture lookup or a palette fill is one gather.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from kerberos.sim import raycast as rc
from kerberos.sim.field_cast import FieldCaster
from kerberos.sim.light import Light, LightPainter
from kerberos.sim.scene import LIGHT_DIR, MARKER_BAND, RobotBox, Scene, lambert
from kerberos.sim.tolerances import TrueRobot
from kerberos.world import geometry as g
from kerberos.world.field import NOMINAL_BGR, Color, FieldConfig
from kerberos.world.robot import RobotConfig

__all__ = ["Renderer", "RobotBox", "Scene"]  # the scene types live in kerberos.sim.scene

_BBOX_PAD_PX = 3  # distortion bends edges between the projected sample points
_MAX_BALL_SAMPLES = 10  # sub-positions of the ball over one exposure
_SILHOUETTE_POINTS = 16
_BLACK = np.asarray(NOMINAL_BGR[Color.BLACK], np.float32)
_ORANGE = np.asarray(NOMINAL_BGR[Color.ORANGE], np.float32)
_LIGHT = LIGHT_DIR.astype(np.float32)


def _box_edge_points(per_edge: int = 5) -> np.ndarray:
    """Points along the 12 edges of the cube [-1, 1]^3, shape (k, 3): a box's outline samples."""
    s = np.linspace(-1.0, 1.0, per_edge)
    pts = []
    for axis in range(3):
        for a in (-1.0, 1.0):
            for b in (-1.0, 1.0):
                p = np.empty((per_edge, 3))
                p[:, axis] = s
                p[:, [k for k in range(3) if k != axis]] = (a, b)
                pts.append(p)
    return np.unique(np.concatenate(pts), axis=0)


_CUBE_EDGES = _box_edge_points()


class _View:
    """One camera's fixed state: active pixel rays (optical frame), index maps and buffers."""

    def __init__(self, model, own_body: tuple[np.ndarray, RobotConfig] | None = None):
        self.model = model
        self.height, self.width = model.height_px, model.width_px
        rays = model.pixel_rays().reshape(-1, 3)
        valid = np.isfinite(rays).all(axis=1)
        self.full = np.full(len(rays), 0xFF000000, np.uint32)  # packed black: outside the lens, body
        active = valid.copy()
        if own_body is not None:
            active &= ~self._paint_own_body(rays, valid, *own_body)
        self.active_idx = np.flatnonzero(active)
        self.all_active = bool(active.all())
        self.rays = np.ascontiguousarray(rays[active].T, dtype=np.float32)  # (3, n)
        pos = np.full(self.height * self.width, -1, np.int32)
        pos[self.active_idx] = np.arange(len(self.active_idx), dtype=np.int32)
        self.pos = pos.reshape(self.height, self.width)
        self.lens = None if valid.all() else np.repeat(valid.reshape(self.height, self.width, 1) * 255,
                                                        3, axis=2).astype(np.uint8)
        n = self.rays.shape[1]
        self.col = np.empty(n, np.uint32)
        self.col8 = self.col.view(np.uint8).reshape(n, 4)
        self.depth = np.empty(n, np.float32)
        self.bgr = np.empty((self.height, self.width, 3), np.uint8)
        self.tmp = np.empty_like(self.bgr)
        self.alpha = np.float32(1.0 / model.fx_px)  # angle of one pixel, radians
        self.last_pose: np.ndarray | None = None  # T_field_cam of the last frame
        self.still: _Still | None = None  # the static field while the camera stands still

    def _paint_own_body(self, rays: np.ndarray, valid: np.ndarray, T_robot_cam: np.ndarray,
                        robot: RobotConfig) -> np.ndarray:
        """Mark the pixels that see our own black body (fixed under the camera) and paint them."""
        idx = np.flatnonzero(valid)
        d = (T_robot_cam[:3, :3] @ rays[idx].T).astype(np.float32)
        t, _, normal = rc.box_hit(T_robot_cam[:3, 3], d, (0.0, 0.0), 0.0,
                                  (robot.body_length_m / 2, robot.body_width_m / 2), robot.body_height_m)
        hit = np.isfinite(t)
        colour = np.clip(_BLACK * lambert(normal[:, hit].T)[:, None], 0, 255)
        self.full[idx[hit]] = rc.pack_bgr(colour.astype(np.uint8))
        body = np.zeros(len(rays), bool)
        body[idx[hit]] = True
        return body

    def subset(self, pts_cam: np.ndarray) -> np.ndarray | None:
        """Active-pixel indices inside the image bounding box of points (k, 3) in the optical frame.

        None when nothing can be visible; every active pixel when the object reaches behind
        the camera (then its projection has no finite box).
        """
        uv = self.model.project(pts_cam)
        ok = np.isfinite(uv).all(axis=1)
        if not ok.any():
            return None
        if not ok.all():
            return np.arange(self.rays.shape[1])
        u0, v0 = np.maximum(np.floor(uv.min(axis=0)) - _BBOX_PAD_PX, 0).astype(int)
        u1 = int(min(np.ceil(uv[:, 0].max()) + _BBOX_PAD_PX, self.width - 1))
        v1 = int(min(np.ceil(uv[:, 1].max()) + _BBOX_PAD_PX, self.height - 1))
        if u0 > u1 or v0 > v1:
            return None
        sub = self.pos[v0:v1 + 1, u0:u1 + 1].ravel()
        return sub if self.all_active else sub[sub >= 0]


class _Still:
    """A camera's static field (rays, packed colours, depths; lit) at a pose it stands still in.

    Made on the second frame in a row at the same pose (a keeper waiting, the fisheye while
    the head pans): from then on a frame copies the field instead of casting and lighting it,
    and lights only what robots and the ball paint over it. Every pixel comes out exactly as
    it would cast anew (the light is per pixel: tested).
    """

    __slots__ = ("pose", "d", "col", "depth", "lit")

    def __init__(self, pose: np.ndarray, d: np.ndarray, view: _View, light: LightPainter | None,
                 o: np.ndarray) -> None:
        self.pose, self.d = pose.copy(), d
        self.col, self.depth = view.col.copy(), view.depth.copy()
        self.lit = self.col.copy()
        if light is not None:
            light.apply(self.lit.view(np.uint8).reshape(-1, 4), o, d, self.depth)


class Renderer:
    """Renders the stereo pair (left/right) and the fisheye of our keeper for a ``Scene``.

    The cameras are those of ``body``, the robot as built (``kerberos.sim.tolerances``);
    without one, a robot built exactly to the drawing ``robot``.
    """

    def __init__(self, field: FieldConfig, robot: RobotConfig, seed: int, noise_sigma: float = 6.0,
                 exposure_s: float = 0.01, body: TrueRobot | None = None, light: Light | None = None):
        self.field, self.robot, self.exposure_s = field, robot, exposure_s
        self.light = light
        self._light = LightPainter(light) if light is not None else None  # None: the reference light
        self.body = body if body is not None else TrueRobot.exact(robot)
        self._rig = self.body.stereo_rig()
        self._views = {"left": _View(self._rig.left), "right": _View(self._rig.right),
                       "fisheye": _View(self.body.fisheye_model(), (self.body.T_robot_fisheye(), robot))}
        self._field_caster = FieldCaster(field, np.random.default_rng([seed, 2]))
        self._init_noise(seed, noise_sigma)

    def _init_noise(self, seed: int, sigma: float) -> None:
        """Noise bank of two frames' worth of N(0, sigma) values, split in +/- parts for saturating adds."""
        size = 2 * max(v.height * v.width * 3 for v in self._views.values()) + 4096
        noise = np.clip(np.round(np.random.default_rng([seed, 0]).normal(0.0, sigma, size)), -255, 255)
        self._noise_pos = np.maximum(noise, 0).astype(np.uint8)
        self._noise_neg = np.maximum(-noise, 0).astype(np.uint8)
        self._noise_rng = np.random.default_rng([seed, 1])

    def camera_pose(self, camera: str, keeper_xy_theta: tuple[float, float, float],
                    pan_rad: float = 0.0) -> np.ndarray:
        """T_field_cam (4, 4) of camera 'left', 'right' (head at ``pan_rad``) or 'fisheye'."""
        return self.body.T_field_camera(camera, keeper_xy_theta, pan_rad)

    def render_stereo(self, camera: str, scene: Scene, pan_rad: float, pan_rate_radps: float,
                      out: np.ndarray, overlay=None) -> None:
        """Render camera 'left' or 'right' of the head at ``pan_rad`` into ``out`` (H, W, 3) uint8 BGR.

        ``pan_rate_radps`` smears the image horizontally by pan_rate * exposure * f pixels.
        ``overlay(model, bgr, T_field_cam)``, if given, paints into the clean image before the
        camera's faults (a calibration target held in front of the head).
        """
        if camera not in ("left", "right"):
            raise ValueError(f"camera must be 'left' or 'right', got {camera!r}")
        view = self._views[camera]
        pose = self.camera_pose(camera, scene.keeper_xy_theta, pan_rad)
        self._render(view, pose, scene, out)
        if overlay is not None:
            overlay(view.model, view.bgr, pose)
        smear_px = abs(pan_rate_radps) * self.exposure_s * view.model.fx_px
        if smear_px > 1.0:
            cv2.filter2D(view.bgr, -1, _smear_kernel(smear_px), dst=view.tmp, borderType=cv2.BORDER_REFLECT)
            view.bgr, view.tmp = view.tmp, view.bgr
        self._finish(view, out)

    def render_fisheye(self, scene: Scene, out: np.ndarray) -> None:
        """Render the hanging fisheye into ``out`` (H, W, 3) uint8 BGR; outside the lens circle is black."""
        view = self._views["fisheye"]
        self._render(view, self.camera_pose("fisheye", scene.keeper_xy_theta), scene, out)
        self._finish(view, out)

    def _render(self, view: _View, T_field_cam: np.ndarray, scene: Scene, out: np.ndarray) -> None:
        if out.shape != (view.height, view.width, 3) or out.dtype != np.uint8:
            raise ValueError(f"out must be ({view.height}, {view.width}, 3) uint8, got {out.shape} {out.dtype}")
        o = T_field_cam[:3, 3].copy()
        still = view.still if view.still is not None and np.array_equal(view.still.pose, T_field_cam) else None
        if still is not None:  # the camera has not moved: the static field is as it was
            d = still.d
            np.copyto(view.col, still.col)
            np.copyto(view.depth, still.depth)
        else:
            d = T_field_cam[:3, :3].astype(np.float32) @ view.rays
            self._field_caster.cast(o, d, view.alpha, view.col, view.depth)
            if view.last_pose is not None and np.array_equal(view.last_pose, T_field_cam):
                still = view.still = _Still(T_field_cam, d, view, self._light, o)
            else:
                view.still = None
        view.last_pose = T_field_cam.copy()
        T_cam_field = g.invert(T_field_cam)
        drawn = [self._draw_robot(view, o, d, T_cam_field, box) for box in scene.robots]
        drawn.append(self._draw_ball(view, o, d, T_cam_field, scene))
        if self._light is not None:
            if still is None:
                self._light.apply(view.col8, o, d, view.depth)
            else:  # light what was drawn over the field; the rest was lit when the camera stopped
                idx = [i for i in drawn if i is not None]
                idx = np.concatenate(idx) if idx else np.empty(0, np.intp)
                col8 = view.col8[idx]
                self._light.apply(col8, o, d[:, idx], view.depth[idx])
                np.copyto(view.col, still.lit)
                view.col8[idx] = col8
        if view.all_active:
            packed = view.col.reshape(view.height, view.width)
        else:
            view.full[view.active_idx] = view.col
            packed = view.full.reshape(view.height, view.width)
        cv2.cvtColor(packed.view(np.uint8).reshape(view.height, view.width, 4), cv2.COLOR_BGRA2BGR,
                     dst=view.bgr)

    def _finish(self, view: _View, out: np.ndarray) -> None:
        """Sensor noise (a random window of the noise bank), the lens mask, then one copy into ``out``."""
        size = view.bgr.size
        off = int(self._noise_rng.integers(0, self._noise_pos.size - size))
        shape = view.bgr.shape
        cv2.add(view.bgr, self._noise_pos[off:off + size].reshape(shape), dst=view.bgr)
        cv2.subtract(view.bgr, self._noise_neg[off:off + size].reshape(shape), dst=view.bgr)
        if view.lens is not None:
            cv2.bitwise_and(view.bgr, view.lens, dst=view.bgr)
        np.copyto(out, view.bgr)

    def _draw_robot(self, view: _View, o: np.ndarray, d: np.ndarray, T_cam_field: np.ndarray,
                    box: RobotBox) -> np.ndarray | None:
        """A black box with its marker band, depth-tested against what is already drawn.

        Returns the active-pixel indices it painted (None: none)."""
        half = np.array([box.length_m / 2, box.width_m / 2, box.height_m / 2])
        local = _CUBE_EDGES * half + (0.0, 0.0, box.height_m / 2)
        pts = local @ g.rot_z(box.theta_rad).T + (box.x_m, box.y_m, 0.0)
        sub = view.subset(g.apply(T_cam_field, pts))
        if sub is None or len(sub) == 0:
            return None
        t, face, normal = rc.box_hit(o, d[:, sub], (box.x_m, box.y_m), box.theta_rad, half[:2], box.height_m)
        hit = t < view.depth[sub]
        if not hit.any():
            return None
        idx = sub[hit]
        view.depth[idx] = t[hit]
        z = o[2] + t[hit] * d[2, idx]
        band = (face[hit] < 2) & (z >= MARKER_BAND[0] * box.height_m) & (z <= MARKER_BAND[1] * box.height_m)
        base = np.where(band[:, None], np.asarray(NOMINAL_BGR[box.marker], np.float32), _BLACK)
        colour = base * lambert(normal[:, hit].T)[:, None].astype(np.float32)
        view.col8[idx, :3] = np.clip(colour, 0, 255).astype(np.uint8)
        return idx

    def _draw_ball(self, view: _View, o: np.ndarray, d: np.ndarray, T_cam_field: np.ndarray,
                   scene: Scene) -> np.ndarray | None:
        """The shaded orange sphere, averaged over sub-positions spread across the exposure.

        Returns the active-pixel indices it painted (None: none)."""
        r = self.field.ball_radius_m
        c, v = np.asarray(scene.ball_xyz_m, float), np.asarray(scene.ball_vel_mps, float)
        dist = float(np.linalg.norm(c - o))
        blur_px = float(np.linalg.norm(v)) * self.exposure_s / max(dist, r) * view.model.fx_px
        k = int(np.clip(math.ceil(blur_px), 1, _MAX_BALL_SAMPLES))
        centres = c + np.outer(np.linspace(-0.5, 0.5, k) if k > 1 else [0.0], v * self.exposure_s)
        if min(np.linalg.norm(centres - o, axis=1)) <= r:
            return None  # the camera is inside the ball: nothing sensible to draw
        sil = _outline(o, centres, r)
        sub = view.subset(g.apply(T_cam_field, sil))
        if sub is None or len(sub) == 0:
            return None
        ds, depth = d[:, sub], view.depth[sub]
        acc = np.zeros((len(sub), 3), np.float32)
        behind = view.col8[sub, :3].astype(np.float32)
        for ck in centres:
            t, normal = rc.sphere_hit(o, ds, ck, r)
            seen = t < depth
            shade = 0.7 + 0.35 * np.maximum(normal.T @ _LIGHT, 0.0)
            acc += np.where(seen[:, None], _ORANGE * shade[:, None], behind)
        view.col8[sub, :3] = np.clip(acc / k + 0.5, 0, 255).astype(np.uint8)
        return sub


def _outline(o: np.ndarray, centres: np.ndarray, radius_m: float) -> np.ndarray:
    """Points (k * m, 3) on the view cones from ``o`` that touch spheres at ``centres`` (k, 3):
    rings in the plane through each centre, across the mean view direction."""
    axis = centres.mean(axis=0) - o
    u = axis / np.linalg.norm(axis)
    e1 = np.cross(u, [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    phi = np.linspace(0.0, 2 * math.pi, _SILHOUETTE_POINTS, endpoint=False)
    ring = np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2)  # (m, 3)
    dist = np.linalg.norm(centres - o, axis=1)
    reach = radius_m / np.sqrt(1.0 - (radius_m / dist) ** 2)  # the cone's radius at the centre
    return (centres[:, None, :] + reach[:, None, None] * ring[None]).reshape(-1, 3)


def _smear_kernel(length_px: float) -> np.ndarray:
    """Horizontal box kernel (1, m) of fractional length ``length_px``, normalised."""
    half = (length_px - 1.0) / 2.0
    reach = math.ceil(half)
    w = np.clip(half - np.abs(np.arange(-reach, reach + 1)) + 1.0, 0.0, 1.0)
    return (w / w.sum()).reshape(1, -1).astype(np.float32)
