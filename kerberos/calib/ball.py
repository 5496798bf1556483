"""``kerberos calibrate ball``: the classifier that picks the ball among the colour candidates.

From YOLO-labelled images and a colour table: the candidates of every image (and of its
mirror image, which doubles the few labelled balls) are described by
``candidate_features``; a candidate whose centre lies in a ball box is a ball. A random
forest learns ball / not ball. The score a candidate needs to be reported is chosen by
cross-validation on the same images only (folds of whole images: image i is in fold
i mod 4): of the scores on a grid whose held-out false detections stay at or below
``FALSE_BUDGET`` per image, the one with the highest held-out detection rate, then the
fewest false detections, then the lowest score. The images used to measure the result
must not be among these.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kerberos.calib import samples as sm
from kerberos.io import datasets as ds
from kerberos.world.vision.candidates import BallClassifier, BallFinder, SizeModel, candidate_features, fit_size_model
from kerberos.world.vision.colors import ColorTable
from kerberos.world.vision.forest import fit_forest

FOLDS = 4
FALSE_BUDGET = 0.05  # held-out false balls per image the threshold may cost (half the 0.1)
THRESHOLDS = tuple(np.round(np.arange(0.1, 0.91, 0.05), 2))
N_TREES, MAX_DEPTH, MIN_LEAF = 100, 12, 1
BORDER_PX = 2  # balls cut by the image border do not show their size
LIGHT_JITTER: tuple[float, ...] = ()  # light scales of augmented images; (0.85, 1.15) gained nothing in r2 cross-validation


def mirrored(img: np.ndarray, boxes: Sequence[ds.LabelBox]) -> tuple[np.ndarray, tuple[ds.LabelBox, ...]]:
    """The image mirrored left-right, with its boxes."""
    w = img.shape[1]
    return np.ascontiguousarray(img[:, ::-1]), tuple(ds.LabelBox(b.label, w - b.x1, b.y0, w - b.x0, b.y1) for b in boxes)


def size_model(images: Sequence[tuple[np.ndarray, Sequence[ds.LabelBox]]]) -> SizeModel:
    """Ball diameter against image row, fitted to the ball boxes that the border does not cut."""
    rows, diameters = [], []
    for img, boxes in images:
        h, w = img.shape[:2]
        for b in boxes:
            if b.label == sm.BALL_CLASS and b.x0 > BORDER_PX and b.y0 > BORDER_PX and b.x1 < w - BORDER_PX \
                    and b.y1 < h - BORDER_PX:
                rows.append((b.y0 + b.y1) / 2.0 - 0.5)
                diameters.append(max(b.x1 - b.x0, b.y1 - b.y0))
    return fit_size_model(np.array(rows), np.array(diameters))


def image_rows(finder: BallFinder, img: np.ndarray, boxes, size: SizeModel) -> tuple[np.ndarray, np.ndarray]:
    """(features (n, F), labels (n,)) of one image's candidates."""
    mask, blobs = finder.candidates(img)
    X = candidate_features(img, mask, blobs, size)
    y = np.array([sm.hits_ball(b.cx_px, b.cy_px, boxes) for b in blobs], dtype=np.int8)
    return X, y


def augmented(img: np.ndarray, boxes: Sequence[ds.LabelBox]):
    """The variants a calibration image is also learnt from: mirrored, and (mirrored or not)
    under light scaled by each of ``LIGHT_JITTER``, so the classifier meets the few labelled
    balls in more positions and lights than the images show."""
    for im, bx in ((img, tuple(boxes)), mirrored(img, boxes)):
        if im is not img:
            yield im, bx
        for s in LIGHT_JITTER:
            yield np.clip(im.astype(np.float32) * s, 0, 255).astype(np.uint8), bx


@dataclass(frozen=True, slots=True)
class ImageRows:
    """Candidates of one calibration image, with labels, and of its augmented variants."""

    X: np.ndarray  # (n, F)
    y: np.ndarray  # (n,) 1 = the candidate lies in a ball box
    extra: tuple[tuple[np.ndarray, np.ndarray], ...]  # (X, y) of each variant
    has_ball: bool


def _fit(data: Sequence[ImageRows], idx, size: SizeModel, threshold: float = 0.5, seed: int = 0) -> BallClassifier:
    X = np.concatenate([a for i in idx for a in (data[i].X, *(x for x, _ in data[i].extra))])
    y = np.concatenate([a for i in idx for a in (data[i].y, *(y for _, y in data[i].extra))])
    if not y.any():
        raise ds.DataError("no candidate of the calibration images lies in a ball box: the colour table "
                           "does not find the ball; calibrate it more generously (lower --background-weight)")
    return BallClassifier(fit_forest(X, y, N_TREES, MAX_DEPTH, MIN_LEAF, seed=seed), size, threshold)


def _choose_threshold(data: Sequence[ImageRows], size: SizeModel) -> tuple[float, dict]:
    """The cross-validated threshold, and the held-out figures at every threshold of the grid."""
    best_p, hit, with_ball = [], [], []
    for k in range(FOLDS):
        clf = _fit(data, [i for i in range(len(data)) if i % FOLDS != k], size, seed=k + 1)
        for d in data[k::FOLDS]:
            p = clf.forest.predict_proba(d.X) if len(d.X) else np.zeros(1)
            j = int(np.argmax(p))
            best_p.append(float(p[j])), hit.append(bool(len(d.y) and d.y[j])), with_ball.append(d.has_ball)
    best_p, hit, with_ball = np.array(best_p), np.array(hit), np.array(with_ball)
    table = {}
    for t in THRESHOLDS:
        rep = best_p >= t
        table[float(t)] = {"detection_rate": float((rep & hit).sum() / max(1, with_ball.sum())),
                           "false_per_image": float((rep & ~hit).sum() / len(rep))}
    ok = [t for t, r in table.items() if r["false_per_image"] <= FALSE_BUDGET] or [max(table)]
    return min(ok, key=lambda t: (-table[t]["detection_rate"], table[t]["false_per_image"], t)), table


def train(paths: Sequence[Path], table: ColorTable, progress=None,
          finder: BallFinder | None = None) -> tuple[BallClassifier, dict]:
    """Train on the YOLO-labelled images ``paths`` with colour table ``table``: (classifier, figures)."""
    if len(paths) < FOLDS:
        raise ds.DataError(f"{len(paths)} labelled image(s): the classifier needs at least {FOLDS}")
    images = []
    for i, p in enumerate(paths):
        if progress:
            progress(i, len(paths), p.name)
        img, li = ds.read_labelled(p)
        images.append((img, li.boxes))
    if progress:
        progress(len(paths), len(paths), "")
    size = size_model(images)
    finder = finder or BallFinder(table)
    data = []
    for img, boxes in images:
        X, y = image_rows(finder, img, boxes, size)
        extra = tuple(image_rows(finder, im, bx, size) for im, bx in augmented(img, boxes))
        data.append(ImageRows(X, y, extra, sm.has_ball(boxes)))
    threshold, cv = _choose_threshold(data, size)
    clf = _fit(data, range(len(data)), size, threshold)
    n_ball = sum(d.has_ball for d in data)
    found = sum(bool(d.y.any()) for d in data if d.has_ball)
    figures = {"images": len(data), "images_with_ball": n_ball, "candidates": int(sum(len(d.y) for d in data)),
               "ball_among_candidates": found / max(1, n_ball), "size_model": {"a": size.a, "b": size.b},
               "threshold": threshold,
               "cross_validation": {"folds": FOLDS, "at_threshold": cv[threshold],
                                    "by_threshold": {f"{t:.2f}": r for t, r in cv.items()}}}
    return clf, figures


def run_ball(args, progress, write_json) -> int:
    paths = ds.yolo_images(args.yolo)
    table = ds.load_color_table(args.table)
    clf, figures = train(paths, table, progress)
    ds.save_ball_classifier(args.out, clf)
    cv = figures["cross_validation"]["at_threshold"]
    print(f"ball classifier: {figures['images']} images ({figures['images_with_ball']} with a ball), "
          f"{figures['candidates']} candidates, ball among them in {figures['ball_among_candidates']:.1%}\n"
          f"  threshold {figures['threshold']:.2f} (cross-validated, {FOLDS} folds): detection "
          f"{cv['detection_rate']:.1%}, false per image {cv['false_per_image']:.3f}")
    write_json(args.json, figures)
    return 0
