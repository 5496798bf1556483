"""What a team does on arrival at a venue, in the hall: the views the ``--sim`` calibrations use.

- ``stereo_views``: a chessboard held at marked places in front of the head (``calibrate stereo``);
- ``fisheye_views``: balls on marked spots around the keeper (``calibrate fisheye``);
- ``labelled_frames``: frames of the hall under its light with the ball's pixels labelled
  (``calibrate colors``).

The chessboard, for ``kerberos calibrate stereo --sim``:

The board is drawn through each camera's true model (``Renderer.render_stereo``'s overlay):
every pixel's rays (3 x 3 per pixel, for the anti-aliasing a real lens and sensor give) are
cut with the board's plane and take the colour of the square they meet; the camera's noise
is added afterwards like on any frame. ``stereo_views`` is the routine a team follows: put
the board on marked places in front of the robot, pan the head so that it sees the board,
take a pair; it writes ``leftNN.png``/``rightNN.png`` and ``poses.json`` (where each board
was meant to be, and the pan angle the board reported), which ``kerberos calibrate stereo``
reads exactly as it reads a real robot's.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np

from kerberos.sim.keeper import SimKeeper
from kerberos.sim.render import Renderer
from kerberos.sim.scene import Scene
from kerberos.sim.tolerances import TrueRobot
from kerberos.world import geometry as g
from kerberos.world.planner import base_pose
from kerberos.world.vision.calibration import board_points

SUPERSAMPLE = 3
WHITE, BLACK = 215.0, 35.0
PLACEMENT_M = 0.002  # a board put on a marked place is off by this much (sigma)...
PLACEMENT_RAD = math.radians(0.2)  # ...and turned by this much
POSES_FILE = "poses.json"


class Chessboard:
    """A board of ``board`` = (cols, rows) inner corners, squares of ``square_m``, a white margin."""

    def __init__(self, board: tuple[int, int] = (9, 6), square_m: float = 0.06, margin_squares: float = 1.0):
        self.board, self.square_m, self.margin = board, square_m, margin_squares
        self._rays: dict[int, np.ndarray] = {}

    def corners(self) -> np.ndarray:
        """Inner corners in the board frame (N, 3), as ``board_points``."""
        return board_points(self.board, self.square_m).astype(np.float64)

    def outline(self) -> np.ndarray:
        cols, rows = self.board
        lo, s = -(1 + self.margin) * self.square_m, self.square_m
        hx, hy = (cols + self.margin) * s, (rows + self.margin) * s
        return np.array([[lo, lo, 0], [hx, lo, 0], [hx, hy, 0], [lo, hy, 0]], np.float64)

    def _subpixel_rays(self, model) -> np.ndarray:
        key = id(model)
        if key not in self._rays:
            k = (np.arange(SUPERSAMPLE) + 0.5) / SUPERSAMPLE - 0.5
            u, v = np.meshgrid(np.arange(model.width_px, dtype=np.float64), np.arange(model.height_px, dtype=np.float64))
            pts = (np.stack([u, v], -1)[:, :, None, None, :] + np.stack(np.meshgrid(k, k), -1)[None, None])
            self._rays[key] = model.rays(pts.reshape(-1, 2)).reshape(model.height_px, model.width_px, -1, 3)
        return self._rays[key]

    def overlay(self, T_field_board: np.ndarray):
        """An overlay for ``Renderer.render_stereo`` that paints this board at ``T_field_board``."""
        def paint(model, bgr: np.ndarray, T_field_cam: np.ndarray) -> None:
            T = g.invert(T_field_cam) @ T_field_board  # board in the optical frame
            uv = model.project(g.apply(T, self.outline()))
            if not np.isfinite(uv).all():
                return
            u0, v0 = np.maximum(np.floor(uv.min(axis=0)).astype(int) - 1, 0)
            u1 = min(int(np.ceil(uv[:, 0].max())) + 2, model.width_px)
            v1 = min(int(np.ceil(uv[:, 1].max())) + 2, model.height_px)
            if u0 >= u1 or v0 >= v1:
                return
            rays = self._subpixel_rays(model)[v0:v1, u0:u1]
            n, t = T[:3, 2], T[:3, 3]
            with np.errstate(divide="ignore", invalid="ignore"):
                s = (t @ n) / (rays @ n)
                p = (s[..., None] * rays - t) @ T[:3, :3]  # board-frame points
            value, inside = self._shade(p[..., 0], p[..., 1])
            inside &= s > 0
            cover = inside.mean(axis=-1)
            grey = np.where(inside, value, 0.0).sum(axis=-1) / np.maximum(inside.sum(axis=-1), 1)
            patch = bgr[v0:v1, u0:u1].astype(np.float64)
            patch = patch * (1 - cover[..., None]) + (grey * cover)[..., None]
            bgr[v0:v1, u0:u1] = np.clip(patch + 0.5, 0, 255).astype(np.uint8)
        return paint

    def _shade(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cols, rows = self.board
        s = self.square_m
        lo = -(1 + self.margin) * s
        inside = (x >= lo) & (x <= (cols + self.margin) * s) & (y >= lo) & (y <= (rows + self.margin) * s)
        i, j = np.floor(x / s), np.floor(y / s)
        checker = (i >= -1) & (i <= cols - 1) & (j >= -1) & (j <= rows - 1)
        black = checker & ((i + j) % 2 == 0)
        return np.where(black, BLACK, WHITE), inside


def sim_source(cfg) -> dict:
    """``made_from`` of a calibration file from these views: which simulated robot, in which hall."""
    return {"sim": {"robot_seed": cfg.sim.robot_seed, "tolerances": cfg.sim.tolerances, "seed": cfg.sim.seed}}


def _hall_light(cfg):
    from kerberos.sim.light import Light

    return Light.draw(cfg.sim.seed) if cfg.sim.light else None


def _placement(rng: np.random.Generator) -> np.ndarray:
    """The small error of putting a board on its marked place."""
    r = g.rot_z(rng.normal(0, PLACEMENT_RAD)) @ g.rot_y(rng.normal(0, PLACEMENT_RAD)) @ g.rot_x(rng.normal(0, PLACEMENT_RAD))
    return g.transform(r, rng.normal(0, PLACEMENT_M, 3))


def _board_in_head(rng: np.random.Generator, cb: Chessboard) -> np.ndarray:
    """A varied pose of the board in front of the head (head frame: x forward, z up)."""
    d = rng.uniform(0.6, 1.4)
    centre = np.array([d, rng.uniform(-0.25, 0.25) * d, rng.uniform(-0.18, 0.18) * d])
    tilt = g.rot_z(rng.uniform(-0.6, 0.6)) @ g.rot_y(rng.uniform(-0.5, 0.5)) @ g.rot_x(rng.uniform(-0.25, 0.25))
    R = tilt @ g.R_BODY_OPTICAL  # board x to the image's right, y down, z away from the camera
    cols, rows = cb.board
    mid = np.array([(cols - 1) / 2, (rows - 1) / 2, 0.0]) * cb.square_m
    return g.transform(R, centre - R @ mid)


def _visible(renderer: Renderer, keeper_pose, pan: float, T_field_board: np.ndarray, cb: Chessboard) -> bool:
    for cam in ("left", "right"):
        T_field_cam = renderer.camera_pose(cam, keeper_pose, pan)
        pts = g.apply(g.invert(T_field_cam) @ T_field_board, np.vstack([cb.corners(), cb.outline()]))
        uv = renderer._views[cam].model.project(pts)
        w, h = renderer._views[cam].width, renderer._views[cam].height
        if not np.isfinite(uv).all() or (uv[:, 0] < 8).any() or (uv[:, 0] > w - 9).any() \
                or (uv[:, 1] < 8).any() or (uv[:, 1] > h - 9).any():
            return False
    return True


def stereo_views(cfg, out_dir: Path, n_pairs: int = 24, progress=None, board: tuple[int, int] = (9, 6),
                 square_m: float = 0.06) -> list[dict]:
    """Take ``n_pairs`` chessboard pairs with the hall's true robot; write images and ``poses.json``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    body = TrueRobot.draw(cfg.robot, cfg.sim.robot_seed) if cfg.sim.tolerances else TrueRobot.exact(cfg.robot)
    robot = cfg.robot  # the drawing: what the team knows
    renderer = Renderer(cfg.field, robot, seed=cfg.sim.seed, noise_sigma=cfg.sim.noise_sigma, body=body,
                        light=_hall_light(cfg))
    start = base_pose(cfg.field, cfg.planner)
    pose = (start.x_m, start.y_m, start.theta_rad)
    keeper = SimKeeper(robot, cfg.field, pose, 0, body=body)
    rng = np.random.default_rng([cfg.sim.robot_seed, cfg.sim.seed, 31])
    cb = Chessboard(board, square_m)
    scene = Scene((0.0, 0.0, -5.0), (0.0, 0.0, 0.0), pose)  # no ball in the hall
    left = np.zeros((robot.stereo_height_px, robot.stereo_width_px, 3), np.uint8)
    right = np.zeros_like(left)
    records, t = [], 0
    for i in range(n_pairs):
        if progress:
            progress(i, n_pairs, "pairs")
        pan_cmd = robot.pan_home_rad + rng.uniform(-0.7, 0.7)
        keeper.set_target_steps(robot.pan_steps(pan_cmd), 0x7FFF, t)
        t += 1_000_000_000
        keeper.step(t)
        reported = robot.pan_angle(keeper.position_steps())  # what the pan board says
        for _ in range(200):
            T_robot_known = robot.T_robot_head(reported) @ _board_in_head(rng, cb)
            T_robot_board = T_robot_known @ _placement(rng)
            T_field_board = g.field_from_robot(*pose) @ T_robot_board
            if _visible(renderer, pose, keeper.pan_rad(), T_field_board, cb):
                break
        else:
            continue
        paint = cb.overlay(T_field_board)
        renderer.render_stereo("left", scene, keeper.pan_rad(), 0.0, left, overlay=paint)
        renderer.render_stereo("right", scene, keeper.pan_rad(), 0.0, right, overlay=paint)
        name = f"{i + 1:02d}"
        cv2.imwrite(str(out_dir / f"left{name}.png"), left)
        cv2.imwrite(str(out_dir / f"right{name}.png"), right)
        records.append({"pair": name, "pan_rad": reported, "T_robot_board": T_robot_known.tolist()})
    if progress:
        progress(n_pairs, n_pairs, "pairs")
    (out_dir / POSES_FILE).write_text(json.dumps({"board": list(board), "square_m": square_m, "views": records},
                                                 indent=1) + "\n")
    return records


def fisheye_views(cfg, out_dir: Path, n_views: int = 120, progress=None) -> list[dict]:
    """Balls at known places on the floor around the keeper, each taken by the hall's true fisheye.

    Writes ``ballNN.png`` and ``positions.json`` (the marked spot, robot frame; the ball lies
    within ``PLACEMENT_M`` of it) for ``kerberos calibrate fisheye``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    body = TrueRobot.draw(cfg.robot, cfg.sim.robot_seed) if cfg.sim.tolerances else TrueRobot.exact(cfg.robot)
    renderer = Renderer(cfg.field, cfg.robot, seed=cfg.sim.seed, noise_sigma=cfg.sim.noise_sigma, body=body,
                        light=_hall_light(cfg))
    start = base_pose(cfg.field, cfg.planner)
    pose = (start.x_m, start.y_m, start.theta_rad)
    rng = np.random.default_rng([cfg.sim.robot_seed, cfg.sim.seed, 32])
    size = cfg.robot.fisheye_size_px
    img = np.zeros((size, size, 3), np.uint8)
    r = cfg.field.ball_radius_m
    T_field_robot = g.field_from_robot(*pose)
    half_x = cfg.robot.body_length_m / 2 + 2 * r
    records = []
    while len(records) < n_views:
        if progress:
            progress(len(records), n_views, "balls")
        rng_m = math.exp(rng.uniform(math.log(half_x + 0.05), math.log(8.0)))
        b = rng.uniform(-math.pi, math.pi)
        known = np.array([rng_m * math.cos(b), rng_m * math.sin(b)])
        true = known + rng.normal(0, PLACEMENT_M * 2.5, 2)  # a ball is harder to put on a spot than a board
        fx, fy, _ = g.apply(T_field_robot, np.array([true[0], true[1], r]))
        f = cfg.field
        if abs(fx) > f.half_length_m - r or abs(fy) > f.half_width_m - r:
            continue  # beyond the border
        if not body.ball_wholly_inside("fisheye", pose, 0.0, (fx, fy, r), r):
            continue
        renderer.render_fisheye(Scene((fx, fy, r), (0.0, 0.0, 0.0), pose), img)
        name = f"ball{len(records) + 1:03d}.png"
        cv2.imwrite(str(out_dir / name), img)
        records.append({"image": name, "x_m": float(known[0]), "y_m": float(known[1])})
    if progress:
        progress(n_views, n_views, "balls")
    (out_dir / "positions.json").write_text(json.dumps({"views": records}, indent=1) + "\n")
    return records


def labelled_frames(cfg, n: int, light_scale: float = 1.0, stream: int = 0, progress=None):
    """``n`` left-camera frames of the hall (its own light, scaled by ``light_scale``) with the ball
    somewhere in view and opponents about, each with its ball mask: the pixels a noise-free render
    with the ball differs in from one without (what a team labels by hand on arrival)."""
    from kerberos.sim.light import Light
    from kerberos.sim.scene import RobotBox
    from kerberos.world.field import Color

    body = TrueRobot.draw(cfg.robot, cfg.sim.robot_seed) if cfg.sim.tolerances else TrueRobot.exact(cfg.robot)
    light = (Light.draw(cfg.sim.seed) if cfg.sim.light else Light()).scaled(light_scale)
    noisy = Renderer(cfg.field, cfg.robot, seed=cfg.sim.seed + 1000 * stream, noise_sigma=cfg.sim.noise_sigma,
                     body=body, light=light)
    clean = Renderer(cfg.field, cfg.robot, seed=cfg.sim.seed, noise_sigma=0.0, body=body, light=light)
    start = base_pose(cfg.field, cfg.planner)
    pose = (start.x_m, start.y_m, start.theta_rad)
    T = g.field_from_robot(*pose)
    head = cfg.robot.T_robot_head(0.0)[:3, 3]
    rng = np.random.default_rng([cfg.sim.seed, 61, stream])
    r = cfg.field.ball_radius_m
    shape = (cfg.robot.stereo_height_px, cfg.robot.stereo_width_px, 3)
    a, b, img = np.zeros(shape, np.uint8), np.zeros(shape, np.uint8), np.zeros(shape, np.uint8)
    out = []
    while len(out) < n:
        if progress:
            progress(len(out), n, "frames")
        pan = cfg.robot.pan_home_rad + rng.uniform(-0.6, 0.6)
        d, bearing = rng.uniform(0.6, 6.0), pan + rng.uniform(-0.4, 0.4)
        x, y, _ = g.apply(T, np.array([head[0] + d * math.cos(bearing), head[1] + d * math.sin(bearing), r]))
        if abs(x) > cfg.field.half_length_m - r or abs(y) > cfg.field.half_width_m - r:
            continue
        robots = tuple(RobotBox(float(x + rng.uniform(-2, 2)), float(y + rng.uniform(-2, 2)),
                                float(rng.uniform(-math.pi, math.pi)), marker=Color.MAGENTA) for _ in range(2))
        with_ball = Scene((x, y, r), (0.0, 0.0, 0.0), pose, robots)
        clean.render_stereo("left", with_ball, pan, 0.0, a)
        clean.render_stereo("left", Scene((0.0, 0.0, -5.0), (0.0, 0.0, 0.0), pose, robots), pan, 0.0, b)
        mask = (np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2) > 8)
        if mask.sum() < 12:
            continue  # hidden behind a robot
        noisy.render_stereo("left", with_ball, pan, 0.0, img)
        out.append((img.copy(), mask))
    if progress:
        progress(n, n, "frames")
    return out
