"""Benchmark of the per-frame work: rendering (simulator) and vision, world model, planner (stack).

Every figure is printed as a ratio to a floor measured in the same run, because these
machines are shared and noisy: the floor is ``cv2.cvtColor(BGR -> HSV)`` of one 320x240
frame, a plain vectorised per-pixel pass over the same amount of data.

``speed`` times the seed's ball finder at 640x480 on one core (OpenCV limited to one
thread) against its own floor, one ``cv2.inRange`` plus one ``cv2.connectedComponentsWithStats``
over the same frame, timed just before each step: colour table + red improvement + blobs +
best ball blob of one frame (target 2 ms), and a stereo pair through the stereo locator,
both blob paths and the triangulation (target 4 ms).
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from kerberos.config import VisionConfig
from kerberos.sim.light import Light
from kerberos.sim.render import Renderer
from kerberos.sim.scene import RobotBox, Scene
from kerberos.world.field import FieldConfig
from kerberos.world.messages import BallObservation, Odometry
from kerberos.world.planner import Planner, PlannerConfig, base_pose
from kerberos.world.robot import RobotConfig
from kerberos.world.rps import RPS, RPSConfig
from kerberos.world.vision.candidates import BallClassifier, BallFinder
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


def _scenes(n: int, keeper_step_m: float = 0.0) -> list[Scene]:
    """A ball and two robots at random; the keeper walks ``keeper_step_m`` a frame along its line
    (0: it stands, and the renderer reuses its static field after the first frames)."""
    rng = np.random.default_rng(5)
    x, y, th = KEEPER
    return [Scene((float(rng.uniform(-3.5, -1.0)), float(rng.uniform(-1.5, 1.5)), 0.11),
                  (float(rng.uniform(-4, -1)), float(rng.uniform(-1, 1)), 0.0), (x, y + i * keeper_step_m, th),
                  (RobotBox(-1.0, 1.2, 0.3), RobotBox(0.5, -1.0, 2.0))) for i in range(n)]


def floor_times_us(n: int, frame: np.ndarray | None = None) -> np.ndarray:
    """The floor, timed ``n`` times (us): ``cv2.cvtColor`` BGR -> HSV of one 320x240 frame."""
    frame = np.zeros((240, 320, 3), np.uint8) if frame is None else frame
    return _time(lambda i: cv2.cvtColor(frame, cv2.COLOR_BGR2HSV), n)


def run(n_frames: int = 200, parts: tuple[str, ...] = ("render", "vision")) -> dict:
    field, robot = FieldConfig(), RobotConfig()
    renderer = Renderer(field, robot, seed=1)
    scenes = _scenes(n_frames)
    pan = robot.pan_home_rad
    left = np.zeros((240, 320, 3), np.uint8)
    fish = np.zeros((400, 400, 3), np.uint8)
    results = {"floor": floor_times_us(n_frames, left)}
    if "render" in parts:  # as a match renders: under a hall's light, the keeper moving or standing
        for how, step in (("", 0.002), (", standing", 0.0)):
            lit = Renderer(field, robot, seed=1, light=Light.draw(1))
            walk = _scenes(n_frames, step)
            results[f"render stereo (one camera){how}"] = _time(
                lambda i: lit.render_stereo("left", walk[i], pan, 0.0, left), n_frames)
            results[f"render fisheye{how}"] = _time(lambda i: lit.render_fisheye(walk[i], fish), n_frames)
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
             f"{'step':<38}{'p50 us':>10}{'p99 us':>10}{'p50 / floor':>14}"]
    for name, t in us.items():
        p50, p99 = float(np.median(t)), float(np.percentile(t, 99))
        lines.append(f"{name:<38}{p50:>10.0f}{p99:>10.0f}{p50 / floor:>14.1f}")
    return "\n".join(lines)


SPEED_TARGETS_US = {"ball 640x480 (seed)": 2000.0, "stereo pair 640x480": 4000.0}
_FLOOR_RANGE = ((0, 100, 100), (80, 255, 255))


def floor_640(img: np.ndarray) -> None:
    m = cv2.inRange(img, *_FLOOR_RANGE)
    cv2.connectedComponentsWithStats(m, connectivity=8, ltype=cv2.CV_32S)


def speed(n_frames: int = 200, table: ColorTable | None = None, classifier: BallClassifier | None = None) -> dict:
    """Per-frame times (us) at 640x480 on one core, with the floor timed on the same frame."""
    field = FieldConfig()
    robot = RobotConfig(stereo_width_px=640, stereo_height_px=480)
    renderer = Renderer(field, robot, seed=1)
    table = table or ColorTable.from_hsv()
    finder = BallFinder(table, classifier=classifier)
    stereo = StereoBallLocator(robot, field, table, frame_period_ns=FRAME_PERIOD_NS)
    pan = robot.pan_home_rad
    pairs = []
    for s in _scenes(8):
        a, b = np.zeros((480, 640, 3), np.uint8), np.zeros((480, 640, 3), np.uint8)
        renderer.render_stereo("left", s, pan, 0.0, a)
        renderer.render_stereo("right", s, pan, 0.0, b)
        pairs.append((a, b))
    steps = {"ball 640x480 (seed)": lambda i: finder.seed_ball(pairs[i % 8][0]),
             "stereo pair 640x480": lambda i: stereo.locate(*_pair_args(pairs[i % 8], i, pan))}
    if classifier is not None:
        steps["ball 640x480 (classifier)"] = lambda i: finder.classified_ball(pairs[i % 8][0])
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        us = {"floor 640x480 (inRange + CC)": [], **{k: [] for k in steps}}
        ratios = {k: [] for k in steps}
        for fn in steps.values():
            fn(0)
        for i in range(n_frames):
            for name, fn in steps.items():
                f = _once(lambda k: floor_640(pairs[k % 8][0]), i)
                t = _once(fn, i)
                us["floor 640x480 (inRange + CC)"].append(f)
                us[name].append(t)
                ratios[name].append(t / f)
    finally:
        cv2.setNumThreads(threads)
    return {"n": n_frames, "us": {k: np.array(v) for k, v in us.items()},
            "ratio": {k: np.array(v) for k, v in ratios.items()}}


def _once(fn, i: int) -> float:
    t0 = time.perf_counter_ns()
    fn(i)
    return (time.perf_counter_ns() - t0) / 1e3


def speed_summary(result: dict) -> dict:
    out = {"floor_p50_us": float(np.median(result["us"]["floor 640x480 (inRange + CC)"]))}
    for name, r in result["ratio"].items():
        p50 = float(np.median(result["us"][name]))
        target = SPEED_TARGETS_US.get(name)
        out[name] = {"p50_us": p50, "p99_us": float(np.percentile(result["us"][name], 99)),
                     "p50_over_floor": float(np.median(r)), "target_us": target,
                     "target_met": None if target is None else bool(p50 <= target)}
    return out


def format_speed(summary: dict) -> str:
    lines = [f"640x480, one core; ratios to the floor (inRange + connectedComponentsWithStats of the same frame "
             f"= {summary['floor_p50_us']:.0f} us)",
             f"{'step':<38}{'p50 us':>10}{'p99 us':>10}{'p50 / floor':>14}{'target':>10}{'':>9}"]
    for name, r in summary.items():
        if name == "floor_p50_us":
            continue
        target = f"{r['target_us'] / 1000:.0f} ms" if r["target_us"] else ""
        met = "" if r["target_met"] is None else ("met" if r["target_met"] else "NOT met")
        lines.append(f"{name:<34}{r['p50_us']:>10.0f}{r['p99_us']:>10.0f}{r['p50_over_floor']:>14.2f}"
                     f"{target:>10}{met:>9}")
    return "\n".join(lines)
