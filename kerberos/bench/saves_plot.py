"""The saves bench's pictures (cv2): one PNG per class, and the save rates of all classes.

Per class, three top views of our half (seed | project | oracle): every shot's ball path
coloured by its outcome (green saved, red goal, grey off target), the keeper's path in blue.
``saves.png``: save rate per class, one bar per keeper, the oracle's being the bound.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from kerberos.world.field import FieldConfig

_PX = 55  # pixels per metre
_X = (-5.0, 1.8)
_Y = (-2.6, 2.6)
_OUTCOME = {"goal": (40, 40, 220), "saved": (60, 190, 60), "off_target": (150, 150, 150)}
_KEEPER = (230, 120, 20)
_KEEPER_BAR = {"seed": (40, 140, 240), "project": (200, 110, 30), "oracle": (70, 170, 70)}
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _panel(rows: list[dict], title: str, field: FieldConfig) -> np.ndarray:
    w, h = int((_X[1] - _X[0]) * _PX), int((_Y[1] - _Y[0]) * _PX)
    img = np.full((h + 30, w, 3), (60, 110, 50), np.uint8)

    def px(x, y):
        return int((x - _X[0]) * _PX), int((_Y[1] - y) * _PX) + 30

    white = (235, 235, 235)
    L, W = field.half_length_m, field.half_width_m
    cv2.rectangle(img, px(-L, W), px(min(_X[1], L), -W), white, 1)
    cv2.rectangle(img, px(-L, field.half_goal_width_m), px(-L - field.goal_depth_m, -field.half_goal_width_m),
                  (200, 90, 30), -1)
    for r in rows:
        pts = np.array([px(p[0], p[1]) for p in r["ball_path"]], np.int32)
        if len(pts) > 1:
            cv2.polylines(img, [pts], False, _OUTCOME.get(r["outcome"], white), 1, cv2.LINE_AA)
        kp = np.array([px(p[0], p[1]) for p in r["keeper_path"]], np.int32)
        if len(kp) > 1:
            cv2.polylines(img, [kp], False, _KEEPER, 2, cv2.LINE_AA)
    img[:30] = (250, 250, 250)
    cv2.putText(img, title, (6, 20), _FONT, 0.45, (30, 30, 30), 1, cv2.LINE_AA)
    return img


def draw_class(result: dict, summary: dict, cls: str, path: Path, field: FieldConfig = FieldConfig()) -> None:
    panels = []
    for name in ("seed", "project", "oracle"):
        if name not in result["keepers"]:
            continue
        rows = [r for r in result["keepers"][name]["shots"] if r["cls"] == cls]
        b = summary["keepers"][name]["classes"][cls]
        rate = "-" if b["save_rate"] is None else f"{b['save_rate']:.2f}"
        panels.append(_panel(rows, f"{cls} - {name}: {b['saves']}/{b['on_target']} saved ({rate})", field))
    gap = np.full((panels[0].shape[0], 6, 3), 255, np.uint8)
    row = np.hstack([x for p in panels for x in (p, gap)][:-1])
    legend = np.full((22, row.shape[1], 3), 250, np.uint8)
    cv2.putText(legend, "ball paths: green saved, red goal, grey off target; keeper path blue", (6, 16), _FONT,
                0.42, (30, 30, 30), 1, cv2.LINE_AA)
    cv2.imwrite(str(path), np.vstack([row, legend]))


def draw_rates(summary: dict, path: Path) -> None:
    """Save rate per class, a bar per keeper."""
    names = [n for n in ("seed", "project", "oracle") if n in summary["keepers"]]
    classes = list(summary["keepers"][names[0]]["classes"]) + ["overall"]
    bar, group = 14, 14 * len(names) + 16
    w, h, top, bottom, left = 60 + group * len(classes), 320, 30, 70, 46
    img = np.full((h, w, 3), 255, np.uint8)
    y0, y1 = top, h - bottom
    for v in (0.0, 0.25, 0.5, 0.75, 1.0):
        y = int(y1 - (y1 - y0) * v)
        cv2.line(img, (left, y), (w - 6, y), (220, 220, 220), 1)
        cv2.putText(img, f"{v:.2f}", (4, y + 4), _FONT, 0.38, (60, 60, 60), 1, cv2.LINE_AA)
    for i, c in enumerate(classes):
        x = left + 8 + i * group
        for j, n in enumerate(names):
            k = summary["keepers"][n]
            rate = (k if c == "overall" else k["classes"][c])["save_rate"] or 0.0
            cv2.rectangle(img, (x + j * bar, int(y1 - (y1 - y0) * rate)), (x + (j + 1) * bar - 2, y1),
                          _KEEPER_BAR[n], -1)
        label = c.replace("_", " ")
        cv2.putText(img, label, (x - 2, y1 + 16 + 14 * (i % 2)), _FONT, 0.36, (30, 30, 30), 1, cv2.LINE_AA)
    for j, n in enumerate(names):
        cv2.rectangle(img, (left + 10 + 110 * j, 8), (left + 22 + 110 * j, 20), _KEEPER_BAR[n], -1)
        cv2.putText(img, n, (left + 26 + 110 * j, 19), _FONT, 0.42, (30, 30, 30), 1, cv2.LINE_AA)
    cv2.putText(img, f"save rate per class (on-target shots), suite seed {summary['seed']}, {summary['shots']} shots",
                (left, h - 12), _FONT, 0.42, (30, 30, 30), 1, cv2.LINE_AA)
    cv2.imwrite(str(path), img)


def draw_all(result: dict, summary: dict, out_dir: Path) -> list[Path]:
    """``saves.png`` and ``saves-<class>.png`` in ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "saves.png"]
    draw_rates(summary, paths[0])
    for cls in summary["keepers"][next(iter(summary["keepers"]))]["classes"]:
        paths.append(out_dir / f"saves-{cls}.png")
        draw_class(result, summary, cls, paths[-1])
    return paths
