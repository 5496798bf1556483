"""Benchmark of the track models (seed 5.2): cost per update, and how well they predict.

Two parts, both in one run:

- **cost**: microseconds per update of each model on a long synthetic track, with its ratio
  to refitting the same window with ``numpy.polyfit`` in the same run (the floor: these
  machines are shared and noisy). An update is one point added and the fit read back;
  "per frame" is a whole ``BallTrack`` frame: gate, model, and the base-line crossing.
- **error**: seeded shots of the default mix stepped with the simulator's physics, seen at
  the cameras' rate with the default stereo noise (``predict_tracks``). At every frame each
  model (behind ``BallTrack``'s gate) predicts where the ball crosses the keeper's base line
  and, for lobs, where it lands next; errors are tabled at 1.0, 0.5 and 0.25 s before the
  event for windows of 5, 10 and 20 points, and drawn against the time left.
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import Callable

import numpy as np

from kerberos.bench import predict_report as report
from kerberos.bench import predict_tracks as pt
from kerberos.bench.predict_report import LANDING_MODELS, MIN_SEEN, WINDOWLESS
from kerberos.config import VisionConfig
from kerberos.sim.shots import seeded_shots
from kerberos.world.ball_track import MODELS, BallTrack, TrackConfig
from kerberos.world.ballistics import BallisticsConfig
from kerberos.world.field import FieldConfig
from kerberos.world.kalman import KalmanModel
from kerberos.world.parabolic3d import Parabolic3DModel
from kerberos.world.planner import PlannerConfig
from kerberos.world.robot import RobotConfig
from kerberos.world.track import SlidingLinearModel, SlidingParabolicModel

WINDOWS = (5, 10, 20)
# the 3D parabolic model with its bounce and rolling constants some 20 % off the hall's
MISMATCHED = ("parabolic3d_mismatched", TrackConfig(model="parabolic3d", ballistics=BallisticsConfig(
    restitution=0.5, tangential_keep=0.7, roll_decel_mps2=0.3, roll_drag_per_s=0.1)))


PRE_KICK_S = 0.5  # the ball seen lying where it is kicked from this long before the kick


def run(n_shots: int = 400, seed: int = 11, windows: tuple[int, ...] = WINDOWS, timing_points: int = 2000,
        noise_scale: float = 1.0, progress: Callable[[str], None] | None = None,
        pre_kick_s: float = PRE_KICK_S) -> dict:
    """Both parts; ``progress`` gets a short status line now and then.

    A keeper sees the ball before it is kicked: each track is fed ``pre_kick_s`` of the ball
    lying at the kick point first (the track's kick detection and its kick origin, seed 5.2.4,
    then act as in a match); errors are counted from the kick on either way. 0: the track's
    first frame is the shot's first.
    """
    field = FieldConfig()
    x_line = field.our_goal_line_x_m + PlannerConfig().base_line_dist_m
    eye = (x_line, 0.0, RobotConfig().head_height_m)
    frame_hz = VisionConfig().frame_rate_hz
    cost = timing(timing_points, x_line, field.ball_radius_m, progress)
    rng, rng_pre = np.random.default_rng(seed), np.random.default_rng(seed + 7)
    shots = [(s, None) for s in seeded_shots(n_shots, seed, field)]
    shots += [(s, "clearance") for s in pt.clearances(max(1, n_shots // 4), seed, field, x_line)]
    paths, frames = [], []
    for i, (shot, kind) in enumerate(shots):
        path = pt.true_path(shot, field, x_line - 0.6, kind)
        cross = path.crossing(x_line)
        t_end = cross[0] if cross else path.t[-1]
        paths.append(path)
        frames.append(pt.observe(path, rng, frame_hz, eye, t_end, noise_scale, pre_kick_s, rng_pre))
        if progress and (i + 1) % 50 == 0:
            progress(f"paths {i + 1}/{len(shots)}")
    runs = [(m, w, TrackConfig(model=m, n_points=w)) for m in MODELS
            for w in (windows if m not in WINDOWLESS else (10,))]
    runs.append((MISMATCHED[0], MISMATCHED[1].n_points, MISMATCHED[1]))
    errors = {}
    for k, (name, window, cfg) in enumerate(runs):
        if progress:
            progress(f"errors {name} window {window} ({k + 1}/{len(runs)})")
        errors[(name, window)] = _errors(cfg, paths, frames, x_line, field.ball_radius_m)
    return report.summary(cost, errors, paths, dict(
        shots=n_shots, seed=seed, pre_kick_s=pre_kick_s, frame_hz=frame_hz, x_line_m=x_line, eye_m=list(eye), windows=list(windows),
        noise={"core_rel_sigma": pt.CORE_REL * noise_scale, "tail_rel_sigma": pt.TAIL_REL * noise_scale,
               "tail_fraction": pt.TAIL_FRACTION, **pt.realised_noise(frames, paths)}))


# --- cost ----------------------------------------------------------------------------------

def _stream(n: int, air: bool, r: float, x_line: float) -> list[tuple[bool, tuple]]:
    """n points at 25 Hz, each (starts a new shot, (t, x, y, z)): rolls of 2 s towards the
    base line, or lobs of 0.6 s one after the other; 1 cm noise."""
    rng = np.random.default_rng(3)
    per, half_g = (15 if air else 50), 0.5 * BallisticsConfig().g_mps2
    out = []
    for i in range(n):
        tau = (i % per) * 0.04
        x = x_line + 5.0 - 3.0 * tau + rng.normal(0, 0.01)
        z = r + 3.0 * tau - half_g * tau * tau if air else r
        out.append((i % per == 0, (i * 0.04, x, 0.5 - 0.2 * tau + rng.normal(0, 0.01), z + rng.normal(0, 0.01))))
    return out


def _per_point_us(stream: list, update: Callable, reset: Callable) -> float:
    """Mean wall time of ``update`` per point over the stream, in us."""
    t0 = time.perf_counter()
    for new, p in stream:
        if new:
            reset()
        update(p)
    return (time.perf_counter() - t0) / len(stream) * 1e6


def _raw_model(name: str, window: int, r: float) -> tuple[Callable, Callable]:
    """(update, reset) of the bare model: add one point and read the fit back."""
    if name == "linear":
        lin = SlidingLinearModel(window)

        def up(p):
            lin.add(p[0], p[1], p[2])
            lin.params()
        return up, lin.clear
    if name == "parabolic":
        par = SlidingParabolicModel(window)
        return (lambda p: par.add(*p)), par.clear  # the fit is redone inside add
    model = Parabolic3DModel(window, r) if name == "parabolic3d" else KalmanModel(window, r)

    def up3(p):
        model.add(p[0], p[1], p[2], p[3], 0.01)
        model.state()
    return up3, model.clear


def _polyfit_us(stream: list, window: int, air: bool) -> float:
    """Refitting the same window with numpy.polyfit at every point (array building included).

    The fixed-gravity parabola is refitted as lines through x, y and z + g/2 t^2.
    """
    half_g = 0.5 * BallisticsConfig().g_mps2
    win: deque = deque(maxlen=window)
    t0 = time.perf_counter()
    for new, p in stream:
        if new:
            win.clear()
        win.append(p)
        a = np.array(win)
        t = a[:, 0] - a[0, 0]
        if len(win) >= 3:
            cols = np.column_stack((a[:, 1], a[:, 2], a[:, 3] + half_g * t * t)) if air else a[:, 1:3]
            np.polyfit(t, cols, 1)
    return (time.perf_counter() - t0) / len(stream) * 1e6


def _frame_update(track: BallTrack, x_line: float) -> Callable:
    """One whole ``BallTrack`` frame: gate, model, and the base line crossing."""
    def update(p):
        t_ns = int(p[0] * 1e9)
        track.add(t_ns, p[1], p[2], p[3], 0.01)
        track.crossing_x(x_line, t_ns)
    return update


def timing(n: int, x_line: float, r: float, progress=None, window: int = 10, rounds: int = 7) -> dict:
    """us per update of each model (window 10) and per ``BallTrack`` frame, against polyfit.

    Each round measures the floor and every model back to back, so that load from other
    users of the machine hits them alike: the figure is the fastest round, the ratio the
    median of the rounds' ratios. The figures are for a rolling ball; the models with a
    height have them for lobs too, under "air".
    """
    out: dict[str, dict] = {}
    for air in (False, True):
        pts = _stream(n, air, r, x_line)
        names = [m for m in MODELS if not (air and m == "linear")]
        raw = {m: _raw_model(m, window, r) for m in names}
        tracks = {m: BallTrack(TrackConfig(model=m, n_points=window), r) for m in names}
        floor, us, frame = [], {m: [] for m in names}, {m: [] for m in names}
        for _ in range(rounds):
            floor.append(_polyfit_us(pts, window, air))
            for m in names:
                us[m].append(_per_point_us(pts, *raw[m]))
                frame[m].append(_per_point_us(pts, _frame_update(tracks[m], x_line), tracks[m].clear))
        for m in names:
            figures = {"us_per_update": round(min(us[m]), 2), "polyfit_us": round(min(floor), 2),
                       "ratio_to_polyfit": round(float(np.median(np.divide(us[m], floor))), 3),
                       "track_us_per_frame": round(min(frame[m]), 2)}
            if air:
                out[m]["air"] = figures
            else:
                out[m] = figures
        if progress:
            progress(f"timing {'air' if air else 'ground'} done")
    return out


# --- errors --------------------------------------------------------------------------------

def _errors(cfg: TrackConfig, paths: list, frames: list, x_line: float, r: float) -> list[dict]:
    """Per shot and frame: the crossing and landing errors of one track configuration."""
    out = []
    for path, f in zip(paths, frames):
        track = BallTrack(cfg, r)
        cross = path.crossing(x_line)
        rec = {"kind": path.kind, "t": f.t_s[f.kicked:], "cross": cross, "ey": [], "ez": [], "land": [],
               "first_landing": path.landings[0][0] if path.landings else None}
        for k in range(f.t_s.size):
            t_ns = int(f.t_ns[k])
            track.add(t_ns, *(float(c) for c in f.xyz[k]), sigma_m=float(f.sigma_m[k]))
            if k < f.kicked:
                continue  # the ball lying before the kick: nothing to predict yet
            c = track.crossing_x(x_line, t_ns) if cross else None
            rec["ey"].append(abs(c[1] - cross[1]) if c else math.inf)
            rec["ez"].append(abs(c[2] - cross[2]) if c else math.inf)
            truth = path.next_landing(float(f.t_s[k])) if cfg.model in LANDING_MODELS else None
            if truth is not None and k - f.kicked + 1 >= MIN_SEEN:
                land = track.landing(t_ns)
                err = math.hypot(land[1] - truth[1], land[2] - truth[2]) if land else math.inf
                rec["land"].append((truth[0], truth[0] - float(f.t_s[k]), err))
        out.append(rec)
    return out


