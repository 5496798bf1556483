"""Scoring the stack's perception against the hall's ground truth.

The hall remembers the truth at each frame's capture time; every ball observation the stack
publishes is held against the truth of the frame it was made from (its ``t_ns`` is the
capture time of the left or fisheye frame). Observations of frames the ball was not in play
for, and frames without a fix, count as processed but give no error.
"""

from __future__ import annotations

import numpy as np

from kerberos.sim.results import MatchResult
from kerberos.sim.world import Truth, ball_in_robot_frame

AIRBORNE_M = 0.05  # ball centre this far above rolling height: in the air
TRUTH_KEPT = 4096  # frames of truth remembered before old ones are forgotten
TRUTH_HORIZON_NS = 5_000_000_000


class Scorer:
    def __init__(self, cfg, result: MatchResult) -> None:
        self.cfg, self.result = cfg, result
        self._truth: dict[tuple[str, int], Truth] = {}
        self._head = cfg.robot.T_robot_head(0.0)[:3, 3]  # on the pan axis: the same for any pan

    def remember(self, camera: str, t_ns: int, truth: Truth) -> None:
        self._truth[(camera, t_ns)] = truth
        if len(self._truth) > TRUTH_KEPT:
            horizon = t_ns - TRUTH_HORIZON_NS
            self._truth = {k: v for k, v in self._truth.items() if k[1] >= horizon}

    def on_observation(self, obs) -> None:
        cam = "left" if obs.source == "stereo" else "fisheye"
        truth = self._truth.get((cam, obs.t_ns))
        self.result.processed[cam] += 1
        if obs.source == "stereo":
            self.result.processed["right"] += 1
        if truth is None or not truth.ball_in_play or not obs.seen:
            return
        local = ball_in_robot_frame(truth)
        seen = np.array([obs.x_m, obs.y_m, obs.z_m])
        if obs.source == "stereo":
            dist = float(np.linalg.norm(local - self._head))
            self.result.stereo_errors.append((dist, float(np.linalg.norm(seen - local))))
            return
        # the fisheye measures a ball on the floor; in the air only its bearing holds (seed 4.4.3)
        dist = float(np.hypot(local[0], local[1]))
        err = float(np.hypot(*(seen[:2] - local[:2])))
        airborne = truth.ball_xyz_m[2] > self.cfg.field.ball_radius_m + AIRBORNE_M
        (self.result.fisheye_air_errors if airborne else self.result.fisheye_errors).append((dist, err))
