"""Scoring the stack's perception against the hall's ground truth.

The hall remembers the truth at each frame's capture time; every ball observation the stack
publishes is held against the truth of the frame it was made from (its ``t_ns`` is the
capture time of the left or fisheye frame, by that camera's clock). Observations of frames
the ball was not in play for, and frames without a fix, give no error figure, but every
frame the ball was wholly in view for counts in the detection statistics
(``kerberos.sim.vision_stats``), its misses by reason.
"""

from __future__ import annotations

import math

import numpy as np

from kerberos.sim.results import MatchResult
from kerberos.sim.tolerances import TrueRobot
from kerberos.sim.vision_stats import MAX_RANGE_M, CameraStats, bearing_error_deg
from kerberos.sim.world import Truth, ball_in_robot_frame
from kerberos.world.geometry import wrap_angle
from kerberos.world.localization import OdometryFix
from kerberos.world.planner import base_pose

AIRBORNE_M = 0.05  # ball centre this far above rolling height: in the air
TRUTH_KEPT = 4096  # frames of truth remembered before old ones are forgotten
TRUTH_HORIZON_NS = 5_000_000_000


class Scorer:
    def __init__(self, cfg, result: MatchResult, body: TrueRobot | None = None) -> None:
        self.cfg, self.result = cfg, result
        self.body = body if body is not None else TrueRobot.exact(cfg.robot)
        self._truth: dict[tuple[str, int], Truth] = {}
        self._head = cfg.robot.T_robot_head(0.0)[:3, 3]  # on the pan axis: the same for any pan
        self.stats = {"stereo": CameraStats(), "fisheye": CameraStats()}
        self._eligible: dict[tuple[str, int], bool] = {}
        home = base_pose(cfg.field, cfg.planner)
        self._home = (home.x_m, home.y_m)  # the pivot of the RPS's odometry correction

    def remember(self, camera: str, t_ns: int, truth: Truth) -> None:
        self._truth[(camera, t_ns)] = truth
        if camera in ("left", "fisheye"):
            source = "stereo" if camera == "left" else "fisheye"
            self._eligible[(source, t_ns)] = self._in_view(source, truth)
        if len(self._truth) > TRUTH_KEPT:
            horizon = t_ns - TRUTH_HORIZON_NS
            self._truth = {k: v for k, v in self._truth.items() if k[1] >= horizon}
            for k in [k for k in self._eligible if k[1] < horizon]:
                if self._eligible.pop(k):
                    self.stats[k[0]].miss("no_observation")

    def _in_view(self, source: str, truth: Truth) -> bool:
        """Is the ball in play, within range and wholly inside the camera's image (both, for stereo)?"""
        if not truth.ball_in_play:
            return False
        local = ball_in_robot_frame(truth)
        r = self.cfg.field.ball_radius_m
        if source == "stereo":
            if np.linalg.norm(local - self._head) > MAX_RANGE_M:
                return False
            return all(self.body.ball_wholly_inside(cam, truth.keeper_pose, truth.pan_rad, truth.ball_xyz_m, r)
                       for cam in ("left", "right"))
        if self._airborne(truth) or math.hypot(local[0], local[1]) > MAX_RANGE_M:
            return False
        return self.body.ball_wholly_inside("fisheye", truth.keeper_pose, 0.0, truth.ball_xyz_m, r)

    def _airborne(self, truth: Truth) -> bool:
        return truth.ball_xyz_m[2] > self.cfg.field.ball_radius_m + AIRBORNE_M

    def finish(self) -> None:
        """Eligible frames never answered are misses too; the statistics go into the result."""
        for k, eligible in self._eligible.items():
            if eligible:
                self.stats[k[0]].miss("no_observation")
        self._eligible.clear()
        self.result.vision = {k: v.summary() for k, v in self.stats.items()}
        self.result.vision_points = {k: v.points() for k, v in self.stats.items()}

    def on_world_state(self, state) -> None:
        """The keeper's pose in a state a fisheye frame caused, against the truth at its capture."""
        if state.obs_source != "fisheye":
            return
        truth = self._truth.get(("fisheye", state.t_ns))
        if truth is None:
            return
        x, y, th = truth.keeper_pose
        odo = OdometryFix.invert((state.odom_fix_x_m, state.odom_fix_y_m, state.odom_fix_theta_rad), self._home,
                                 (state.self_x_m, state.self_y_m, state.self_theta_rad))
        self.result.pose_errors.append((
            state.t_ns / 1e9, math.hypot(state.self_x_m - x, state.self_y_m - y), abs(math.degrees(wrap_angle(state.self_theta_rad - th))),
            math.hypot(odo[0] - x, odo[1] - y), abs(math.degrees(wrap_angle(odo[2] - th)))))

    def on_observation(self, obs) -> None:
        cam = "left" if obs.source == "stereo" else "fisheye"
        truth = self._truth.get((cam, obs.t_ns))
        self.result.processed[cam] += 1
        if obs.source == "stereo":
            self.result.processed["right"] += 1
        eligible = self._eligible.pop((obs.source, obs.t_ns), False)
        stats = self.stats[obs.source]
        if eligible and not obs.seen:
            stats.miss(obs.miss)
        if truth is None or not truth.ball_in_play or not obs.seen:
            return
        local = ball_in_robot_frame(truth)
        seen = np.array([obs.x_m, obs.y_m, obs.z_m])
        if obs.source == "stereo":
            dist = float(np.linalg.norm(local - self._head))
            err = float(np.linalg.norm(seen - local))
            self.result.stereo_errors.append((dist, err))
            if eligible:
                stats.fix(dist, truth.ball_speed_mps, err / max(dist, 0.1))
            else:
                stats.other_fixes += 1
            return
        # the fisheye measures a ball on the floor; in the air only its bearing holds (seed 4.4.3)
        dist = float(np.hypot(local[0], local[1]))
        err = float(np.hypot(*(seen[:2] - local[:2])))
        (self.result.fisheye_air_errors if self._airborne(truth) else self.result.fisheye_errors).append((dist, err))
        if eligible:
            stats.fix(dist, truth.ball_speed_mps, err / max(dist, 0.1), bearing_error_deg(seen[:2], local[:2]))
        else:
            stats.other_fixes += 1
