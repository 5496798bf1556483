"""Kerberos' body: chassis, wheels, kickers and where the cameras sit (seed 2.3).

The keeper stands in its goal with its sides parallel to the goal (seed 6.1): its drive
direction (robot x) runs along the goal line, so at heading +pi/2 it drives along field +y
and its right side faces the field. The stereo head pans about a vertical axis on top;
pan 0 looks along robot x, the home angle -pi/2 looks at the field. The fisheye hangs
above the centre looking down, image "up" towards robot x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kerberos.world import geometry as g
from kerberos.world.cameras import FisheyeModel, PinholeModel, StereoRig


@dataclass(frozen=True, slots=True)
class RobotConfig:
    """Geometry and limits of the keeper. Defaults follow the seed's hardware (ch. 2)."""

    body_length_m: float = 0.45  # square footprint, 2025 cm^2 (seed 1.2.1)
    body_width_m: float = 0.45
    body_height_m: float = 0.55
    wheel_base_m: float = 0.40  # distance between the two powered wheels
    wheel_radius_m: float = 0.05
    encoder_ticks_per_rev: int = 2048
    max_wheel_speed_mps: float = 1.8
    max_accel_mps2: float = 3.0  # what the drive controller asks for
    # kickers: two pneumatic plates on the field-facing (right) side
    kicker_offsets_m: tuple[float, float] = (0.11, -0.11)  # along robot x, left and right kicker
    kicker_reach_m: float = 0.08
    kicker_zone_m: float = 0.25  # how far in front of the side the ball can be hit
    # stereo head
    head_height_m: float = 0.78  # high enough that the head never sees the keeper's own top
    head_tilt_rad: float = math.radians(-10.0)  # looks down: floor from 1.2 m, lobs up to +13 deg
    head_offset_x_m: float = 0.0
    pan_home_rad: float = -math.pi / 2.0
    pan_min_rad: float = -math.pi / 2.0 - math.radians(100.0)
    pan_max_rad: float = -math.pi / 2.0 + math.radians(100.0)
    pan_steps_per_rev: int = 800  # half-stepping 1.8 degree stepper
    pan_max_speed_radps: float = math.radians(360.0)
    # the firmware's ramp: 3333 steps/s^2, top speed in 0.24 s. The motor is rated for 2700 deg/s^2
    # at rest and has 30 % less torque at 360 deg/s; at a ramp of the rating the head lost steps
    # whenever it braked from speed (92 in the seed-7 match; 20-24 at this ramp: docs/vision.md)
    pan_accel_radps2: float = math.radians(1500.0)
    stereo_baseline_m: float = 0.12
    stereo_width_px: int = 320
    stereo_height_px: int = 240
    stereo_hfov_deg: float = 60.0
    stereo_dist: tuple[float, float, float, float, float] = (-0.12, 0.03, 0.0005, -0.0004, 0.0)
    # fisheye
    fisheye_height_m: float = 1.00  # hangs from a mast above the head
    fisheye_size_px: int = 400
    fisheye_fov_deg: float = 190.0
    fisheye_dist: tuple[float, float, float, float] = (0.02, -0.004, 0.0008, -0.0001)

    def stereo_rig(self) -> StereoRig:
        left = PinholeModel.from_fov(self.stereo_width_px, self.stereo_height_px,
                                     self.stereo_hfov_deg, self.stereo_dist)
        right = PinholeModel.from_fov(self.stereo_width_px, self.stereo_height_px,
                                      self.stereo_hfov_deg, self.stereo_dist)
        return StereoRig(left, right, self.stereo_baseline_m)

    def fisheye_model(self) -> FisheyeModel:
        return FisheyeModel.from_fov(self.fisheye_size_px, self.fisheye_size_px,
                                     self.fisheye_fov_deg, self.fisheye_dist)

    def T_robot_head(self, pan_rad: float) -> np.ndarray:
        """Head frame (looks along +x, z up) for a pan angle, tilted by head_tilt_rad."""
        r = g.rot_z(pan_rad) @ g.rot_y(-self.head_tilt_rad)
        return g.transform(r, (self.head_offset_x_m, 0.0, self.head_height_m))

    def T_robot_fisheye(self) -> np.ndarray:
        """Fisheye optical frame: z down, image x to robot -y, image y to robot -x."""
        r = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
        return g.transform(r, (0.0, 0.0, self.fisheye_height_m))

    def pan_rad_per_step(self) -> float:
        return 2.0 * math.pi / self.pan_steps_per_rev

    def pan_steps(self, angle_rad: float) -> int:
        """Stepper steps from pan home for a robot-frame head angle, inside the pan limits."""
        target = min(self.pan_max_rad, max(self.pan_min_rad, angle_rad))
        return round((target - self.pan_home_rad) / self.pan_rad_per_step())

    def pan_angle(self, steps: float) -> float:
        """Robot-frame head angle of a stepper position (steps from pan home)."""
        return self.pan_home_rad + steps * self.pan_rad_per_step()

    def metres_per_tick(self) -> float:
        return 2.0 * math.pi * self.wheel_radius_m / self.encoder_ticks_per_rev
