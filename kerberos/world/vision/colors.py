"""The seed's "8 colour image" (4.2.1): every pixel mapped to a RoboCup main colour.

A 15-bit RGB 555 lookup table (32768 entries, one ``Color`` byte each) does the mapping;
the index of a BGR pixel is ``(b >> 3) << 10 | (g >> 3) << 5 | (r >> 3)``. The table is
built once, by either of the seed's two methods:

- ``ColorTable.from_hsv``: HSV-threshold filtering, robust to light changes; the default.
- ``ColorTable.from_samples``: RGB-set filtering, calibrated from labelled pixel regions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np

from kerberos.world.field import Color

LUT_SIZE = 1 << 15
_N_CLASSES = len(Color)


@dataclass(frozen=True, slots=True)
class HsvThresholds:
    """HSV-threshold classes. Hue in degrees [0, 360), saturation and value in [0, 1].

    Order of the tests: V below ``black_v_max`` is BLACK (hue and saturation of dark
    pixels are noise); low saturation and high value is WHITE; a saturated pixel takes
    the class of its hue range (``lo > hi`` wraps through 0 degrees); the rest is UNKNOWN.
    """

    black_v_max: float = 0.30
    white_s_max: float = 0.25
    white_v_min: float = 0.60
    chroma_s_min: float = 0.35
    hues: tuple[tuple[Color, float, float], ...] = (
        (Color.ORANGE, 345.0, 40.0),  # the ball; includes red, as the seed's "red" ball
        (Color.YELLOW, 40.0, 75.0),
        (Color.GREEN, 75.0, 165.0),
        (Color.CYAN, 165.0, 200.0),
        (Color.BLUE, 200.0, 270.0),
        (Color.MAGENTA, 270.0, 345.0),
    )


DEFAULT_HSV = HsvThresholds()


def rgb555_index(bgr: np.ndarray) -> np.ndarray:
    """LUT index of BGR uint8 pixels, shape (..., 3) -> (...) uint16.

    OpenCV's RGB -> BGR555 conversion fed with BGR pixels packs exactly
    ``(b >> 3) << 10 | (g >> 3) << 5 | (r >> 3)`` into one 16-bit word per pixel, the seed's
    RGB 555 image, in one vectorised pass (about ten times faster than the numpy shifts).
    """
    px = np.asarray(bgr, dtype=np.uint8)
    shape = px.shape[:-1]
    if px.size == 0:
        return np.zeros(shape, np.uint16)
    img = px if px.ndim == 3 else px.reshape(1, -1, 3)
    packed = cv2.cvtColor(img, cv2.COLOR_RGB2BGR555)  # (h, w, 2) uint8: one native uint16 a pixel
    return packed.view(np.uint16).reshape(shape)


def lut_bgr() -> np.ndarray:
    """The BGR colour each LUT entry stands for (centre of its 8x8x8 bin), shape (32768, 3) uint8."""
    i = np.arange(LUT_SIZE)
    b, g, r = (i >> 10) & 31, (i >> 5) & 31, i & 31
    return (np.column_stack([b, g, r]) * 8 + 4).astype(np.uint8)


def classify_hsv(bgr: np.ndarray, thresholds: HsvThresholds = DEFAULT_HSV) -> np.ndarray:
    """Classify BGR uint8 colours (N, 3) by HSV thresholds -> (N,) uint8 Color values."""
    img = np.asarray(bgr, dtype=np.float32).reshape(1, -1, 3) / 255.0
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV).reshape(-1, 3)  # H in degrees, S, V in [0, 1]
    h, s, v = hsv[:, 0], hsv[:, 1], hsv[:, 2]
    out = np.full(len(hsv), Color.UNKNOWN, dtype=np.uint8)
    chroma = (s >= thresholds.chroma_s_min) & (v > thresholds.black_v_max)
    for color, lo, hi in thresholds.hues:
        in_range = (h >= lo) & (h < hi) if lo <= hi else (h >= lo) | (h < hi)
        out[chroma & in_range] = color
    out[(s <= thresholds.white_s_max) & (v >= thresholds.white_v_min)] = Color.WHITE
    out[v <= thresholds.black_v_max] = Color.BLACK
    return out


def _spread(votes: np.ndarray, radius: int) -> np.ndarray:
    """Separable tent filter over the 32x32x32 colour cube of each class, shape (C, 32, 32, 32)."""
    out = votes
    for axis in (1, 2, 3):
        acc = np.zeros_like(out)
        for d in range(-radius, radius + 1):
            w = radius + 1 - abs(d)
            src = [slice(None)] * 4
            dst = [slice(None)] * 4
            src[axis] = slice(max(0, -d), 32 - max(0, d))
            dst[axis] = slice(max(0, d), 32 - max(0, -d))
            acc[tuple(dst)] += w * out[tuple(src)]
        out = acc
    return out


def _votes(pixels: np.ndarray) -> np.ndarray:
    """Share of BGR pixels (N, 3) in each RGB 555 cell, (32768,) float64 summing to 1 (0 if N = 0)."""
    px = np.asarray(pixels, dtype=np.uint8).reshape(-1, 3)
    if not len(px):
        return np.zeros(LUT_SIZE)
    return np.bincount(rgb555_index(px), minlength=LUT_SIZE) / len(px)


@dataclass(frozen=True, slots=True, eq=False)
class ColorTable:
    """RGB 555 lookup table: ``lut[index]`` is the Color value (uint8) of that colour.

    The table is copied and made read-only; a 0/1 table per colour is precomputed so that
    ``mask`` costs the same as ``classify``.
    """

    lut: np.ndarray  # (32768,) uint8
    _masks: np.ndarray = field(init=False, repr=False)  # (len(Color), 32768) uint8, 0/1

    def __post_init__(self) -> None:
        lut = np.asarray(self.lut)
        if lut.shape != (LUT_SIZE,) or not np.issubdtype(lut.dtype, np.integer) or not (
                (lut >= 0) & (lut < _N_CLASSES)).all():
            raise ValueError(f"colour table must be ({LUT_SIZE},) Color values, got {lut.shape} {lut.dtype}")
        lut = lut.astype(np.uint8)  # a copy: the caller's array stays the caller's
        lut.setflags(write=False)
        masks = (lut[None, :] == np.arange(_N_CLASSES, dtype=np.uint8)[:, None]).astype(np.uint8)
        masks.setflags(write=False)
        object.__setattr__(self, "lut", lut)
        object.__setattr__(self, "_masks", masks)

    @classmethod
    def from_hsv(cls, thresholds: HsvThresholds = DEFAULT_HSV) -> "ColorTable":
        """The seed's HSV-threshold method, applied once to all 32768 RGB 555 colours."""
        return cls(classify_hsv(lut_bgr(), thresholds))

    @classmethod
    def from_samples(cls, samples: Mapping[Color, np.ndarray], radius: int = 2,
                     background: np.ndarray | None = None, background_weight: float = 1.0) -> "ColorTable":
        """The seed's RGB-set method: calibrate from labelled pixels, ``{Color: (N, 3) BGR uint8}``.

        Each sample votes for its own RGB 555 cell; the votes of each class are normalised
        by its sample count (so a big region does not swamp a small one) and spread with a
        tent kernel over ``radius`` cells (8 levels of 256 each) in every channel. A cell
        takes the class with the strongest spread vote, i.e. the nearest labelled set in a
        small RGB neighbourhood; cells no sample reaches stay UNKNOWN.

        ``background``: (M, 3) BGR pixels known to be none of the classes (e.g. everything
        outside the labelled boxes); they vote for UNKNOWN, normalised the same way and
        multiplied by ``background_weight``. A cell goes to a class only where that class
        is more likely than the background times the weight: a weight below 1 keeps more
        of a class (a generous table for candidates), above 1 less.
        """
        votes = np.zeros((_N_CLASSES, LUT_SIZE), dtype=np.float64)
        for color, pixels in samples.items():
            if int(color) == Color.UNKNOWN:
                continue
            votes[int(color)] += _votes(pixels)
        if background is not None:
            votes[Color.UNKNOWN] = background_weight * _votes(background)
        spread = _spread(votes.reshape(_N_CLASSES, 32, 32, 32), radius).reshape(_N_CLASSES, LUT_SIZE)
        lut = np.argmax(spread, axis=0).astype(np.uint8)
        lut[spread.max(axis=0) <= 0.0] = Color.UNKNOWN
        return cls(lut)

    def classify(self, bgr: np.ndarray) -> np.ndarray:
        """8 colour image of a BGR uint8 image: (H, W, 3) -> (H, W) uint8 Color values."""
        return np.take(self.lut, rgb555_index(bgr))

    def color_lut(self, color: Color) -> np.ndarray:
        """Read-only 0/1 uint8 table (32768,) selecting one colour, for ``mask_from_lut``."""
        return self._masks[int(color)]

    def mask(self, bgr: np.ndarray, color: Color) -> np.ndarray:
        """Pixels of one colour: (H, W, 3) BGR uint8 -> (H, W) uint8, 1 where the colour is."""
        return mask_from_lut(self._masks[int(color)], bgr)


def mask_from_lut(color_lut: np.ndarray, bgr: np.ndarray) -> np.ndarray:
    """Apply a precomputed 0/1 colour table (32768,) to a BGR image (H, W, 3) -> (H, W) uint8."""
    return np.take(color_lut, rgb555_index(bgr))


def _hsv(pixels: np.ndarray) -> np.ndarray:
    """BGR uint8 pixels (N, 3) -> (N, 3) float32 H in degrees, S and V in [0, 1]."""
    img = np.asarray(pixels, dtype=np.float32).reshape(1, -1, 3) / 255.0
    return cv2.cvtColor(img, cv2.COLOR_BGR2HSV).reshape(-1, 3)


def hue_arc(hue_deg: np.ndarray, coverage: float) -> tuple[float, float]:
    """Shortest arc of the hue circle holding ``coverage`` of the hues (N,) degrees -> (lo, hi).

    ``lo > hi`` when the arc wraps through 0 degrees, as ``HsvThresholds.hues`` expects.
    """
    h = np.sort(np.mod(np.asarray(hue_deg, dtype=np.float64).ravel(), 360.0))
    n = len(h)
    k = min(n - 1, max(0, int(math.ceil(coverage * n)) - 1))
    ext = np.concatenate([h, h + 360.0])
    widths = ext[k:k + n] - ext[:n]
    i = int(np.argmin(widths))
    return float(h[i]), float(np.mod(ext[i + k], 360.0))


def fit_hsv(samples: Mapping[Color, np.ndarray], coverage: float = 0.96, margin_deg: float = 4.0,
            base: HsvThresholds = DEFAULT_HSV) -> HsvThresholds:
    """HSV thresholds fitted to labelled pixels ``{Color: (N, 3) BGR uint8}`` (seed 4.2.1).

    Each chromatic class gets the shortest hue arc holding ``coverage`` of its samples,
    widened by ``margin_deg`` on both sides; the saturation a chromatic pixel needs and the
    value below which a pixel is black are set so that ``coverage`` of the chromatic
    samples pass both (never stricter than ``base``). WHITE and BLACK samples, if given,
    set the white and black limits the same way. Classes without samples are left out: a
    fitted table names only what it was shown (plus white and black). Where two fitted
    arcs overlap, the class fitted later wins.
    """
    tail = (1.0 - coverage) * 100.0
    hues: list[tuple[Color, float, float]] = []
    s_min, v_max = base.chroma_s_min, base.black_v_max
    white_s, white_v = base.white_s_max, base.white_v_min
    for color, pixels in samples.items():
        px = np.asarray(pixels, dtype=np.uint8).reshape(-1, 3)
        if not len(px) or color == Color.UNKNOWN:
            continue
        hsv = _hsv(px)
        if color == Color.WHITE:
            white_s = float(np.percentile(hsv[:, 1], 100.0 - tail))
            white_v = float(np.percentile(hsv[:, 2], tail))
        elif color == Color.BLACK:
            v_max = max(v_max, float(np.percentile(hsv[:, 2], 100.0 - tail)))
        else:
            lo, hi = hue_arc(hsv[:, 0], coverage)
            hues.append((Color(int(color)), float(np.mod(lo - margin_deg, 360.0)), float(np.mod(hi + margin_deg, 360.0))))
            s_min = min(s_min, float(np.percentile(hsv[:, 1], tail)))
            v_max = min(v_max, float(np.percentile(hsv[:, 2], tail)))
    white_s = min(white_s, s_min)  # a saturated enough pixel is never white
    return HsvThresholds(black_v_max=v_max, white_s_max=white_s, white_v_min=white_v, chroma_s_min=s_min,
                         hues=tuple(hues))
