"""``kerberos calibrate stereo``: a stereo rig from chessboard pairs (seed 4.3.2, 4.3.4).

Finds the chessboard's inner corners in every ``leftNN``/``rightNN`` pair, keeps the pairs
where both images show the whole board, and calibrates (``world.vision.calibration``).
The result file is what ``vision.stereo_calibration`` names for the stereo locator.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from kerberos.io import datasets as ds
from kerberos.world.robot import RobotConfig
from kerberos.world.vision.calibration import (
    StereoCalibration, board_points, board_pose, calibrate_stereo, find_corners, head_pose, outlier_views,
)

Progress = Callable[[int, int, str], None]


def parse_board(text: str) -> tuple[int, int]:
    """``"9x6"`` -> (9, 6) inner corners (columns, rows); DataError otherwise."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m or int(m.group(1)) < 2 or int(m.group(2)) < 2:
        raise ds.DataError(f"--board {text!r}: expected COLSxROWS inner corners, each at least 2, e.g. 9x6")
    return int(m.group(1)), int(m.group(2))


def calibrate(folder: Path, board: tuple[int, int], square: float,
              progress: Progress | None = None) -> tuple[StereoCalibration, dict]:
    """(calibration, summary) from the pairs in ``folder``; summary says which pairs were used.

    Error handling: a missing folder, no pairs, images of different sizes or no pair with
    the board in both images raise ``DataError`` naming the folder or file.
    """
    if not square > 0:
        raise ds.DataError(f"--square {square}: must be a positive length")
    pairs, unpaired = ds.stereo_pairs(folder)
    if not pairs:
        raise ds.DataError(f"{folder}: no leftNN/rightNN image pairs")
    obj, left, right, used, rejected = [], [], [], [], []
    size = None
    for i, (name, lp, rp) in enumerate(pairs):
        if progress:
            progress(i, len(pairs), name)
        corners = []
        for p in (lp, rp):
            gray = ds.read_image(p, gray=True)
            if size is None:
                size = gray.shape[::-1]
            elif gray.shape[::-1] != size:
                raise ds.DataError(f"{p}: {gray.shape[1]}x{gray.shape[0]} px, the first image is {size[0]}x{size[1]}")
            corners.append(find_corners(gray, board))
        if corners[0] is None or corners[1] is None:
            missing = [side for side, c in zip(("left", "right"), corners) if c is None]
            rejected.append({"pair": name, "reason": f"no {board[0]}x{board[1]} board in {' and '.join(missing)}"})
            continue
        obj.append(board_points(board, square))
        left.append(corners[0])
        right.append(corners[1])
        used.append(name)
    if progress:
        progress(len(pairs), len(pairs), "")
    rejected += [{"pair": n, "reason": "no partner image"} for n in unpaired]
    if not used:
        raise ds.DataError(f"{folder}: no pair shows a {board[0]}x{board[1]} chessboard in both images")
    if len(used) > 3:
        drop = outlier_views(obj, left, right, size)
        rejected += [{"pair": used[i], "reason": f"corners found wrong: reprojection {e:.2f} px, median of the "
                                                 f"pairs {m:.2f} px"} for i, e, m in drop]
        keep = [i for i in range(len(used)) if i not in {d[0] for d in drop}]
        obj, left, right, used = ([seq[i] for i in keep] for seq in (obj, left, right, used))
    cal = calibrate_stereo(obj, left, right, size, square)
    summary = {"rms_px": cal.rms_px, "baseline": cal.baseline, "square": square, "board": list(board),
               "image_size_px": list(size), "rms_left_px": cal.rms_left_px, "rms_right_px": cal.rms_right_px,
               "pairs_used": used, "pairs_rejected": rejected,
               "focal_px": [float(cal.K1[0, 0]), float(cal.K2[0, 0])]}
    return cal, summary


def calibrate_head(cal: StereoCalibration, folder: Path, poses: Path, board: tuple[int, int],
                   robot: RobotConfig, pairs_used: list[str] | None = None) -> tuple[StereoCalibration, dict]:
    """The left camera's pose on the head, from pairs whose board stood at a known place.

    ``poses`` (JSON): ``{"views": [{"pair": "01", "pan_rad": ..., "T_robot_board": 4x4}]}``,
    the board's place in the robot frame (metres, the board's corner frame of
    ``board_points``) and the angle the pan board reported. The board's square must be in
    metres. ``pairs_used``: the pairs the calibration kept (default: every pair). Error
    handling: a missing or malformed file, or no usable view, is a DataError.
    """
    try:
        views = json.loads(Path(poses).read_text())["views"]
        views = {v["pair"]: (float(v["pan_rad"]), np.array(v["T_robot_board"], float).reshape(4, 4)) for v in views}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ds.DataError(f"{poses}: not a poses file ({exc})") from None
    pairs, _ = ds.stereo_pairs(folder)
    robot_boards, left_boards, heads, used = [], [], [], []
    for name, lp, _ in pairs:
        if name not in views or (pairs_used is not None and name not in pairs_used):
            continue
        corners = find_corners(ds.read_image(lp, gray=True), board)
        if corners is None:
            continue
        pan, T_robot_board = views[name]
        robot_boards.append(T_robot_board)
        left_boards.append(board_pose(corners, board, cal.square, cal.K1, cal.D1))
        heads.append(robot.T_robot_head(pan))
        used.append(name)
    if not used:
        raise ds.DataError(f"{poses}: no view of a known board place shows the board")
    T, res = head_pose(robot_boards, left_boards, heads)
    nominal = robot.stereo_rig().T_head_left()
    d = np.linalg.inv(nominal) @ T
    summary = {"head_views": len(used), "head_residual_mm_p50": float(np.median(res[:, 0]) * 1e3),
               "head_residual_deg_p50": float(math.degrees(np.median(res[:, 1]))),
               "head_vs_drawing_deg": float(math.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))),
               "head_vs_drawing_mm": float(np.linalg.norm(d[:3, 3]) * 1e3)}
    return dataclasses.replace(cal, T_head_left=T), summary


def calibrate_sim(cfg, folder: Path, out: Path, pairs: int = 24, board: tuple[int, int] = (9, 6),
                  square_m: float = 0.06, progress: Progress | None = None,
                  corners_progress: Progress | None = None) -> dict:
    """``calibrate stereo --sim``: the hall's true head takes ``pairs`` chessboard pairs at known places
    into ``folder``; they are calibrated as a real robot's pairs are, the head's pose measured from the
    boards' places, and written to ``out`` (with ``made_from``: which simulated robot). The summary."""
    from kerberos.sim.calib_views import POSES_FILE, sim_source, stereo_views

    stereo_views(cfg, folder, pairs, progress, board, square_m)
    cal, summary = calibrate(folder, board, square_m, corners_progress)
    cal, head = calibrate_head(cal, folder, Path(folder) / POSES_FILE, board, cfg.robot, summary["pairs_used"])
    summary.update(head)
    ds.save_stereo_calibration(out, cal, {"pairs_used": summary["pairs_used"], "made_from": sim_source(cfg)})
    return summary


def format_summary(s: dict) -> str:
    head = ""
    if "head_views" in s:
        head = (f"\n  head pose from {s['head_views']} views of known board places: {s['head_vs_drawing_deg']:.2f} deg, "
                f"{s['head_vs_drawing_mm']:.1f} mm from the drawing; views agree within "
                f"{s['head_residual_deg_p50']:.3f} deg, {s['head_residual_mm_p50']:.1f} mm (p50)")
    return "\n".join([
        f"stereo calibration: {len(s['pairs_used'])} pairs used, {len(s['pairs_rejected'])} rejected"
        + "".join(f"\n  rejected {r['pair']}: {r['reason']}" for r in s["pairs_rejected"]),
        f"  rms {s['rms_px']:.3f} px (left alone {s['rms_left_px']:.3f}, right alone {s['rms_right_px']:.3f})",
        f"  baseline {s['baseline']:.4f} (unit of --square = {s['square']:g}); focal {s['focal_px'][0]:.1f} / "
        f"{s['focal_px'][1]:.1f} px; image {s['image_size_px'][0]}x{s['image_size_px'][1]}" + head,
    ])
