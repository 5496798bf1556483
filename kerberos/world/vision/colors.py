"""The seed's "8 colour image" (4.2.1): every pixel mapped to a RoboCup main colour.

A 15-bit RGB 555 lookup table (32768 entries, one ``Color`` byte each) does the mapping;
the index of a BGR pixel is ``(b >> 3) << 10 | (g >> 3) << 5 | (r >> 3)``. The table is
built once, by either of the seed's two methods:

- ``ColorTable.from_hsv``: HSV-threshold filtering, robust to light changes; the default.
- ``ColorTable.from_samples``: RGB-set filtering, calibrated from labelled pixel regions.
"""

from __future__ import annotations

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
    """LUT index of BGR uint8 pixels, shape (..., 3) -> (...) uint16."""
    s = np.asarray(bgr, dtype=np.uint8) >> 3
    idx = s[..., 0].astype(np.uint16) << 10
    idx |= s[..., 1].astype(np.uint16) << 5
    idx |= s[..., 2]
    return idx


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
    def from_samples(cls, samples: Mapping[Color, np.ndarray], radius: int = 2) -> "ColorTable":
        """The seed's RGB-set method: calibrate from labelled pixels, ``{Color: (N, 3) BGR uint8}``.

        Each sample votes for its own RGB 555 cell; the votes of each class are normalised
        by its sample count (so a big region does not swamp a small one) and spread with a
        tent kernel over ``radius`` cells (8 levels of 256 each) in every channel. A cell
        takes the class with the strongest spread vote, i.e. the nearest labelled set in a
        small RGB neighbourhood; cells no sample reaches stay UNKNOWN.
        """
        votes = np.zeros((_N_CLASSES, LUT_SIZE), dtype=np.float64)
        for color, pixels in samples.items():
            px = np.asarray(pixels, dtype=np.uint8).reshape(-1, 3)
            if len(px):
                votes[int(color)] += np.bincount(rgb555_index(px), minlength=LUT_SIZE) / len(px)
        votes[Color.UNKNOWN] = 0.0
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
