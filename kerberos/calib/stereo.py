"""``kerberos calibrate stereo``: a stereo rig from chessboard pairs (seed 4.3.2, 4.3.4).

Finds the chessboard's inner corners in every ``leftNN``/``rightNN`` pair, keeps the pairs
where both images show the whole board, and calibrates (``world.vision.calibration``).
The result file is what ``vision.stereo_calibration`` names for the stereo locator.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

from kerberos.io import datasets as ds
from kerberos.world.vision.calibration import StereoCalibration, board_points, calibrate_stereo, find_corners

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
    cal = calibrate_stereo(obj, left, right, size, square)
    summary = {"rms_px": cal.rms_px, "baseline": cal.baseline, "square": square, "board": list(board),
               "image_size_px": list(size), "rms_left_px": cal.rms_left_px, "rms_right_px": cal.rms_right_px,
               "pairs_used": used, "pairs_rejected": rejected,
               "focal_px": [float(cal.K1[0, 0]), float(cal.K2[0, 0])]}
    return cal, summary


def format_summary(s: dict) -> str:
    return "\n".join([
        f"stereo calibration: {len(s['pairs_used'])} pairs used, {len(s['pairs_rejected'])} rejected"
        + "".join(f"\n  rejected {r['pair']}: {r['reason']}" for r in s["pairs_rejected"]),
        f"  rms {s['rms_px']:.3f} px (left alone {s['rms_left_px']:.3f}, right alone {s['rms_right_px']:.3f})",
        f"  baseline {s['baseline']:.4f} (unit of --square = {s['square']:g}); focal {s['focal_px'][0]:.1f} / "
        f"{s['focal_px'][1]:.1f} px; image {s['image_size_px'][0]}x{s['image_size_px'][1]}",
    ])
