"""The prediction benchmark's figure: error against time left, one panel per question (cv2).

Log error axis (0.5 cm to 1 m), time to the event running out towards the right; p50 thick,
p95 thin, the target as a grey line.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

_W, _H = 560, 360
_LEFT, _RIGHT, _TOP, _BOTTOM = 60, 20, 40, 50
_E_MIN, _E_MAX = 0.005, 1.0
_T_MAX = 1.5
_COLOURS = [(0, 110, 250), (60, 180, 60), (200, 80, 30), (180, 40, 160), (30, 160, 200), (90, 90, 90)]

# (curve table, series shown, title, x axis label, target m)
PANELS = (
    ("ground_crossing_y", ("linear/5", "linear/10", "linear/20", "parabolic3d/10", "kalman"),
     "ground shots: crossing y at the base line", "time to impact s", 0.10),
    ("lob_crossing_z", ("parabolic/10", "parabolic3d/10", "parabolic3d/20", "kalman"),
     "lobs: crossing height at the base line", "time to impact s", None),
    ("lob_crossing_y", ("parabolic/10", "parabolic3d/10", "parabolic3d/20", "kalman"),
     "lobs: crossing y at the base line", "time to impact s", 0.10),
    ("lob_landing", ("parabolic/10", "parabolic3d/10", "parabolic3d/20", "kalman", "parabolic3d_mismatched/10"),
     "lobs: next landing point", "time to landing s", 0.20),
)


def _px(t: float, e: float) -> tuple[int, int]:
    x = _LEFT + (_W - _LEFT - _RIGHT) * (1.0 - min(t, _T_MAX) / _T_MAX)
    frac = (math.log10(min(max(e, _E_MIN), _E_MAX)) - math.log10(_E_MIN)) / (math.log10(_E_MAX) - math.log10(_E_MIN))
    return int(x), int(_H - _BOTTOM - (_H - _TOP - _BOTTOM) * frac)


def _axes(img: np.ndarray, title: str, xlabel: str, target: float | None) -> None:
    black, grey = (40, 40, 40), (215, 215, 215)
    for e, label in ((0.01, "1 cm"), (0.03, "3 cm"), (0.1, "10 cm"), (0.3, "30 cm"), (1.0, "1 m")):
        y = _px(0.0, e)[1]
        cv2.line(img, (_LEFT, y), (_W - _RIGHT, y), grey, 1)
        cv2.putText(img, label, (4, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.38, black, 1, cv2.LINE_AA)
    for t in np.arange(0.0, _T_MAX + 1e-9, 0.25):
        x = _px(float(t), _E_MIN)[0]
        cv2.line(img, (x, _H - _BOTTOM), (x, _H - _BOTTOM + 4), black, 1)
        cv2.putText(img, f"{t:.2f}", (x - 14, _H - _BOTTOM + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.38, black, 1)
    if target is not None:
        y = _px(0.0, target)[1]
        cv2.line(img, (_LEFT, y), (_W - _RIGHT, y), (150, 150, 150), 2)
        cv2.putText(img, "target", (_W - _RIGHT - 52, y - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (120, 120, 120), 1)
    cv2.rectangle(img, (_LEFT, _TOP), (_W - _RIGHT, _H - _BOTTOM), black, 1)
    cv2.putText(img, title, (_LEFT, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.5, black, 1, cv2.LINE_AA)
    cv2.putText(img, xlabel + "   (thick p50, thin p95)", (_LEFT + 120, _H - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.42,
                black, 1, cv2.LINE_AA)


def _series(img: np.ndarray, curve: dict, colour: tuple[int, int, int]) -> None:
    for key, width in (("p95", 1), ("p50", 2)):
        pts = [_px(t, e) for t, e in zip(curve["t_s"], curve[key]) if e is not None]
        if len(pts) > 1:
            cv2.polylines(img, [np.array(pts, np.int32)], False, colour, width, cv2.LINE_AA)


def _panel(curves: dict, names: tuple[str, ...], title: str, xlabel: str, target: float | None) -> np.ndarray:
    img = np.full((_H, _W, 3), 252, np.uint8)
    _axes(img, title, xlabel, target)
    shown = [n for n in names if n in curves]
    for i, name in enumerate(shown):
        colour = _COLOURS[i % len(_COLOURS)]
        _series(img, curves[name], colour)
        y = _H - _BOTTOM - 10 - 16 * (len(shown) - 1 - i)  # bottom left: errors are never that small early
        cv2.line(img, (_LEFT + 8, y - 4), (_LEFT + 28, y - 4), colour, 2)
        cv2.putText(img, name, (_LEFT + 34, y), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (40, 40, 40), 1, cv2.LINE_AA)
    return img


def draw(result: dict, path: Path) -> None:
    """Write the four panels (2 x 2) of ``result['curves']`` to ``path`` (PNG)."""
    panels = [_panel(result["curves"][key], names, title, xlabel, target)
              for key, names, title, xlabel, target in PANELS]
    grid = np.vstack([np.hstack(panels[:2]), np.hstack(panels[2:])])
    if not cv2.imwrite(str(path), grid):
        raise OSError(f"could not write {path}")
