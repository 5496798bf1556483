"""What a match measured: outcomes, localisation errors, frames, latency; as table, JSON, PNG."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from kerberos.sim.vision_stats import format_lines
from kerberos.world.field import FieldConfig


@dataclass
class ShotRecord:
    index: int
    kind: str
    from_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]
    on_target: bool
    outcome: str = ""  # goal | saved | off_target
    end: str = ""  # how the referee ended it (goal, cleared, stopped, wide, timeout)
    duration_s: float = 0.0
    ball_path: list = field(default_factory=list)  # (t_ns, x, y, z)
    keeper_path: list = field(default_factory=list)  # (t_ns, x, y)


@dataclass
class MatchResult:
    clock: str
    processes: bool
    seed: int
    shots: list[ShotRecord] = field(default_factory=list)
    exposed: Counter = field(default_factory=Counter)
    processed: Counter = field(default_factory=Counter)
    stereo_errors: list = field(default_factory=list)  # (distance_m, error_m)
    fisheye_errors: list = field(default_factory=list)  # ball on the floor
    fisheye_air_errors: list = field(default_factory=list)  # ball in the air: the fisheye cannot range it
    latencies_ms: list = field(default_factory=list)  # lockstep: exposure to wheel command, wall time
    command_latency: dict = field(default_factory=dict)  # realtime: per controller, capture to serial write
    kicks_fired: int = 0
    wheel_writes_s: list = field(default_factory=list)  # host monotonic time of every wheel command
    # the drive's own loop: the time of each of its steps (its odometry's t_ns), as the drive's
    # clock read it just before its wheel write (realtime: host monotonic; lockstep: sim time)
    drive_steps_s: list = field(default_factory=list)
    lockstep_timeouts: int = 0
    situations: dict = field(default_factory=dict)
    health: dict = field(default_factory=dict)
    board_errors: dict = field(default_factory=dict)
    wall_s: float = 0.0
    vision: dict = field(default_factory=dict)  # per camera: detection rate, misses, error by band (vision_stats)
    vision_points: dict = field(default_factory=dict)  # per camera: (distance, motion, relative error) of each fix
    robot_build: dict = field(default_factory=dict)  # the hall's true robot against the drawing (tolerances)
    pan_latency_ms: float | None = None  # the pan board's latency as the stack measured it (its last pan state)
    # the keeper's pose in the RPS against the truth at each fisheye frame's capture: (capture s, error m,
    # error deg) of the pose the RPS uses (odometry corrected by the lines), then (m, deg) of the odometry alone
    pose_errors: list = field(default_factory=list)

    def summary(self) -> dict:
        n = Counter(s.outcome for s in self.shots)
        faced = n["saved"] + n["goal"]
        return {
            "shots": len(self.shots), "saves": n["saved"], "goals": n["goal"], "off_target": n["off_target"],
            "save_rate": round(n["saved"] / faced, 4) if faced else None,
            "stereo": _error_stats(self.stereo_errors), "fisheye": _error_stats(self.fisheye_errors),
            "fisheye_ball_in_air": _error_stats(self.fisheye_air_errors),
            "frames": {cam: {"exposed": self.exposed[cam], "processed": self.processed[cam],
                             "dropped": max(0, self.exposed[cam] - self.processed[cam])}
                       for cam in ("left", "right", "fisheye")},
            "latency_ms": self._latency(),
            "command_latency_ms": self.command_latency, "kicks_fired": self.kicks_fired,
            "control_loop": self._control_loop(),
            "commands_refused": sum(h.get("refused", 0) for h in self.health.values()),
            "clock": self.clock, "processes": self.processes, "seed": self.seed,
            "lockstep_timeouts": self.lockstep_timeouts, "situations": self.situations,
            "wall_s": round(self.wall_s, 2),
            "per_shot": [{"index": s.index, "kind": s.kind, "from_m": list(s.from_m),
                          "velocity_mps": list(s.velocity_mps), "outcome": s.outcome, "end": s.end,
                          "on_target": s.on_target, "duration_s": round(s.duration_s, 3)} for s in self.shots],
            "health": self.health, "board_crc_errors": self.board_errors,
            "vision": self.vision, "robot_build": self.robot_build, "pan_latency_ms": self.pan_latency_ms,
            "self_pose": self._self_pose(),
        }

    def _self_pose(self) -> dict:
        """Where the stack thinks the keeper is against where it is (seed 4.4.1, 7.2.1), over every
        fisheye frame's state: the RPS's pose (odometry corrected by the field's lines) and the
        odometry alone."""
        e = np.asarray(self.pose_errors, float).reshape(-1, 5)
        out = {"n": int(len(e))}
        for k, (i, j) in {"rps": (1, 2), "odometry": (3, 4)}.items():
            out[k] = {"error_m": {**_percentiles(e[:, i], (50, 95)), "max": round(float(e[:, i].max()), 4) if len(e) else None},
                      "error_deg": {**_percentiles(e[:, j], (50, 95)), "max": round(float(e[:, j].max()), 3) if len(e) else None}}
        return out

    def _control_loop(self) -> dict:
        """The period of the stack's output, twice: the wheel commands as the board received them
        (``writes_s``; realtime: the 50 Hz drive loop and the commands between; the simulated
        board's own wake-ups in the hall's process are in it), and the drive's steps by its own
        clock (``steps_s``: what the robot's loop did, whatever the simulated board's thread).
        Both in host monotonic seconds in realtime, so a test can cut them into phases."""
        out = {}
        for name, times in (("", self.wheel_writes_s), ("drive_", self.drive_steps_s)):
            t = np.asarray(times)
            gaps = np.diff(t) * 1e3 if t.size > 1 else np.asarray([])
            out[f"{name}period_ms"] = _percentiles(gaps, (50, 99))
            out[f"{name}max_period_ms"] = round(float(gaps.max()), 3) if gaps.size else None
        t = self.wheel_writes_s
        return {**out, "writes": len(t), "writes_s": [round(x, 4) for x in t],
                "steps_s": [round(x, 4) for x in self.drive_steps_s]}

    def _latency(self) -> dict:
        """Frame to command: the drive's capture-to-serial-write in realtime (measured by the
        drive controller, per command); in lockstep the hall's exposure-to-wheel-command, wall."""
        drive = self.command_latency.get("drive")
        if self.clock == "realtime" and drive:
            return {"p50": drive["p50"], "p99": drive["p99"], "n": drive["n"], "measured": "drive: capture to serial write"}
        return {**_percentiles(self.latencies_ms, (50, 99)), "n": len(self.latencies_ms),
                "measured": "hall: exposure to wheel command (wall)"}

    def write_json(self, path: Path) -> None:
        Path(path).write_text(json.dumps(self.summary(), indent=2))


def _percentiles(values, ps) -> dict:
    if len(values) == 0:
        return {f"p{p}": None for p in ps}
    a = np.asarray(values, dtype=float)
    return {f"p{p}": round(float(np.percentile(a, p)), 3) for p in ps}


def _error_stats(pairs) -> dict:
    if not pairs:
        return {"n": 0, "error_m": _percentiles([], (50, 95)), "relative": _percentiles([], (50, 95))}
    d = np.array([p[0] for p in pairs])
    e = np.array([p[1] for p in pairs])
    return {"n": len(pairs), "error_m": _percentiles(e, (50, 95)),
            "relative": _percentiles(e / np.maximum(d, 0.1), (50, 95)),
            "distance_m": _percentiles(d, (50, 95))}


def format_table(s: dict) -> str:
    """The summary as the table ``kerberos sim`` prints."""
    def pct(x):
        return "-" if x is None else f"{100 * x:.1f}%"

    def m(x):
        return "-" if x is None else f"{x:.3f}"

    rows = [("shots", s["shots"]), ("saves", s["saves"]), ("goals", s["goals"]),
            ("off target", s["off_target"]), ("save rate", "-" if s["save_rate"] is None else f"{s['save_rate']:.2f}")]
    for cam, label in (("stereo", "stereo"), ("fisheye", "fisheye (ball on floor)"),
                       ("fisheye_ball_in_air", "fisheye (ball in air)")):
        st = s[cam]
        rows.append((f"{label} error m p50/p95 (n={st['n']})", f"{m(st['error_m']['p50'])} / {m(st['error_m']['p95'])}"))
        rows.append((f"{label} error / distance p50/p95", f"{pct(st['relative']['p50'])} / {pct(st['relative']['p95'])}"))
    for cam, v in s.get("vision", {}).items():
        rows.extend(format_lines(cam, v))
    for cam, f in s["frames"].items():
        rows.append((f"frames {cam} processed/dropped", f"{f['processed']} / {f['dropped']}"))
    lat = s["latency_ms"]
    rows.append((f"frame-to-command latency ms p50/p99 (n={lat['n']})", f"{m(lat['p50'])} / {m(lat['p99'])}"))
    rows.append(("  measured", lat["measured"]))
    rows.append(("kicks fired / commands refused", f"{s['kicks_fired']} / {s['commands_refused']}"))
    fixes = {k.removeprefix("fixes_"): int(v) for k, v in s["health"].get("rps", {}).get("figures", {}).items()
             if k.startswith("fixes_")}
    if fixes:  # kerberos.world.rps: "late" fixes went into the track in their place
        refused = ", ".join(f"{k} {n}" for k, n in sorted(fixes.items())
                            if k not in ("used", "late", "unseen", "still_floor") and n)
        rows.append(("RPS fixes used / refused",
                     f"{fixes.get('used', 0)} ({fixes.get('late', 0)} late) / {refused or 'none'}; "
                     f"no ball in {fixes.get('unseen', 0)}, track restarted on still floor fixes {fixes.get('still_floor', 0)}"))
    figures = s["health"].get("rps", {}).get("figures", {})
    if "track_resets" in figures:  # kerberos.world.ball_track: kicks and rebounds (undone); the look back's drops
        rows.append(("ball track resets (undone) / points dropped looking back",
                     f"{int(figures['track_resets'])} ({int(figures.get('track_reverted', 0))}) / "
                     f"{int(figures.get('track_dropped', 0))}"))
    sp = s.get("self_pose")
    if sp and sp["n"]:
        for k, label in (("rps", "keeper pose error (RPS: odometry + lines)"), ("odometry", "keeper pose error (odometry alone)")):
            e, d = sp[k]["error_m"], sp[k]["error_deg"]
            rows.append((f"{label} m p50/p95/max", f"{m(e['p50'])} / {m(e['p95'])} / {m(e['max'])}; "
                                                   f"deg {d['p50']:.2f} / {d['p95']:.2f} / {d['max']:.2f}"))
        fits = s["health"].get("rps", {}).get("figures", {})
        if "fits_used" in fits:
            rows.append(("  line fits used / refused / none / reopened; searches / relocalised",
                         " / ".join(str(int(fits.get(k, 0))) for k in ("fits_used", "fits_refused", "fits_none", "reopened"))
                         + "; " + " / ".join(str(int(fits.get(k, 0))) for k in ("searches", "relocalised"))))
    if s.get("pan_latency_ms") is not None:
        lost = s.get("robot_build", {}).get("pan_lost_steps", 0)
        rows.append(("pan latency ms as measured / steps lost", f"{s['pan_latency_ms']:.1f} / {lost}"))
    rows.append(("clock / processes", f"{s['clock']} / {'one per actor' if s['processes'] else 'one'}"))
    if s["lockstep_timeouts"]:
        rows.append(("lockstep timeouts", s["lockstep_timeouts"]))
    rows.append(("wall time s", s["wall_s"]))
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


_OUTCOME_BGR = {"goal": (40, 40, 230), "saved": (60, 200, 60), "off_target": (160, 160, 160)}


def draw_report(result: MatchResult, field: FieldConfig, path: Path, px_per_m: int = 80) -> None:
    """Top view of the field: shot paths coloured by outcome, the keeper's path in blue."""
    margin = 0.8
    w = int((field.length_m + 2 * margin) * px_per_m)
    h = int((field.width_m + 2 * margin) * px_per_m) + 40
    img = np.full((h, w, 3), (60, 120, 50), np.uint8)

    def px(x, y):
        return (int((x + field.half_length_m + margin) * px_per_m), int((field.half_width_m + margin - y) * px_per_m))

    white = (240, 240, 240)
    cv2.rectangle(img, px(-field.half_length_m, field.half_width_m), px(field.half_length_m, -field.half_width_m), white, 2)
    cv2.line(img, px(0, field.half_width_m), px(0, -field.half_width_m), white, 2)
    cv2.circle(img, px(0, 0), int(field.centre_circle_radius_m * px_per_m), white, 2)
    gw, gd = field.half_goal_width_m, field.goal_depth_m
    for sx, col in ((-1, (200, 90, 30)), (1, (30, 200, 220))):
        x0 = sx * field.half_length_m
        cv2.rectangle(img, px(x0, gw), px(x0 + sx * gd, -gw), col, -1)
    for s in result.shots:
        col = _OUTCOME_BGR.get(s.outcome, white)
        pts = np.array([px(p[1], p[2]) for p in s.ball_path], np.int32)
        if len(pts) > 1:
            cv2.polylines(img, [pts], False, col, 2, cv2.LINE_AA)
        cv2.circle(img, px(s.from_m[0], s.from_m[1]), 5, col, -1)
        kp = np.array([px(p[1], p[2]) for p in s.keeper_path], np.int32)
        if len(kp) > 1:
            cv2.polylines(img, [kp], False, (255, 120, 0), 2, cv2.LINE_AA)
    summ = result.summary()
    text = (f"shots {summ['shots']}  saves {summ['saves']}  goals {summ['goals']}  off target {summ['off_target']}"
            f"  |  green saved, red goal, grey off target, blue keeper")
    cv2.putText(img, text, (10, h - 14), cv2.FONT_HERSHEY_SIMPLEX, 0.5, white, 1, cv2.LINE_AA)
    panels = [img, _error_panel(result, w)]
    if result.pose_errors:
        panels.append(_pose_panel(result, w))
    cv2.imwrite(str(path), np.vstack(panels))


def _pose_panel(result: MatchResult, w: int, h: int = 220, max_err_m: float = 0.2) -> np.ndarray:
    """The keeper's pose error against the match's time: the RPS's (odometry corrected by the
    field's lines) blue, the odometry alone orange."""
    img = np.full((h, w, 3), 250, np.uint8)
    x0, y0, x1, y1 = 60, 16, w - 20, h - 40
    e = np.asarray(result.pose_errors, float)
    t = e[:, 0] - e[0, 0]
    span = max(float(t[-1]), 1.0)

    def px(ts, err):
        return np.stack([x0 + (x1 - x0) * ts / span, y1 - (y1 - y0) * np.minimum(err, max_err_m) / max_err_m],
                        axis=-1).astype(np.int32)

    grey, black = (200, 200, 200), (40, 40, 40)
    for err in (0.05, 0.1, 0.15, 0.2):
        y = int(px(np.array([0.0]), np.array([err]))[0, 1])
        cv2.line(img, (x0, y), (x1, y), grey, 1)
        cv2.putText(img, f"{err:.2f} m", (4, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.38, black, 1)
    for col, c in ((3, (0, 140, 250)), (1, (200, 90, 20))):
        cv2.polylines(img, [px(t, e[:, col])], False, c, 1, cv2.LINE_AA)
    cv2.rectangle(img, (x0, y0), (x1, y1), black, 1)
    cv2.putText(img, f"keeper pose error over the match ({span:.0f} s): blue the RPS's (odometry + field lines), "
                f"orange odometry alone", (x0, h - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.42, black, 1, cv2.LINE_AA)
    return img


def _error_panel(result: MatchResult, w: int, h: int = 300, max_dist_m: float = 10.0,
                 max_rel: float = 0.3) -> np.ndarray:
    """Localisation error / distance against distance: stereo orange, fisheye (floor) cyan."""
    img = np.full((h, w, 3), 250, np.uint8)
    x0, y0, x1, y1 = 60, 20, w - 20, h - 40

    def px(d, rel):
        return (int(x0 + (x1 - x0) * min(d, max_dist_m) / max_dist_m), int(y1 - (y1 - y0) * min(rel, max_rel) / max_rel))

    grey, black = (200, 200, 200), (40, 40, 40)
    for rel in (0.05, 0.1, 0.2, 0.3):
        cv2.line(img, px(0, rel), px(max_dist_m, rel), grey, 1)
        cv2.putText(img, f"{int(rel * 100)}%", (8, px(0, rel)[1] + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, black, 1)
    for d in range(0, int(max_dist_m) + 1):
        cv2.putText(img, f"{d} m", (px(d, 0)[0] - 8, y1 + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4, black, 1)
    cv2.line(img, px(0, 0.1), px(max_dist_m, 0.1), (0, 0, 200), 2)  # the seed's figure, 4.3.6
    for pairs, col in ((result.fisheye_errors, (200, 160, 0)), (result.stereo_errors, (0, 120, 250))):
        for d, e in pairs:
            cv2.circle(img, px(d, e / max(d, 0.1)), 2, col, -1)
    cv2.rectangle(img, (x0, y0), (x1, y1), black, 1)
    cv2.putText(img, "error / distance vs distance: orange stereo, cyan fisheye (ball on floor), red line: seed's 10%",
                (x0, h - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv2.LINE_AA)
    return img
