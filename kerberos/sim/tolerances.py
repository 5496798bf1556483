"""The simulated robot as a physical object: the build the stack does not know exactly.

``RobotConfig`` is the drawing: nominal lenses, a right camera mounted parallel to the
left, a level fisheye, exact wheels. No robot is built to its drawing. ``TrueRobot.draw``
gives the hall a seeded robot whose every part differs from the drawing by the amounts of
``Tolerances`` (``sim.tolerances``, on by default; ``sim.build_seed`` picks the robot).
The hall renders, drives and pans with the true robot; the stack is given the drawing
and whatever calibration measured (``Hall.stack_config``). Nothing of this module reaches
the stack.

Where the amounts come from (one sigma unless said otherwise; the seed's hardware is a
320x240 pair of board cameras with M12 lenses, a stepper-driven pan head on a bracket, a
fisheye hanging from a mast, two small drive wheels; seed 2.3):

- lenses: M12 lenses are sold with a focal length tolerance of +-5 %; 2 % sigma. Principal
  point: the real pair in ``shared/data/stereo-chessboard`` (640x512) has its centres 4-7 px
  off the image centre, 1 % of the width; 1.2 % here (4 px at 320). Distortion: the same
  pair's k1 differ by 0.014 between two lenses of one make; 0.02 sigma on k1.
- the right camera's mount: the same real pair's right camera is rotated by (1.6, 3.0, 2.1)
  degrees against the left; a hand-made bracket, 1 degree sigma per axis. Baseline: holes
  drilled by hand, 1 mm.
- the head's tilt: the bracket and the pan axis, 0.7 degree. The pan's zero: where the home
  switch trips, 1 degree. Backlash of the pan gear: 0.1-0.4 degree (uniform), the range of
  small spur and belt reductions. Torque: the motor and head as built accelerate at 1.2-1.5
  times the 2700 deg/s^2 they are rated for (uniform) at rest, 30 % less at the rated 360 deg/s
  (``sim.stepper``): the motor's own, whatever ramp the firmware is configured to ask.
- the fisheye on its mast: 1.5 degrees of tilt about each horizontal axis, 2 degrees of yaw,
  5 mm sideways and 1 cm in height; its lens centre 3 px off (of 400), focal 2 %. The seed
  lost 5 degrees to exactly this (4.4.3).
- wheels: 1 % of radius each (tyre wear and pressure of a 5 cm wheel), 3 mm of base (the
  contact patch's width).
- camera clocks: a camera's timestamp is taken when its driver sees the frame, not at the
  middle of the exposure; two cameras of one make differ by a few milliseconds (uniform
  +-3 ms per camera) and each stamp jitters by 0.3 ms.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from kerberos.world import geometry as g
from kerberos.world.cameras import FisheyeModel, PinholeModel, StereoRig
from kerberos.world.robot import RobotConfig

_DEG = math.pi / 180.0
# the pan motor and head as rated (what a build's own torque is a margin of): acceleration at
# rest, and the speed at which the pull-out torque has fallen by ``sim.stepper.PULL_OUT_DROP``
PAN_MOTOR_ACCEL_RADPS2 = 2700.0 * _DEG
PAN_MOTOR_SPEED_RADPS = 360.0 * _DEG


@dataclass(frozen=True, slots=True)
class Tolerances:
    """How far a build differs from its drawing (see the module's docstring for the sources)."""

    focal_rel: float = 0.02
    aspect_rel: float = 0.003
    principal_rel: float = 0.012  # of the image width
    dist_k1: float = 0.02
    dist_k2: float = 0.01
    dist_p: float = 0.0005
    right_mount_rad: float = 1.0 * _DEG
    baseline_m: float = 0.001
    head_tilt_rad: float = 0.7 * _DEG
    pan_zero_rad: float = 1.0 * _DEG
    pan_backlash_rad: tuple[float, float] = (0.1 * _DEG, 0.4 * _DEG)
    pan_torque_margin: tuple[float, float] = (1.2, 1.5)
    fisheye_tilt_rad: float = 1.5 * _DEG
    fisheye_yaw_rad: float = 2.0 * _DEG
    fisheye_offset_m: float = 0.005
    fisheye_height_m: float = 0.01
    fisheye_principal_px: float = 3.0
    fisheye_focal_rel: float = 0.02
    fisheye_dist: float = 0.005
    wheel_radius_rel: float = 0.01
    wheel_base_m: float = 0.003
    clock_offset_s: float = 0.003  # uniform +-
    clock_jitter_s: float = 0.0003


@dataclass(frozen=True, slots=True)
class CameraClocks:
    """Each camera's timestamp: true mid-exposure time + its own offset + jitter (seconds)."""

    offset_s: dict
    jitter_s: float
    seed: int

    def make_stamper(self):
        rng = np.random.default_rng([self.seed, 77])

        def stamp(camera: str, t_ns: int) -> int:
            jitter = rng.normal(0.0, self.jitter_s) if self.jitter_s else 0.0
            return int(t_ns + round((self.offset_s.get(camera, 0.0) + jitter) * 1e9))
        return stamp


@dataclass(frozen=True, slots=True, eq=False)
class TrueRobot:
    """The robot as built: its own cameras, mounts, pan mechanics, wheels and clocks.

    ``robot`` is the drawing with the true values of the scalar fields (head tilt, baseline,
    wheel base); the rest lives here. ``exact(robot)`` is a robot built to its drawing.
    """

    robot: RobotConfig
    left: PinholeModel
    right: PinholeModel
    right_rpy_rad: tuple[float, float, float]
    fisheye: FisheyeModel
    T_fisheye: np.ndarray
    pan_zero_rad: float = 0.0
    pan_backlash_rad: float = 0.0
    pan_accel_limit_radps2: float = math.inf
    pan_pull_out_radps: float = PAN_MOTOR_SPEED_RADPS
    wheel_radii_m: tuple[float, float] = (0.05, 0.05)
    clocks: CameraClocks = CameraClocks({}, 0.0, 0)

    @classmethod
    def exact(cls, robot: RobotConfig) -> "TrueRobot":
        rig = robot.stereo_rig()
        return cls(robot, rig.left, rig.right, rig.right_rpy_rad, robot.fisheye_model(), robot.T_robot_fisheye(),
                   wheel_radii_m=(robot.wheel_radius_m, robot.wheel_radius_m))

    @classmethod
    def draw(cls, robot: RobotConfig, seed: int, tol: Tolerances = Tolerances()) -> "TrueRobot":
        """A robot built to ``robot``'s drawing with errors of size ``tol``, seeded."""
        rng = np.random.default_rng([seed, 2001])
        n = rng.normal
        true = dataclasses.replace(
            robot, head_tilt_rad=robot.head_tilt_rad + n(0, tol.head_tilt_rad),
            stereo_baseline_m=robot.stereo_baseline_m + n(0, tol.baseline_m),
            wheel_base_m=robot.wheel_base_m + n(0, tol.wheel_base_m))
        nominal = robot.stereo_rig()
        left, right = (_pinhole(nominal.left, rng, tol) for _ in range(2))
        rpy = tuple(float(n(0, tol.right_mount_rad)) for _ in range(3))
        fish = _fisheye(robot.fisheye_model(), rng, tol)
        tilt = g.rot_x(n(0, tol.fisheye_tilt_rad)) @ g.rot_y(n(0, tol.fisheye_tilt_rad)) @ g.rot_z(n(0, tol.fisheye_yaw_rad))
        T_f = robot.T_robot_fisheye()
        T_f = g.transform(tilt @ T_f[:3, :3], T_f[:3, 3] + (n(0, tol.fisheye_offset_m), n(0, tol.fisheye_offset_m),
                                                          n(0, tol.fisheye_height_m)))
        radii = tuple(float(robot.wheel_radius_m * (1 + n(0, tol.wheel_radius_rel))) for _ in range(2))
        clocks = CameraClocks({cam: float(rng.uniform(-tol.clock_offset_s, tol.clock_offset_s))
                               for cam in ("left", "right", "fisheye")}, tol.clock_jitter_s, seed)
        return cls(true, left, right, rpy, fish, T_f,
                   pan_zero_rad=float(n(0, tol.pan_zero_rad)),
                   pan_backlash_rad=float(rng.uniform(*tol.pan_backlash_rad)),
                   pan_accel_limit_radps2=float(PAN_MOTOR_ACCEL_RADPS2 * rng.uniform(*tol.pan_torque_margin)),
                   wheel_radii_m=radii, clocks=clocks)

    # --- what the renderer asks of a robot --------------------------------------------

    def stereo_rig(self) -> StereoRig:
        return StereoRig(self.left, self.right, self.robot.stereo_baseline_m, self.right_rpy_rad)

    def fisheye_model(self) -> FisheyeModel:
        return self.fisheye

    def T_robot_fisheye(self) -> np.ndarray:
        return np.array(self.T_fisheye)

    def T_robot_head(self, pan_rad: float) -> np.ndarray:
        """The head at its true angle ``pan_rad`` (the keeper's ``pan_rad()`` says where it truly is)."""
        return self.robot.T_robot_head(pan_rad)

    def T_field_camera(self, camera: str, keeper_xy_theta, pan_rad: float = 0.0) -> np.ndarray:
        """T_field_cam (4, 4) of camera 'left', 'right' (head truly at ``pan_rad``) or 'fisheye'."""
        T_field_robot = g.field_from_robot(*keeper_xy_theta)
        if camera == "fisheye":
            return T_field_robot @ self.T_fisheye
        if camera not in ("left", "right"):
            raise ValueError(f"camera must be 'left', 'right' or 'fisheye', got {camera!r}")
        rig = self.stereo_rig()
        mount = rig.T_head_left() if camera == "left" else rig.T_head_right()
        return T_field_robot @ self.T_robot_head(pan_rad) @ mount

    def model(self, camera: str):
        return {"left": self.left, "right": self.right, "fisheye": self.fisheye}[camera]

    def ball_wholly_inside(self, camera: str, keeper_xy_theta, pan_rad: float, ball_xyz_m, radius_m: float) -> bool:
        """Does the true camera see the whole ball inside its image (its outline on no border)?"""
        T = g.invert(self.T_field_camera(camera, keeper_xy_theta, pan_rad))
        c = g.apply(T, np.asarray(ball_xyz_m, dtype=np.float64))
        dist = float(np.linalg.norm(c))
        if dist <= radius_m * 1.01:
            return False
        u = c / dist
        e1 = np.cross(u, [0.0, 1.0, 0.0] if abs(u[1]) < 0.9 else [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(u, e1)
        phi = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
        reach = radius_m / math.sqrt(1.0 - (radius_m / dist) ** 2)
        pts = c + reach * (np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2))
        m = self.model(camera)
        uv = m.project(pts)
        if not np.isfinite(uv).all():
            return False
        inside = (uv[:, 0] >= 0.5) & (uv[:, 0] <= m.width_px - 1.5) & (uv[:, 1] >= 0.5) & (uv[:, 1] <= m.height_px - 1.5)
        if camera == "fisheye":  # and inside the lens circle
            inside &= np.isfinite(m.rays(uv)).all(axis=1)
        return bool(inside.all())

    def describe(self) -> dict:
        """How this robot differs from the drawing ``nominal``-free: plain numbers for the notes."""
        r = self.robot
        return {
            "left": dataclasses.asdict(self.left), "right": dataclasses.asdict(self.right),
            "right_rpy_deg": [math.degrees(a) for a in self.right_rpy_rad],
            "baseline_m": r.stereo_baseline_m, "head_tilt_deg": math.degrees(r.head_tilt_rad),
            "fisheye": {k: v for k, v in dataclasses.asdict(self.fisheye).items()},
            "T_robot_fisheye": np.asarray(self.T_fisheye).tolist(),
            "pan_zero_deg": math.degrees(self.pan_zero_rad), "pan_backlash_deg": math.degrees(self.pan_backlash_rad),
            "pan_accel_limit_radps2": self.pan_accel_limit_radps2, "pan_pull_out_radps": self.pan_pull_out_radps,
            "wheel_radii_m": list(self.wheel_radii_m), "wheel_base_m": r.wheel_base_m,
            "clock_offset_ms": {k: v * 1e3 for k, v in self.clocks.offset_s.items()},
            "clock_jitter_ms": self.clocks.jitter_s * 1e3,
        }


def _pinhole(nominal: PinholeModel, rng: np.random.Generator, tol: Tolerances) -> PinholeModel:
    f = nominal.fx_px * (1 + rng.normal(0, tol.focal_rel))
    k1, k2, p1, p2, k3 = nominal.dist
    w = nominal.width_px
    return PinholeModel(nominal.width_px, nominal.height_px, f, f * (1 + rng.normal(0, tol.aspect_rel)),
                        nominal.cx_px + rng.normal(0, tol.principal_rel * w),
                        nominal.cy_px + rng.normal(0, tol.principal_rel * w),
                        (k1 + rng.normal(0, tol.dist_k1), k2 + rng.normal(0, tol.dist_k2),
                         p1 + rng.normal(0, tol.dist_p), p2 + rng.normal(0, tol.dist_p), k3))


def _fisheye(nominal: FisheyeModel, rng: np.random.Generator, tol: Tolerances) -> FisheyeModel:
    f = nominal.fx_px * (1 + rng.normal(0, tol.fisheye_focal_rel))
    d = tuple(float(k + rng.normal(0, tol.fisheye_dist * 0.5 ** i)) for i, k in enumerate(nominal.dist))
    return FisheyeModel(nominal.width_px, nominal.height_px, f, f * (1 + rng.normal(0, tol.aspect_rel)),
                        nominal.cx_px + rng.normal(0, tol.fisheye_principal_px),
                        nominal.cy_px + rng.normal(0, tol.fisheye_principal_px), d, nominal.max_theta_rad)
