"""Blob extraction (seed 4.2.2) and the "best ball blob finder" (4.3.5).

A blob is an 8-connected set of pixels of one colour group. Its centre of mass is the
mean of its pixel centres (sub-pixel, seed 4.3.3 "correlating a whole object"); pixel
coordinates have (0, 0) at the centre of the top-left pixel.

Roundness (0 = a line, 100 = a circle) is the isoperimetric ratio 4 pi A / P^2 where A
is the pixel count and P = arcLength(convex hull of the outer contour) + pi. The hull
is used because a noisy, ragged ball edge makes the contour itself much longer (and its
diagonal steps overestimate a digital circle by ~8 %) while the hull stays the ball's
outline; a concave shape still scores low through its small area. The + pi: the contour
runs through the centres of the boundary pixels, half a pixel inside the outline, and
growing a convex curve outwards by half a pixel lengthens it by pi; without it small
blobs come out far too round or too flat. Digital discs of radius 3 / 10 / 30 score
~82 / 93 / 97, a square ~80, a half disc ~72, a 3x30 bar ~27, a thin ring ~37.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

_KERNELS = {k: cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)) for k in (3, 5)}


@dataclass(frozen=True, slots=True)
class Blob:
    """One connected blob. Bounding box corners are inclusive pixel indices."""

    area_px: int
    cx_px: float
    cy_px: float
    x0: int
    y0: int
    x1: int
    y1: int
    roundness: float

    @property
    def width_px(self) -> int:
        return self.x1 - self.x0 + 1

    @property
    def height_px(self) -> int:
        return self.y1 - self.y0 + 1


def red_improvement(mask: np.ndarray, kernel_px: int = 3, grow: bool = False) -> np.ndarray:
    """The seed's noise filter on the ball mask (4.3.5), (H, W) uint8 -> (H, W) uint8.

    The seed made every neighbour of a red pixel red (a dilation): it fills the small
    black holes image noise punches into the ball but also grows the ball and the red
    noise. By default this does a closing instead (dilate, then erode): the holes are
    filled the same way but blobs keep their size, which the size tests rely on.
    ``grow=True`` gives the seed's dilation.
    """
    kernel = _KERNELS.get(kernel_px)
    if kernel is None:
        kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (kernel_px, kernel_px))
    op = cv2.MORPH_DILATE if grow else cv2.MORPH_CLOSE
    return cv2.morphologyEx(mask, op, kernel)


def label_components(mask: np.ndarray) -> tuple[int, int, np.ndarray, np.ndarray, np.ndarray] | None:
    """8-connected labelling of the box around a mask's set pixels: (x0, y0, labels, stats, centroids).

    ``labels``, ``stats`` and ``centroids`` are OpenCV's for the box, whose top-left corner is
    (x0, y0) in the mask; None when no pixel is set. A colour is sparse in a frame, and
    labelling is most of a frame's cost (a 640x480 frame 0.7-1.0 ms, a ball's box 0.1 ms). The
    box starts at even corners: BBDT labels 2x2 blocks, so the labels come in the order that
    labelling the whole mask gives (ties among equal areas stay as they were).
    """
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    x0, y0, w0, h0 = cv2.boundingRect(m)
    if w0 == 0:
        return None
    w0, h0, x0, y0 = w0 + (x0 & 1), h0 + (y0 & 1), x0 & ~1, y0 & ~1
    # BBDT (Grana et al.): the same labelling, 2-3x faster here than OpenCV's default (Spaghetti)
    _, labels, stats, centroids = cv2.connectedComponentsWithStatsWithAlgorithm(
        m[y0:y0 + h0, x0:x0 + w0], 8, cv2.CV_32S, cv2.CCL_BBDT)
    return x0, y0, labels, stats, centroids


def find_blobs(mask: np.ndarray, min_area_px: int = 1, max_blobs: int | None = None) -> list[Blob]:
    """The 8-connected blobs of a mask with at least ``min_area_px`` pixels, largest first.

    ``mask``: (H, W) uint8, nonzero = colour present. ``max_blobs``: only that many of the
    largest (None: all). Labelling and centres of mass are one OpenCV pass over the set
    pixels' box (``label_components``); only blobs that pass the size test get a contour.
    """
    labelled = label_components(mask)
    if labelled is None:
        return []
    x0, y0, labels, stats, centroids = labelled
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.flatnonzero(areas >= max(1, min_area_px))
    keep = keep[np.argsort(-areas[keep], kind="stable")][:max_blobs] + 1
    blobs = []
    for i in keep:
        x, y, w, h, area = (int(s) for s in stats[i])
        p = _hull_perimeter(labels[y:y + h, x:x + w] == i) + math.pi
        roundness = min(100.0, 100.0 * 4.0 * math.pi * area / (p * p))
        blobs.append(Blob(area, float(centroids[i, 0]) + x0, float(centroids[i, 1]) + y0,
                          x + x0, y + y0, x + x0 + w - 1, y + y0 + h - 1, roundness))
    blobs.sort(key=lambda b: b.area_px, reverse=True)
    return blobs


def _hull_perimeter(component: np.ndarray) -> float:
    """Perimeter (px) of the convex hull of one component, given as a bool crop (h, w)."""
    contours, _ = cv2.findContours(component.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    points = np.concatenate(contours) if len(contours) > 1 else contours[0]
    return cv2.arcLength(cv2.convexHull(points), closed=True)


def best_ball_blob(blobs: list[Blob], min_area_px: int, min_roundness: float) -> Blob | None:
    """The seed's best ball blob finder: the largest blob, if it is big and round enough.

    The ball is the largest red object on the field; when it is hidden or far away noise
    may be the largest, hence the minimum size; a partly covered ball is still fairly
    round, a line or a strip of noise is not. Only the largest blob is tested, as in the
    seed: a smaller round blob is more likely noise than the ball.
    """
    if not blobs:
        return None
    best = max(blobs, key=lambda b: b.area_px)
    if best.area_px < min_area_px or best.roundness < min_roundness:
        return None
    return best
