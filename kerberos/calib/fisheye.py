"""``kerberos calibrate fisheye``: the fisheye from balls at known places on the floor (seed 4.4.2).

Input: a folder with ``positions.json`` ``{"views": [{"image": "ball01.png", "x_m": .., "y_m": ..}]}``
(the ball's centre on the floor in the robot frame, metres) and the images. On a real robot a
team puts a ball on marked spots around the keeper and takes a fisheye image of each; in the
simulator ``kerberos.sim.fisheye_views`` does it with the hall's true camera. The ball is found
in each image by the fisheye locator's own colour step; every fourth view is held back. Both
models are fitted on the others and scored on the held-back views (bearing error in degrees,
ground range error relative to the range, p50/p95); ``--model`` says which one is written.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from kerberos.io import datasets as ds
from kerberos.world import geometry as g
from kerberos.world.field import FieldConfig
from kerberos.world.robot import RobotConfig
from kerberos.world.vision import fisheye as fe
from kerberos.world.vision.colors import ColorTable
from kerberos.world.vision.fisheye_calib import FisheyeCalibration, PolarModel, fit_opencv
from kerberos.world.vision.locate import FisheyeBallLocator

POSITIONS_FILE = "positions.json"
HOLD_BACK_EVERY = 4


def read_views(folder: Path, robot: RobotConfig, field: FieldConfig, table: ColorTable, progress=None):
    """(blob centres (N, 2), floor positions (N, 2), names, names without a ball found)."""
    folder = Path(folder)
    try:
        views = json.loads((folder / POSITIONS_FILE).read_text())["views"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ds.DataError(f"{folder / POSITIONS_FILE}: not a positions file ({exc})") from None
    finder = FisheyeBallLocator(robot, field, table)
    uv, xy, names, missed = [], [], [], []
    for i, v in enumerate(views):
        if progress:
            progress(i, len(views), v.get("image", ""))
        try:
            img = ds.read_image(folder / v["image"])
            pos = (float(v["x_m"]), float(v["y_m"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise ds.DataError(f"{folder / POSITIONS_FILE}: view {i}: {exc!r}") from None
        blob = finder.ball_blob(img)
        if blob is None:
            missed.append(v["image"])
            continue
        uv.append((blob.cx_px, blob.cy_px))
        xy.append(pos)
        names.append(v["image"])
    if progress:
        progress(len(views), len(views), "")
    if len(uv) < 2 * HOLD_BACK_EVERY:
        raise ds.DataError(f"{folder}: the ball was found in {len(uv)} views; at least {2 * HOLD_BACK_EVERY} needed")
    return np.array(uv, float), np.array(xy, float), names, missed


def _errors(est: list, xy: np.ndarray) -> dict:
    bearing, rel, missing = [], [], 0
    for e, (x, y) in zip(est, xy):
        if e is None:
            missing += 1
            continue
        a = math.atan2(e[1], e[0]) - math.atan2(y, x)
        bearing.append(abs(math.degrees(math.remainder(a, 2 * math.pi))))
        rel.append(abs(math.hypot(e[0], e[1]) - math.hypot(x, y)) / math.hypot(x, y))
    out = {"n": len(bearing), "no_fix": missing}
    for name, v in (("bearing_err_deg", bearing), ("range_rel", rel)):
        out[f"{name}_p50"] = round(float(np.percentile(v, 50)), 5) if v else None
        out[f"{name}_p95"] = round(float(np.percentile(v, 95)), 5) if v else None
    return out


OUTLIER_PX = 30.0  # a blob this far from where the drawing puts the ball is something else
REFIT_FACTOR = 4.0  # after a first fit, views with a residual this many times the median are dropped


def fit_both(uv: np.ndarray, xy: np.ndarray, robot: RobotConfig, field: FieldConfig) -> tuple[dict, dict]:
    """Fit both models on all but every fourth view; (models, held-back scores).

    A view whose blob is not the ball (a lamp-lit patch of the wall, say) would pull a
    least-squares fit far off: views more than ``OUTLIER_PX`` from where the drawing puts
    the ball are dropped, and after a first OpenCV fit those with a residual over
    ``REFIT_FACTOR`` times the median (the fit is repeated without them).
    """
    held = np.arange(len(uv)) % HOLD_BACK_EVERY == HOLD_BACK_EVERY - 1
    train = ~held
    nominal = robot.fisheye_model()
    centre = ((nominal.width_px - 1) / 2.0, (nominal.height_px - 1) / 2.0)
    pts = np.column_stack([xy, np.full(len(xy), field.ball_radius_m)])
    drawn = nominal.project(g.apply(g.invert(robot.T_robot_fisheye()), pts))
    sane = np.linalg.norm(drawn - uv, axis=1) < OUTLIER_PX
    fit = train & sane
    model, T, _ = fit_opencv(uv[fit], pts[fit], nominal, robot.T_robot_fisheye())
    res = np.linalg.norm(model.project(g.apply(g.invert(T), pts)) - uv, axis=1)
    fit &= res <= REFIT_FACTOR * max(np.median(res[fit]), 0.25)
    model, T, rms = fit_opencv(uv[fit], pts[fit], nominal, robot.T_robot_fisheye())
    polar = PolarModel.fit(uv[fit], xy[fit], centre)
    max_range = math.hypot(field.length_m + field.goal_depth_m, field.width_m)

    def opencv_locate(u, v):
        f = fe.fisheye_fix(model, T, u, v, field.ball_radius_m, max_range)
        return (f.x_m, f.y_m) if f is not None and f.on_ground else None

    def drawing_locate(u, v):
        f = fe.fisheye_fix(nominal, robot.T_robot_fisheye(), u, v, field.ball_radius_m, max_range)
        return (f.x_m, f.y_m) if f is not None and f.on_ground else None

    def polar_locate(u, v):
        f = polar.locate(u, v)
        return None if f is None else f[:2]

    scores = {name: _errors([fn(u, v) for u, v in uv[held]], xy[held])
              for name, fn in (("polar", polar_locate), ("opencv", opencv_locate), ("drawing", drawing_locate))}
    scores["opencv"]["rms_px"] = round(rms, 4)
    scores["train_views"], scores["held_back_views"] = int(fit.sum()), int(held.sum())
    scores["dropped_views"] = int((train & ~fit).sum())
    return {"polar": FisheyeCalibration("polar", polar=polar),
            "opencv": FisheyeCalibration("opencv", model=model, T_robot_cam=T)}, scores


def calibrate_sim(cfg, folder: Path, out: Path, views: int = 120, model: str = "opencv",
                  table: ColorTable | None = None, progress=None, images_progress=None) -> dict:
    """``calibrate fisheye --sim``: the hall places ``views`` balls and its true fisheye takes them into
    ``folder``; both models are fitted from the images as from a real robot's; ``model`` is written to
    ``out`` (with ``made_from``: which simulated robot). The held-back scores."""
    from kerberos.sim.calib_views import fisheye_views, sim_source

    fisheye_views(cfg, folder, views, progress)
    return fit_and_save(cfg, folder, out, model, table, images_progress, sim_source(cfg))


def fit_and_save(cfg, folder: Path, out: Path, model: str, table: ColorTable | None = None, progress=None,
                 made_from: dict | None = None) -> dict:
    """Fit both models to the views in ``folder``, write ``model`` to ``out``; the held-back scores."""
    uv, xy, _, missed = read_views(folder, cfg.robot, cfg.field, table or ColorTable.from_hsv(), progress)
    models, scores = fit_both(uv, xy, cfg.robot, cfg.field)
    scores["ball_not_found"] = missed
    chosen = models[model]
    ds.save_fisheye_calibration(out, type(chosen)(chosen.kind, chosen.polar, chosen.model, chosen.T_robot_cam, scores),
                                {"made_from": made_from} if made_from else None)
    return scores


def format_scores(s: dict, written: str) -> str:
    def f(x, pct=False):
        return "-" if x is None else (f"{100 * x:.1f}%" if pct else f"{x:.2f}")

    lines = [f"fisheye calibration: {s['train_views']} views fit ({s['dropped_views']} dropped as outliers), "
             f"{s['held_back_views']} held back; "
             f"written: {written}", f"{'model':<10}{'bearing p50/p95 deg':>22}{'range p50/p95':>18}{'no fix':>8}"]
    for name in ("drawing", "polar", "opencv"):
        e = s[name]
        lines.append(f"{name:<10}{f(e['bearing_err_deg_p50']) + ' / ' + f(e['bearing_err_deg_p95']):>22}"
                     f"{f(e['range_rel_p50'], True) + ' / ' + f(e['range_rel_p95'], True):>18}{e['no_fix']:>8}")
    lines.append(f"  (drawing: the nominal model and mount, uncalibrated; opencv reprojection rms "
                 f"{s['opencv']['rms_px']:.3f} px)")
    return "\n".join(lines)
