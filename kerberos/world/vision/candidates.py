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
_CROP_SIDE_PX = 40  # colour statistics of a larger crop are taken on a grid of about this many pixels a side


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


_HUE_RAD = 2.0 * math.pi / 256.0  # OpenCV full-range hue: 0-255 = 0-360 degrees


def _channels(hsv: np.ndarray, lab: np.ndarray) -> np.ndarray:
    """Per pixel (N, 7) float32: cos hue, sin hue, S, V, L, a, b (all but the hue in 0..1)."""
    ang = hsv[:, 0].astype(np.float32) * _HUE_RAD
    out = np.empty((len(hsv), 7), np.float32)
    out[:, 0], out[:, 1] = np.cos(ang), np.sin(ang)
    out[:, 2:4] = hsv[:, 1:3]
    out[:, 4:7] = lab
    out[:, 2:] *= 1.0 / 255.0
    return out


def candidate_features(bgr: np.ndarray, mask: np.ndarray, blobs: list[Blob], size: SizeModel) -> np.ndarray:
    """Features (len(blobs), len(FEATURE_NAMES)) float32 of candidate blobs of one image.

    ``bgr``: (H, W, 3) uint8; ``mask``: (H, W) uint8, the candidates' colour mask; ``blobs``
    largest first. A candidate's own pixels are the mask pixels in its bounding box; its
    ring is the other pixels of the box grown by half a diameter on each side (what lies
    around a ball: carpet, a line, a robot's foot). Colours in HSV (full-range hue) and Lab,
    on a grid of at most ~``_CROP_SIDE_PX`` pixels a side (means need no more; a near ball
    of 150 px would otherwise cost more than the whole colour step).
    """
    h_img, w_img = mask.shape
    out = np.zeros((len(blobs), len(FEATURE_NAMES)), np.float32)
    for rank, b in enumerate(blobs):
        d = max(b.width_px, b.height_px)
        m = max(2, d // 2)
        x0, y0, x1, y1 = max(0, b.x0 - m), max(0, b.y0 - m), min(w_img, b.x1 + 1 + m), min(h_img, b.y1 + 1 + m)
        step = max(1, -(-max(x1 - x0, y1 - y0) // _CROP_SIDE_PX))  # big candidates: every step-th pixel
        crop = bgr[y0:y1:step, x0:x1:step]
        hsv = cv2.cvtColor(crop, cv2.COLOR_BGR2HSV_FULL).reshape(-1, 3)
        ch = _channels(hsv, cv2.cvtColor(crop, cv2.COLOR_BGR2LAB).reshape(-1, 3))
        own = np.zeros((y1 - y0, x1 - x0), bool)
        own[b.y0 - y0:b.y1 + 1 - y0, b.x0 - x0:b.x1 + 1 - x0] = mask[b.y0:b.y1 + 1, b.x0:b.x1 + 1] > 0
        own = own[::step, ::step].ravel()
        colour = mask[y0:y1:step, x0:x1:step].ravel() > 0
        inside, ring = ch[own], ch[~own]
        mean_in = inside.mean(axis=0) if len(inside) else np.zeros(7, np.float32)
        std_in = inside.std(axis=0) if len(inside) else np.zeros(7, np.float32)
        mean_ring = ring.mean(axis=0) if len(ring) else np.zeros(7, np.float32)
        hue_hist = np.bincount(hsv[own, 0] // (256 // _HUE_BINS), minlength=_HUE_BINS)[:_HUE_BINS]
        out[rank] = (
            b.cy_px / h_img, math.log(d), math.log(d / float(size.expected_px(b.cy_px))), b.width_px / b.height_px,
            b.area_px / (b.width_px * b.height_px), b.roundness / 100.0, math.log(b.area_px), float(rank),
            *mean_in[:4], std_in[2], std_in[3], *mean_in[4:7],
            *mean_ring[:4], mean_ring[5], mean_ring[6],
            mean_in[3] - mean_ring[3], float(colour[~own].mean()) if len(ring) else 0.0,
            *(hue_hist / max(1, len(inside))),
        )
    return out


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
