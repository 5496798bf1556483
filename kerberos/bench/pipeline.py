"""Benchmark of the per-frame work: rendering (simulator) and vision, world model, planner (stack).

Every figure is printed as a ratio to a floor measured in the same run, because these
machines are shared and noisy: the floor is ``cv2.cvtColor(BGR -> HSV)`` of one 320x240
frame, a plain vectorised per-pixel pass over the same amount of data.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from kerberos.config import VisionConfig
from kerberos.sim.render import Renderer
from kerberos.sim.scene import RobotBox, Scene
from kerberos.world.field import FieldConfig
from kerberos.world.messages import BallObservation, Odometry
from kerberos.world.planner import Planner, PlannerConfig, base_pose
from kerberos.world.robot import RobotConfig
from kerberos.world.rps import RPS, RPSConfig
from kerberos.world.vision.colors import ColorTable
from kerberos.world.vision.locate import FisheyeBallLocator, StereoBallLocator

FRAME_PERIOD_NS = VisionConfig().frame_period_ns  # the synthetic frames come at the cameras' rate
_BASE = base_pose(FieldConfig(), PlannerConfig())
KEEPER = (_BASE.x_m, _BASE.y_m, _BASE.theta_rad)


def _time(fn, n: int) -> np.ndarray:
    """Wall time of ``n`` calls of ``fn`` (after one warm-up), in microseconds."""
    fn(0)
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter_ns()
        fn(i)
        out[i] = (time.perf_counter_ns() - t0) / 1e3
    return out


def _scenes(n: int) -> list[Scene]:
    rng = np.random.default_rng(5)
    return [Scene((float(rng.uniform(-3.5, -1.0)), float(rng.uniform(-1.5, 1.5)), 0.11),
                  (float(rng.uniform(-4, -1)), float(rng.uniform(-1, 1)), 0.0), KEEPER,
                  (RobotBox(-1.0, 1.2, 0.3), RobotBox(0.5, -1.0, 2.0))) for _ in range(n)]


def run(n_frames: int = 200, parts: tuple[str, ...] = ("render", "vision")) -> dict:
    field, robot = FieldConfig(), RobotConfig()
    renderer = Renderer(field, robot, seed=1)
    scenes = _scenes(n_frames)
    pan = robot.pan_home_rad
    left = np.zeros((240, 320, 3), np.uint8)
    fish = np.zeros((400, 400, 3), np.uint8)
    results = {"floor": _time(lambda i: cv2.cvtColor(left, cv2.COLOR_BGR2HSV), n_frames)}
    if "render" in parts:
        results["render stereo (one camera)"] = _time(
            lambda i: renderer.render_stereo("left", scenes[i], pan, 0.0, left), n_frames)
        results["render fisheye"] = _time(lambda i: renderer.render_fisheye(scenes[i], fish), n_frames)
    if "vision" in parts:
        results.update(_vision(field, robot, renderer, scenes, n_frames))
    return {"n": n_frames, "us": results}


def _vision(field, robot, renderer, scenes, n) -> dict:
    table = ColorTable.from_hsv()
    stereo = StereoBallLocator(robot, field, table, frame_period_ns=FRAME_PERIOD_NS)
    fisheye = FisheyeBallLocator(robot, field, table)
    pan = robot.pan_home_rad
    pairs, fishes = [], []
    for s in scenes[:8]:
        a, b = np.zeros((240, 320, 3), np.uint8), np.zeros((240, 320, 3), np.uint8)
        f = np.zeros((400, 400, 3), np.uint8)
        renderer.render_stereo("left", s, pan, 0.0, a)
        renderer.render_stereo("right", s, pan, 0.0, b)
        renderer.render_fisheye(s, f)
        pairs.append((a, b))
        fishes.append(f)
    start = base_pose(field, PlannerConfig())
    rps = RPS(field, robot, RPSConfig(), (start.x_m, start.y_m, start.theta_rad))
    planner = Planner(field, robot, PlannerConfig())
    rps.on_odometry(Odometry(t_ns=0, x_m=KEEPER[0], y_m=0.0, theta_rad=KEEPER[2], v_mps=0.0, omega_radps=0.0,
                             left_mps=0.0, right_mps=0.0))

    def world(i):
        obs = BallObservation(source="stereo", frame_seq=i, t_ns=(i + 1) * FRAME_PERIOD_NS, seen=True, x_m=-0.3 + 0.01 * i,
                              y_m=-2.5 + 0.05 * (i % 40), z_m=0.11, distance_m=2.5, bearing_rad=-1.4, sigma_m=0.05,
                              blob_area_px=100, disparity_px=13.0)
        planner.decide(rps.on_ball(obs, obs.t_ns), obs.t_ns)

    return {
        "colour table classify 320x240": _time(lambda i: table.classify(pairs[i % 8][0]), n),
        "stereo locate (pair)": _time(lambda i: stereo.locate(*_pair_args(pairs[i % 8], i, pan)), n),
        "fisheye locate": _time(lambda i: fisheye.locate(fishes[i % 8], i, i), n),
        "RPS update + planner decision": _time(world, n),
    }


def _pair_args(pair, i: int, pan: float):
    return pair[0], i * FRAME_PERIOD_NS, pair[1], i * FRAME_PERIOD_NS + 10_000_000, pan, pan, i


def format_table(result: dict) -> str:
    us = result["us"]
    floor = float(np.median(us["floor"]))
    lines = [f"per-frame work, n={result['n']}; ratios to the floor (cv2 BGR->HSV of 320x240 = {floor:.0f} us)",
             f"{'step':<34}{'p50 us':>10}{'p99 us':>10}{'p50 / floor':>14}"]
    for name, t in us.items():
        p50, p99 = float(np.median(t)), float(np.percentile(t, 99))
        lines.append(f"{name:<34}{p50:>10.0f}{p99:>10.0f}{p50 / floor:>14.1f}")
    return "\n".join(lines)
