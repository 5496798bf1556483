"""``kerberos bench vision --real DIR``: the ball finder on real labelled images.

Every ``NAME.jpg`` with a ``NAME.txt`` (YOLO boxes, class 0 = ball) under DIR is searched
for the ball by two methods with the same colour table:

- ``seed``: colour table -> red improvement -> blobs -> best ball blob (seed 4.3.5);
- ``classifier``: the same candidates, the ball picked by a trained ``BallClassifier``.

``detection_rate``: images with a ball where the reported ball's centre lies in a ball box,
over the images with a ball; ``false_per_image``: reported balls in no ball box, over all
images. Times per frame are ratios to a floor measured in the same run over the same
frame: one ``cv2.inRange`` plus one ``cv2.connectedComponentsWithStats``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from kerberos.calib import samples as sm
from kerberos.io import datasets as ds
from kerberos.world.vision.candidates import BallClassifier, BallFinder
from kerberos.world.vision.colors import ColorTable

TARGET_DETECTION, TARGET_FALSE = 0.90, 0.10  # the issue's
SEED_REPORTED = {"detection_rate": 0.05, "false_per_image": 0.38}  # the seed's method, as the issue reports it


def floor_us(img: np.ndarray) -> float:
    """One inRange + one connectedComponentsWithStats over ``img``, microseconds."""
    t0 = time.perf_counter_ns()
    m = cv2.inRange(img, (0, 100, 100), (80, 255, 255))
    cv2.connectedComponentsWithStats(m, connectivity=8, ltype=cv2.CV_32S)
    return (time.perf_counter_ns() - t0) / 1e3


def _timed(fn: Callable, *a):
    t0 = time.perf_counter_ns()
    out = fn(*a)
    return out, (time.perf_counter_ns() - t0) / 1e3


def _score(found, boxes) -> str:
    """'hit', 'false' or 'none' for one reported ball (or None)."""
    if found is None:
        return "none"
    return "hit" if sm.hits_ball(found.cx_px, found.cy_px, boxes) else "false"


def _figures(outcomes: list[str], with_ball: list[bool], us: list[float], floors: list[float]) -> dict:
    o, wb = np.array(outcomes), np.array(with_ball)
    ratio = np.array(us) / np.array(floors)
    return {"detection_rate": float(((o == "hit") & wb).sum() / max(1, wb.sum())),
            "false_per_image": float((o == "false").sum() / max(1, len(o))),
            "p50_us": float(np.median(us)), "p50_over_floor": float(np.median(ratio))}


def run(folder: Path, table: ColorTable, classifier: BallClassifier | None = None,
        progress: Callable[[int, int, str], None] | None = None, keep: int = 6) -> dict:
    """Figures of both methods over the labelled images under ``folder``; ``keep`` drawn results."""
    paths = ds.yolo_images(folder)
    if not paths:
        raise ds.DataError(f"{folder}: no NAME.jpg with a NAME.txt of YOLO boxes")
    finder = BallFinder(table, classifier=classifier)
    out: dict[str, list] = {"seed": [], "classifier": [], "with_ball": [], "among": [], "floor": [],
                            "seed_us": [], "classifier_us": []}
    drawn = []
    for i, p in enumerate(paths):
        if progress:
            progress(i, len(paths), p.name)
        img, li = ds.read_labelled(p)
        out["floor"].append(min(floor_us(img) for _ in range(3)))
        seed, t = _timed(finder.seed_ball, img)
        out["seed"].append(_score(seed, li.boxes)), out["seed_us"].append(t)
        out["with_ball"].append(sm.has_ball(li.boxes))
        _, blobs = finder.candidates(img)
        out["among"].append(any(sm.hits_ball(b.cx_px, b.cy_px, li.boxes) for b in blobs))
        picked = None
        if classifier is not None:
            (picked, _), t = _timed(finder.classified_ball, img)
            out["classifier"].append(_score(picked, li.boxes)), out["classifier_us"].append(t)
        if len(drawn) < keep and i % max(1, len(paths) // keep) == 0:
            drawn.append(draw(img, li.boxes, seed, picked, p.name))
    if progress:
        progress(len(paths), len(paths), "")
    wb = out["with_ball"]
    result = {"images": len(paths), "images_with_ball": int(sum(wb)),
              "ball_among_candidates": float(np.sum(np.array(out["among"]) & np.array(wb)) / max(1, sum(wb))),
              "floor_p50_us": float(np.median(out["floor"])),
              "seed": _figures(out["seed"], wb, out["seed_us"], out["floor"]),
              "seed_reported": SEED_REPORTED,
              "target": {"detection_rate": TARGET_DETECTION, "false_per_image": TARGET_FALSE}}
    methods = ["seed"]
    if classifier is not None:
        result["classifier"] = _figures(out["classifier"], wb, out["classifier_us"], out["floor"])
        methods.append("classifier")
    best = max(methods, key=lambda m: result[m]["detection_rate"] - result[m]["false_per_image"])
    result.update(method=best, detection_rate=result[best]["detection_rate"],
                  false_per_image=result[best]["false_per_image"])
    result["target_met"] = bool(result["detection_rate"] >= TARGET_DETECTION
                                and result["false_per_image"] <= TARGET_FALSE)
    return {"result": result, "drawn": drawn}


def draw(img: np.ndarray, boxes, seed, picked, name: str, scale: float = 0.3) -> np.ndarray:
    """One image at ``scale``: ball boxes green, the seed's ball blue, the classifier's red."""
    out = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    for b in boxes:
        if b.label == sm.BALL_CLASS:
            cv2.rectangle(out, (int(b.x0 * scale) - 2, int(b.y0 * scale) - 2),
                          (int(b.x1 * scale) + 2, int(b.y1 * scale) + 2), (0, 255, 0), 1)
    for blob, color, r in ((seed, (255, 80, 0), 9), (picked, (0, 0, 255), 6)):
        if blob is not None:
            cv2.circle(out, (int(blob.cx_px * scale), int(blob.cy_px * scale)), r, color, 2)
    cv2.putText(out, name[5:24], (4, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def mosaic(tiles: list[np.ndarray], cols: int = 3) -> np.ndarray:
    h, w = tiles[0].shape[:2]
    tiles = [cv2.resize(t, (w, h)) for t in tiles] + [np.zeros((h, w, 3), np.uint8)] * (-len(tiles) % cols)
    return np.vstack([np.hstack(tiles[i:i + cols]) for i in range(0, len(tiles), cols)])


def format_result(r: dict) -> str:
    lines = [f"real images: {r['images']} ({r['images_with_ball']} with a ball); ball among the candidates in "
             f"{r['ball_among_candidates']:.1%}; floor (inRange + connectedComponents) {r['floor_p50_us']:.0f} us",
             f"{'method':<22}{'detection':>10}{'false/img':>11}{'p50 us':>9}{'p50 / floor':>13}"]
    for m in ("seed", "classifier"):
        if m in r:
            f = r[m]
            lines.append(f"{m:<22}{f['detection_rate']:>10.1%}{f['false_per_image']:>11.3f}{f['p50_us']:>9.0f}"
                         f"{f['p50_over_floor']:>13.1f}")
    s = r["seed_reported"]
    lines.append(f"{'seed, as reported':<22}{s['detection_rate']:>10.1%}{s['false_per_image']:>11.3f}")
    lines.append(f"target >= {TARGET_DETECTION:.0%} and <= {TARGET_FALSE} false/img: "
                 f"{'met' if r['target_met'] else 'NOT met'} (best: {r['method']})")
    return "\n".join(lines)
