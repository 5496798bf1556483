"""Ball candidates and a learned choice among them, on top of the seed's colour blobs.

The seed took the largest ball-coloured blob if it was big and round enough (4.3.5). On
real footage with another ball, carpet and hall (a yellow ball on green carpet, yellow
walls and lamps) the largest blob is rarely the ball. What teams do today: keep the
colour step generous so that the ball is among the candidates, then let a small learned
classifier pick it. ``BallFinder`` does both:

- ``candidates``: colour table -> red improvement -> blobs, the ``max_candidates`` largest;
- ``seed_ball``: the seed's best ball blob of those (largest, minimum size and roundness);
- ``classified_ball``: each candidate described by ``candidate_features`` (colour inside and
  around it, size for its image row, shape), scored by a ``BallClassifier`` (a random
  forest, ``forest.py``), the best one if its score reaches the classifier's threshold.

Features are computed on small crops around each candidate, never over the whole image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from kerberos.world.field import Color
from kerberos.world.vision.blobs import Blob, best_ball_blob, find_blobs, red_improvement
from kerberos.world.vision.colors import ColorTable, mask_from_lut
from kerberos.world.vision.forest import Forest

FEATURE_NAMES = (
    "row", "log_diameter", "log_size_ratio", "aspect", "fill", "roundness", "log_area", "area_rank",
    "cos_hue", "sin_hue", "sat", "val", "sat_std", "val_std", "lab_l", "lab_a", "lab_b",
    "ring_cos_hue", "ring_sin_hue", "ring_sat", "ring_val", "ring_lab_a", "ring_lab_b",
    "val_contrast", "ring_density", "hue_hist_0", "hue_hist_1", "hue_hist_2", "hue_hist_3",
)
_HUE_BINS = 4  # over 0-360 degrees, of the candidate's own pixels


@dataclass(frozen=True, slots=True)
class SizeModel:
    """Expected ball diameter (px) at an image row: ``max(min_px, a * row_px + b)``.

    A camera looking at the floor sees a ball further away (higher in the image) smaller;
    the straight line is fitted to the labelled balls of the calibration images.
    """

    a: float = 0.0
    b: float = 10.0
    min_px: float = 2.0

    def expected_px(self, row_px: np.ndarray) -> np.ndarray:
        return np.maximum(self.min_px, self.a * np.asarray(row_px, dtype=np.float64) + self.b)


def fit_size_model(row_px: np.ndarray, diameter_px: np.ndarray, min_px: float = 2.0) -> SizeModel:
    """Least-squares line through labelled balls (row of the centre, diameter), both (N,) px."""
    r, d = np.asarray(row_px, dtype=np.float64), np.asarray(diameter_px, dtype=np.float64)
    if len(r) < 2 or np.ptp(r) == 0:
        return SizeModel(0.0, float(np.median(d)) if len(d) else 10.0, min_px)
    a, b = np.polyfit(r, d, 1)
    return SizeModel(float(a), float(b), min_px)


def _hue_stats(hsv: np.ndarray) -> tuple[float, float]:
    """Mean direction of OpenCV full-range hues (0-255 = 0-360 degrees) as (cos, sin)."""
    if len(hsv) == 0:
        return 0.0, 0.0
    ang = hsv[:, 0].astype(np.float64) * (2.0 * math.pi / 256.0)
    return float(np.cos(ang).mean()), float(np.sin(ang).mean())


def _region_stats(hsv: np.ndarray, lab: np.ndarray) -> list[float]:
    c, s = _hue_stats(hsv)
    if len(hsv) == 0:
        return [c, s, 0.0, 0.0, 0.0, 0.0]
    return [c, s, float(hsv[:, 1].mean()) / 255.0, float(hsv[:, 2].mean()) / 255.0,
            float(lab[:, 1].mean()) / 255.0, float(lab[:, 2].mean()) / 255.0]


def candidate_features(bgr: np.ndarray, mask: np.ndarray, blobs: list[Blob], size: SizeModel) -> np.ndarray:
    """Features (len(blobs), len(FEATURE_NAMES)) float32 of candidate blobs of one image.

    ``bgr``: (H, W, 3) uint8; ``mask``: (H, W) uint8, the candidates' colour mask; ``blobs``
    largest first. A candidate's own pixels are the mask pixels in its bounding box; its
    ring is the other pixels of the box grown by half a diameter on each side (what lies
    around a ball: carpet, a line, a robot's foot). Colours in HSV (full-range hue) and Lab.
    """
    h_img, w_img = mask.shape
    rows = []
    for rank, b in enumerate(blobs):
        d = max(b.width_px, b.height_px)
        m = max(2, d // 2)
        x0, y0, x1, y1 = max(0, b.x0 - m), max(0, b.y0 - m), min(w_img, b.x1 + 1 + m), min(h_img, b.y1 + 1 + m)
        crop = bgr[y0:y1, x0:x1]
        hsv = cv2.cvtColor(crop, cv2.COLOR_BGR2HSV_FULL).reshape(-1, 3)
        lab = cv2.cvtColor(crop, cv2.COLOR_BGR2LAB).reshape(-1, 3)
        own = np.zeros(crop.shape[:2], bool)
        own[b.y0 - y0:b.y1 + 1 - y0, b.x0 - x0:b.x1 + 1 - x0] = mask[b.y0:b.y1 + 1, b.x0:b.x1 + 1] > 0
        own = own.ravel()
        ring_mask = mask[y0:y1, x0:x1].ravel() > 0
        inside, ring = hsv[own], hsv[~own]
        expected = float(size.expected_px(b.cy_px))
        hue_hist = np.bincount(inside[:, 0] // (256 // _HUE_BINS), minlength=_HUE_BINS)[:_HUE_BINS] / max(1, len(inside))
        own_stats = _region_stats(inside, lab[own])
        ring_stats = _region_stats(ring, lab[~own])
        rows.append([
            b.cy_px / h_img, math.log(d), math.log(d / expected), b.width_px / b.height_px,
            b.area_px / (b.width_px * b.height_px), b.roundness / 100.0, math.log(b.area_px), float(rank),
            own_stats[0], own_stats[1], own_stats[2], own_stats[3],
            float(inside[:, 1].std()) / 255.0 if len(inside) else 0.0,
            float(inside[:, 2].std()) / 255.0 if len(inside) else 0.0,
            float(lab[own][:, 0].mean()) / 255.0 if own.any() else 0.0, own_stats[4], own_stats[5],
            *ring_stats[:4], ring_stats[4], ring_stats[5],
            own_stats[3] - ring_stats[3], float(ring_mask[~own].mean()) if (~own).any() else 0.0,
            *hue_hist.tolist(),
        ])
    return np.asarray(rows, dtype=np.float32).reshape(len(blobs), len(FEATURE_NAMES))


@dataclass(frozen=True, slots=True, eq=False)
class BallClassifier:
    """A trained choice among candidates: forest, size model and the score a ball needs."""

    forest: Forest
    size: SizeModel
    threshold: float  # minimum P(ball) of the best candidate for it to be reported

    def __post_init__(self) -> None:
        if self.forest.n_features != len(FEATURE_NAMES):
            raise ValueError(f"ball classifier: forest takes {self.forest.n_features} features, "
                             f"the candidates have {len(FEATURE_NAMES)}")

    def scores(self, bgr: np.ndarray, mask: np.ndarray, blobs: list[Blob]) -> np.ndarray:
        """P(ball) of each candidate, (len(blobs),) float64."""
        return self.forest.predict_proba(candidate_features(bgr, mask, blobs, self.size))

    def best(self, bgr: np.ndarray, mask: np.ndarray, blobs: list[Blob]) -> tuple[Blob | None, float]:
        """The highest-scoring candidate and its score; (None, score) below the threshold."""
        if not blobs:
            return None, 0.0
        p = self.scores(bgr, mask, blobs)
        i = int(np.argmax(p))
        return (blobs[i] if p[i] >= self.threshold else None), float(p[i])

    def to_arrays(self) -> dict[str, np.ndarray]:
        out = {f"forest_{k}": v for k, v in self.forest.to_arrays().items()}
        out["size"] = np.array([self.size.a, self.size.b, self.size.min_px])
        out["threshold"] = np.array([self.threshold])
        out["feature_names"] = np.array(FEATURE_NAMES)
        return out

    @classmethod
    def from_arrays(cls, arrays) -> "BallClassifier":
        names = tuple(str(n) for n in np.asarray(arrays["feature_names"]).ravel())
        if names != FEATURE_NAMES:
            raise ValueError("ball classifier: trained on other features than this version computes")
        forest = Forest.from_arrays({k[len("forest_"):]: arrays[k] for k in arrays if k.startswith("forest_")})
        a, b, min_px = (float(v) for v in np.asarray(arrays["size"]).ravel()[:3])
        return cls(forest, SizeModel(a, b, min_px), float(np.asarray(arrays["threshold"]).ravel()[0]))


class BallFinder:
    """Colour table -> red improvement -> blobs -> the seed's best ball blob or the classifier's.

    ``max_candidates``: how many of the largest blobs are candidates (the ball is rarely
    the largest on real footage, but nearly always among the first few dozen).
    """

    def __init__(self, table: ColorTable, *, color: Color = Color.ORANGE, min_area_px: int = 6,
                 min_roundness: float = 45.0, candidate_min_area_px: int = 3, max_candidates: int = 24,
                 classifier: BallClassifier | None = None) -> None:
        self._lut = table.color_lut(color)
        self.min_area_px, self.min_roundness = min_area_px, min_roundness
        self.candidate_min_area_px, self.max_candidates = candidate_min_area_px, max_candidates
        self.classifier = classifier

    def mask(self, bgr: np.ndarray) -> np.ndarray:
        """The ball colour after red improvement, (H, W) uint8 0/1."""
        return red_improvement(mask_from_lut(self._lut, bgr))

    def candidates(self, bgr: np.ndarray) -> tuple[np.ndarray, list[Blob]]:
        """(mask, the largest blobs of at least ``candidate_min_area_px``, largest first)."""
        m = self.mask(bgr)
        return m, find_blobs(m, self.candidate_min_area_px, self.max_candidates)

    def seed_ball(self, bgr: np.ndarray) -> Blob | None:
        """The seed's method: the largest blob if it is big and round enough."""
        return best_ball_blob(find_blobs(self.mask(bgr), self.min_area_px, 1), self.min_area_px,
                              self.min_roundness)

    def classified_ball(self, bgr: np.ndarray) -> tuple[Blob | None, float]:
        """The classifier's ball among the candidates, with its score (needs a classifier)."""
        if self.classifier is None:
            raise ValueError("BallFinder has no classifier")
        m, blobs = self.candidates(bgr)
        return self.classifier.best(bgr, m, blobs)

    def ball(self, bgr: np.ndarray) -> Blob | None:
        """The classifier's ball if there is a classifier, else the seed's."""
        return self.classified_ball(bgr)[0] if self.classifier is not None else self.seed_ball(bgr)
