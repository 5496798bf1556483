"""``kerberos bench vision --sim``: the stack's ball vision on the hall's true robot, against truth.

The hall's robot as built (``sim.tolerances``) takes the frames; the stack's locators are
built from the config exactly as the actors build them (``vision.stereo_calibration``,
``vision.fisheye_calibration``, ``vision.color_table``). The cameras run on their own
clocks (offset, jitter) and the right camera a fraction of a frame after the left, as in a
match; the head stands at a pan angle the board reports, truly off by the pan's zero and
backlash. Sets, seeded:

- static: a ball at rest, 0.5-8 m from the head within its view (on the floor or in the
  air), three frame pairs each; on the floor 0.4-8 m from the robot for the fisheye;
- moving: a ball crossing the view at 0.5-5 m/s, rolling or in flight, one second of frames.

Every frame with the ball wholly in view counts (``kerberos.sim.vision_stats``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from kerberos.io import datasets as ds
from kerberos.sim.keeper import SimKeeper
from kerberos.sim.light import Light
from kerberos.sim.render import Renderer
from kerberos.sim.scene import RobotBox, Scene
from kerberos.sim.tolerances import TrueRobot
from kerberos.sim.vision_stats import MAX_RANGE_M, CameraStats, bearing_error_deg
from kerberos.world import geometry as g
from kerberos.world.field import Color
from kerberos.world.localization import FieldLineMap, fit_pose, search_pose
from kerberos.world.planner import base_pose
from kerberos.world.vision.colors import ColorTable
from kerberos.world.vision.locate import FisheyeBallLocator, StereoBallLocator

GRAVITY = 9.81
ROBOT_BANDS = {"0.8-2": (0.8, 2.0), "2-4": (2.0, 4.0), "4-6": (4.0, 6.01)}
ROBOT_HIT_M = 0.3  # a reported centre this near a robot's found it (its footprint is 0.45 m a side)


class _Bench:
    def __init__(self, cfg) -> None:
        self.cfg, c, v = cfg, cfg, cfg.vision
        self.body = TrueRobot.draw(c.robot, c.sim.robot_seed) if c.sim.tolerances else TrueRobot.exact(c.robot)
        light = Light.draw(c.sim.seed) if c.sim.light else None  # the hall of the match of this seed
        self.renderer = Renderer(c.field, c.robot, seed=c.sim.seed, noise_sigma=c.sim.noise_sigma, body=self.body,
                                 light=light)
        start = base_pose(c.field, c.planner)
        self.pose = (start.x_m, start.y_m, start.theta_rad)
        self.keeper = SimKeeper(c.robot, c.field, self.pose, 0, body=self.body)
        table = ds.load_color_table(v.color_table) if v.color_table else ColorTable.from_hsv()
        self.stereo = StereoBallLocator(
            c.robot, c.field, table, min_area_px=v.stereo_min_area_px, min_roundness=v.stereo_min_roundness,
            frame_period_ns=v.frame_period_ns,
            calibration=ds.load_stereo_calibration(v.stereo_calibration) if v.stereo_calibration else None,
            classifier=ds.load_ball_classifier(v.ball_classifier) if v.ball_classifier else None)
        self.fisheye = FisheyeBallLocator(
            c.robot, c.field, table, min_area_px=v.fisheye_min_area_px, min_roundness=v.fisheye_min_roundness,
            calibration=ds.load_fisheye_calibration(v.fisheye_calibration) if v.fisheye_calibration else None,
            robots=v.fisheye_robots, lines=c.rps.localization.enabled)
        self.period = v.frame_period_ns
        self.stamp = self.body.clocks.make_stamper()
        self.rng = np.random.default_rng([c.sim.seed, 55])
        self.head = c.robot.T_robot_head(0.0)[:3, 3]
        self.T_field_robot = g.field_from_robot(*self.pose)
        self.stats = {"stereo": CameraStats(), "fisheye": CameraStats(), "fisheye_air": CameraStats()}
        r = c.robot
        self.L = np.zeros((r.stereo_height_px, r.stereo_width_px, 3), np.uint8)
        self.R = np.zeros_like(self.L)
        self.F = np.zeros((r.fisheye_size_px, r.fisheye_size_px, 3), np.uint8)
        self.t = 10_000_000_000
        self.seq = 0

    # --- the head --------------------------------------------------------------------

    def pan_to(self, angle_rad: float) -> float:
        """Pan the true head there; the angle the board reports."""
        r = self.cfg.robot
        self.keeper.set_target_steps(r.pan_steps(angle_rad), 0x7FFF, self.keeper.t_ns)
        self.keeper.step(self.keeper.t_ns + 1_000_000_000)
        return r.pan_angle(self.keeper.position_steps())

    # --- one frame pair / one fisheye frame -------------------------------------------

    def _scene(self, xyz, vel) -> Scene:
        return Scene(tuple(g.apply(self.T_field_robot, np.asarray(xyz, float))), tuple(self.T_field_robot[:3, :3] @ vel),
                     self.pose)

    def stereo_pair(self, path, t_left: float, phase_s: float, reported_pan: float, record: bool = True) -> None:
        """Left at ``t_left`` s, right ``phase_s`` later; ``path(t)`` -> (xyz, vel) robot frame."""
        rf = self.cfg.field.ball_radius_m
        pan = self.keeper.pan_rad()
        (xl, vl), (xr, vr) = path(t_left), path(t_left + phase_s)
        self.renderer.render_stereo("left", self._scene(xl, vl), pan, 0.0, self.L)
        self.renderer.render_stereo("right", self._scene(xr, vr), pan, 0.0, self.R)
        tl_ns = self.t + int(t_left * 1e9)
        sl, sr = self.stamp("left", tl_ns), self.stamp("right", tl_ns + int(phase_s * 1e9))
        self.seq += 1
        obs = self.stereo.locate(self.L, sl, self.R, sr, reported_pan, reported_pan, self.seq)
        if not record:
            return
        field_xyz = g.apply(self.T_field_robot, np.asarray(xl, float))
        dist = float(np.linalg.norm(np.asarray(xl) - self.head))
        inside = dist <= MAX_RANGE_M and all(self.body.ball_wholly_inside(c, self.pose, pan, field_xyz, rf)
                                             for c in ("left", "right"))
        st = self.stats["stereo"]
        if not inside:
            st.other_fixes += int(obs.seen)
        elif obs.seen:
            err = float(np.linalg.norm(np.array([obs.x_m, obs.y_m, obs.z_m]) - xl))
            st.fix(dist, float(np.linalg.norm(vl)), err / dist)
        else:
            st.miss(obs.miss)

    def fisheye_frame(self, xyz, vel) -> None:
        """On the floor: the ground range's error; in the air (``fisheye_air``): the 3D error,
        both relative to the floor distance from the robot centre."""
        rf = self.cfg.field.ball_radius_m
        self.renderer.render_fisheye(self._scene(xyz, vel), self.F)
        self.seq += 1
        obs = self.fisheye.locate(self.F, self.seq, self.seq)
        field_xyz = g.apply(self.T_field_robot, np.asarray(xyz, float))
        rng = math.hypot(xyz[0], xyz[1])
        air = xyz[2] > rf + 0.05
        inside = rng <= MAX_RANGE_M and self.body.ball_wholly_inside("fisheye", self.pose, 0.0, field_xyz, rf)
        st = self.stats["fisheye_air" if air else "fisheye"]
        if not inside:
            st.other_fixes += int(obs.seen)
        elif obs.seen:
            err = (math.dist((obs.x_m, obs.y_m, obs.z_m), xyz) if air
                   else math.hypot(obs.x_m - xyz[0], obs.y_m - xyz[1]))
            st.fix(rng, float(np.linalg.norm(vel)), err / rng, bearing_error_deg((obs.x_m, obs.y_m), xyz[:2]))
        else:
            st.miss(obs.miss)

    # --- sets ----------------------------------------------------------------------------

    def in_field(self, xyz) -> bool:
        f = self.cfg.field
        x, y, _ = g.apply(self.T_field_robot, np.asarray(xyz, float))
        return abs(x) < f.half_length_m - 0.15 and abs(y) < f.half_width_m - 0.15

    def stereo_target(self, reported_pan: float) -> np.ndarray:
        rf = self.cfg.field.ball_radius_m
        half = math.radians(self.cfg.robot.stereo_hfov_deg) / 2 * 0.85
        while True:
            d = self.rng.uniform(0.5, MAX_RANGE_M)
            b = reported_pan + self.rng.uniform(-half, half)
            z = rf if self.rng.random() < 0.6 else self.rng.uniform(rf, 1.2)
            p = np.array([self.head[0] + d * math.cos(b), self.head[1] + d * math.sin(b), z])
            if self.in_field(p):
                return p

    def static_stereo(self, n: int, progress=None) -> None:
        for i in range(n):
            if progress:
                progress(i, n, "static stereo")
            pan = self.pan_to(self.cfg.robot.pan_home_rad + self.rng.uniform(-0.6, 0.6))
            p = self.stereo_target(pan)
            phase = self.rng.uniform(0.2, 0.9) * self.period / 1e9
            for k in range(3):
                self.stereo_pair(lambda t: (p, np.zeros(3)), k * self.period / 1e9, phase, pan, record=k > 0)
            self.t += 10_000_000_000
            self.stereo._prev_right = None  # another scene: the last right ray is of no use

    def moving_stereo(self, n: int, progress=None) -> None:
        rf = self.cfg.field.ball_radius_m
        for i in range(n):
            if progress:
                progress(i, n, "moving stereo")
            pan = self.pan_to(self.cfg.robot.pan_home_rad + self.rng.uniform(-0.6, 0.6))
            p0 = self.stereo_target(pan)
            speed = self.rng.uniform(0.5, 5.0)
            heading = self.rng.uniform(-math.pi, math.pi)
            flying = p0[2] > rf + 0.05
            v0 = np.array([speed * math.cos(heading), speed * math.sin(heading), self.rng.uniform(0, 2) if flying else 0])
            if flying:
                v0 *= speed / np.linalg.norm(v0)
            path = _ballistic(p0, v0, rf) if flying else (lambda t, p0=p0, v0=v0: (p0 + v0 * t, v0))
            phase = self.rng.uniform(0.2, 0.9) * self.period / 1e9
            for k in range(25):
                t = k * self.period / 1e9
                if not self.in_field(path(t)[0]):
                    break
                self.stereo_pair(path, t, phase, pan, record=k > 0)
            self.t += 10_000_000_000
            self.stereo._prev_right = None

    def fisheye_sets(self, n_static: int, n_moving: int, progress=None) -> None:
        """Balls on the floor (static and rolling), then a third as many still in the air, 0.25-0.9 m."""
        rf = self.cfg.field.ball_radius_m
        n_air = n_static // 3
        for i in range(n_static + n_moving + n_air):
            if progress:
                progress(i, n_static + n_moving + n_air, "fisheye")
            while True:
                d = math.exp(self.rng.uniform(math.log(0.45), math.log(MAX_RANGE_M)))
                b = self.rng.uniform(-math.pi, math.pi)
                p = np.array([d * math.cos(b), d * math.sin(b), rf])
                if self.in_field(p):
                    break
            in_air = i >= n_static + n_moving  # still, in the air
            if in_air:
                p[2] = self.rng.uniform(0.25, 0.9)
            if i < n_static or in_air:
                self.fisheye_frame(p, np.zeros(3))
                continue
            v = self.rng.uniform(0.5, 5.0) * np.array([*_unit(self.rng.uniform(-math.pi, math.pi)), 0.0])
            for k in range(10):
                q = p + v * k * self.period / 1e9
                if not self.in_field(q):
                    break
                self.fisheye_frame(q, v)

    def robot_set(self, n: int, progress=None) -> dict:
        """Other robots (1-3 a frame, 0.8-6 m from the keeper, any heading, either team's marker)
        in ``n`` fisheye frames: found (a reported centre within ``ROBOT_HIT_M``) by distance band,
        the error of the nearest report, false reports (on the field, near no robot) per frame."""
        if not self.fisheye.robots:
            return {}
        f, rf = self.cfg.field, self.cfg.field.ball_radius_m
        bands = {name: [0, 0] for name in ROBOT_BANDS}
        errors, false, frame_s = [], 0, []
        for i in range(n):
            if progress:
                progress(i, n, "robots")
            boxes: list[RobotBox] = []
            for _ in range(int(self.rng.integers(1, 4))):
                for _try in range(100):
                    d = self.rng.uniform(0.8, 6.0)
                    b = self.rng.uniform(-math.pi, math.pi)
                    x, y, _ = g.apply(self.T_field_robot, np.array([d * math.cos(b), d * math.sin(b), 0.0]))
                    if (abs(x) < f.half_length_m - 0.3 and abs(y) < f.half_width_m - 0.3
                            and all(math.hypot(x - o.x_m, y - o.y_m) > 0.8 for o in boxes)):
                        boxes.append(RobotBox(float(x), float(y), float(self.rng.uniform(-math.pi, math.pi)),
                                              marker=Color.CYAN if self.rng.random() < 0.5 else Color.MAGENTA))
                        break
            ball = (float(self.rng.uniform(-2.0, 2.0)), float(self.rng.uniform(-2.5, 2.5)), rf)
            self.renderer.render_fisheye(Scene(ball, (0.0, 0.0, 0.0), self.pose, tuple(boxes)), self.F)
            t0 = time.perf_counter()
            local = self.fisheye.robot_positions(self.F)
            frame_s.append(time.perf_counter() - t0)
            found = [p for p in (g.apply(self.T_field_robot, np.array([x, y, 0.0]))[:2] for x, y in local)
                     if abs(p[0]) <= f.half_length_m and abs(p[1]) <= f.half_width_m]  # as the RPS keeps them
            for o in boxes:
                d = math.hypot(o.x_m - self.pose[0], o.y_m - self.pose[1])
                near = min((math.hypot(p[0] - o.x_m, p[1] - o.y_m) for p in found), default=math.inf)
                band = next(name for name, (lo, hi) in ROBOT_BANDS.items() if lo <= d < hi)
                bands[band][1] += 1
                if near <= ROBOT_HIT_M:
                    bands[band][0] += 1
                    errors.append(near)
            false += sum(all(math.hypot(p[0] - o.x_m, p[1] - o.y_m) > ROBOT_HIT_M for o in boxes) for p in found)
        total = sum(v[1] for v in bands.values())
        return {"frames": n, "robots": total, "detection_rate": sum(v[0] for v in bands.values()) / max(1, total),
                "by_band": {k: {"robots": v[1], "detection_rate": v[0] / max(1, v[1])} for k, v in bands.items()},
                "error_m_p50": float(np.percentile(errors, 50)) if errors else None,
                "error_m_p95": float(np.percentile(errors, 95)) if errors else None,
                "false_per_frame": false / max(1, n),
                "ms_per_frame_p50": 1e3 * float(np.median(frame_s)) if frame_s else None}


    def line_set(self, n: int, progress=None) -> dict:
        """The keeper's self-localisation by the field's lines (docs/world-model.md) in ``n`` fisheye
        frames: the keeper anywhere a keeper stands (0.2-0.9 m before its goal line, within 1.2 m of
        the middle, turned up to 20 degrees off its heading), the fit started 10 cm and 3 degrees
        off the truth in a random direction (odometry that has drifted); a frame without a fit counts.
        In the same frames, a lost keeper's search (``search_pose``) started 0.45 m and 15 degrees
        off: found (within 5 cm and 2 degrees), wrong (a pose further off), or no answer."""
        c, loc_cfg = self.cfg, self.cfg.rps.localization
        if not self.fisheye.lines or not loc_cfg.enabled:
            return {}
        lines = FieldLineMap(c.field, loc_cfg.map_res_m)
        base = base_pose(c.field, c.planner)
        pos, head, points_s, fit_s, none = [], [], [], [], 0
        search = {"found": 0, "wrong": 0, "none": 0}
        search_s, search_err = [], []
        for i in range(n):
            if progress:
                progress(i, n, "lines")
            pose = (c.field.our_goal_line_x_m + float(self.rng.uniform(0.2, 0.9)), float(self.rng.uniform(-1.2, 1.2)),
                    base.theta_rad + math.radians(float(self.rng.uniform(-20.0, 20.0))))
            ball = (float(self.rng.uniform(-3.0, 0.0)), float(self.rng.uniform(-2.0, 2.0)), c.field.ball_radius_m)
            self.renderer.render_fisheye(Scene(ball, (0.0, 0.0, 0.0), pose), self.F)
            t0 = time.perf_counter()
            pts = self.fisheye.line_points(self.F)
            t1 = time.perf_counter()
            way = float(self.rng.uniform(-math.pi, math.pi))
            prior = (pose[0] + 0.1 * math.cos(way), pose[1] + 0.1 * math.sin(way),
                     pose[2] + math.radians(3.0) * (1 if self.rng.random() < 0.5 else -1))
            fit = fit_pose(lines, pts.astype(np.float64), prior, loc_cfg)
            points_s.append(t1 - t0)
            fit_s.append(time.perf_counter() - t1)
            far = (pose[0] + 0.45 * math.cos(way), pose[1] + 0.45 * math.sin(way),
                   pose[2] + math.radians(15.0) * (1 if self.rng.random() < 0.5 else -1))
            t2 = time.perf_counter()
            found = search_pose(lines, pts.astype(np.float64), far, loc_cfg)
            search_s.append(time.perf_counter() - t2)
            if found is None:
                search["none"] += 1
            else:
                e_m = math.hypot(found.x_m - pose[0], found.y_m - pose[1])
                e_deg = abs(math.degrees(g.wrap_angle(found.theta_rad - pose[2])))
                search["found" if e_m < 0.05 and e_deg < 2.0 else "wrong"] += 1
                search_err.append(e_m)
            if fit is None:
                none += 1
                continue
            pos.append(math.hypot(fit.x_m - pose[0], fit.y_m - pose[1]))
            head.append(abs(math.degrees(g.wrap_angle(fit.theta_rad - pose[2]))))

        def pct(v, q):
            return float(np.percentile(v, q)) if v else None
        return {"frames": n, "fit_rate": (n - none) / max(1, n), "pose_err_m_p50": pct(pos, 50),
                "pose_err_m_p95": pct(pos, 95), "heading_err_deg_p50": pct(head, 50),
                "heading_err_deg_p95": pct(head, 95), "points_ms_p50": 1e3 * float(np.median(points_s)),
                "fit_ms_p50": 1e3 * float(np.median(fit_s)),
                "search": {**search, "pose_err_m_p95": pct(search_err, 95),
                           "ms_p50": 1e3 * float(np.median(search_s))}}


def _unit(a: float) -> tuple[float, float]:
    return math.cos(a), math.sin(a)


def _ballistic(p0: np.ndarray, v0: np.ndarray, floor_z: float):
    def at(t: float):
        p = p0 + v0 * t + np.array([0.0, 0.0, -0.5 * GRAVITY * t * t])
        v = v0 + np.array([0.0, 0.0, -GRAVITY * t])
        if p[2] < floor_z:  # landed: roll on (no bounce, enough for a view's worth of frames)
            p[2], v[2] = floor_z, 0.0
        return p, v
    return at


def run(cfg, n_static: int = 150, n_moving: int = 40, progress=None) -> dict:
    """Both cameras' statistics on the hall's true robot with the stack configured by ``cfg``."""
    b = _Bench(cfg)
    b.static_stereo(n_static, progress)
    b.moving_stereo(n_moving, progress)
    b.fisheye_sets(n_static, n_moving, progress)
    robots = b.robot_set(max(20, n_static // 3), progress)
    lines = b.line_set(max(20, n_static // 3), progress)
    s = {k: v.summary() for k, v in b.stats.items()}
    st, fe = s["stereo"], s["fisheye"]
    flat = {"stereo.static.error_rel_p95": st["static"]["error_rel_p95"],
            "stereo.moving.error_rel_p95": st["moving"]["error_rel_p95"],
            "stereo.detection_rate": st["detection_rate"],
            "fisheye.bearing_err_p95_deg": fe.get("bearing_err_deg_p95"),
            "fisheye.range_rel_p95": fe["error_rel_p95"],
            "fisheye.detection_rate": fe["detection_rate"],
            "fisheye.air.error_rel_p95": s["fisheye_air"]["error_rel_p95"],
            "fisheye.air.detection_rate": s["fisheye_air"]["detection_rate"]}
    return {"sim": {"tolerances": cfg.sim.tolerances, "robot_seed": cfg.sim.robot_seed, "seed": cfg.sim.seed,
                    "stereo_calibration": cfg.vision.stereo_calibration,
                    "fisheye_calibration": cfg.vision.fisheye_calibration, "color_table": cfg.vision.color_table,
                    "stereo": st, "fisheye": fe, "fisheye_air": s["fisheye_air"], "robots": robots,
                    "lines": lines}, **flat,
            "fisheye.robots.detection_rate": robots.get("detection_rate"),
            "fisheye.robots.false_per_frame": robots.get("false_per_frame"),
            "fisheye.lines.pose_err_m_p95": lines.get("pose_err_m_p95"),
            "fisheye.lines.heading_err_deg_p95": lines.get("heading_err_deg_p95"),
            "fisheye.lines.fit_rate": lines.get("fit_rate"),
            "fisheye.lines.search_found": lines.get("search", {}).get("found"),
            "fisheye.lines.search_wrong": lines.get("search", {}).get("wrong"),
            "_points": {k: v.points() for k, v in b.stats.items()}}


TARGETS = {"stereo.static.error_rel_p95": ("<=", 0.03), "stereo.moving.error_rel_p95": ("<=", 0.05),
           "stereo.detection_rate": (">=", 0.95), "fisheye.bearing_err_p95_deg": ("<=", 1.0),
           "fisheye.range_rel_p95": ("<=", 0.03)}


def format_result(r: dict) -> str:
    from kerberos.sim.vision_stats import format_lines

    s = r["sim"]
    lines = [f"ball vision on the hall's robot (tolerances {'on' if s['tolerances'] else 'off'}, build "
             f"{s['robot_seed']}, hall seed {s['seed']}); stereo calibration {s['stereo_calibration'] or '-'}, "
             f"fisheye calibration {s['fisheye_calibration'] or '-'}, colour table {s['color_table'] or 'HSV'}"]
    rows = (format_lines("stereo", s["stereo"]) + format_lines("fisheye", s["fisheye"])
            + format_lines("fisheye_air", s["fisheye_air"]))
    rb = s.get("robots") or {}
    if rb:
        bands = ", ".join(f"{k} m {v['detection_rate']:.1%} of {v['robots']}" for k, v in rb["by_band"].items())
        rows.append(("fisheye robots", f"{rb['detection_rate']:.1%} of {rb['robots']} found ({bands}); centre error "
                     f"p50 {rb['error_m_p50'] or 0:.3f} m, p95 {rb['error_m_p95'] or 0:.3f} m; false "
                     f"{rb['false_per_frame']:.3f} per frame; {rb['ms_per_frame_p50'] or 0:.2f} ms per frame"))
    ln = s.get("lines") or {}
    if ln:
        rows.append(("fisheye lines (self-localisation)",
                     f"fitted in {ln['fit_rate']:.1%} of {ln['frames']} frames from 10 cm and 3 deg off; pose error "
                     f"p50 {ln['pose_err_m_p50'] or 0:.3f} m, p95 {ln['pose_err_m_p95'] or 0:.3f} m; heading p50 "
                     f"{ln['heading_err_deg_p50'] or 0:.2f}, p95 {ln['heading_err_deg_p95'] or 0:.2f} deg; "
                     f"{ln['points_ms_p50']:.2f} ms points, {ln['fit_ms_p50']:.2f} ms fit per frame"))
        se = ln["search"]
        rows.append(("... a lost keeper's search (0.45 m, 15 deg off)",
                     f"found {se['found']}, wrong {se['wrong']}, no answer {se['none']} of {ln['frames']} frames; "
                     f"pose error p95 {se['pose_err_m_p95'] or 0:.3f} m; {se['ms_p50']:.1f} ms a search"))
    width = max(len(k) for k, _ in rows)
    lines += [f"{k:<{width}}  {v}" for k, v in rows]
    for key, (op, target) in TARGETS.items():
        v = r[key]
        met = v is not None and (v <= target if op == "<=" else v >= target)
        lines.append(f"{key:<32} {'-' if v is None else round(v, 4):>8}   target {op} {target:<5} "
                     f"{'met' if met else 'NOT met'}")
    return "\n".join(lines)


def draw(r: dict, path) -> None:
    """Error / distance against distance: stereo static (orange), moving (red), fisheye (cyan)."""
    import cv2

    w, h, x0, y0, x1, y1, max_d, max_rel = 900, 380, 60, 20, 880, 330, 8.0, 0.15
    img = np.full((h, w, 3), 250, np.uint8)

    def px(d, rel):
        return int(x0 + (x1 - x0) * min(d, max_d) / max_d), int(y1 - (y1 - y0) * min(rel, max_rel) / max_rel)

    for rel in (0.03, 0.05, 0.1, 0.15):
        cv2.line(img, px(0, rel), px(max_d, rel), (205, 205, 205), 1)
        cv2.putText(img, f"{rel * 100:g}%", (8, px(0, rel)[1] + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (40, 40, 40), 1)
    for d in range(0, int(max_d) + 1):
        cv2.putText(img, f"{d} m", (px(d, 0)[0] - 8, y1 + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (40, 40, 40), 1)
    cv2.line(img, px(0, 0.1), px(max_d, 0.1), (0, 0, 200), 2)
    colours = {("fisheye", "static"): (200, 160, 0), ("fisheye", "moving"): (140, 110, 0),
               ("stereo", "static"): (0, 140, 250), ("stereo", "moving"): (40, 40, 220),
               ("fisheye_air", "static"): (160, 40, 160)}
    for cam in ("fisheye", "fisheye_air", "stereo"):
        for d, kind, rel in r["_points"][cam]:
            col = colours.get((cam, kind))
            if col is not None:
                cv2.circle(img, px(d, rel), 2, col, -1)
    cv2.rectangle(img, (x0, y0), (x1, y1), (40, 40, 40), 1)
    cv2.putText(img, "error/distance vs distance: stereo static orange, moving red; fisheye static cyan, moving "
                     "dark cyan, in the air purple; red line: seed's 10%", (x0, h - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (40, 40, 40), 1,
                cv2.LINE_AA)
    cv2.imwrite(str(path), img)
