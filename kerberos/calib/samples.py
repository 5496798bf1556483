"""Labelled pixels and labelled images for calibration, from the three label sources.

- YOLO boxes (``--yolo``): the ball (class 0) gives the ball colour, sampled inside the
  ellipse inscribed in its box shrunk to ``BALL_SHRINK`` of its radius (the box corners
  are carpet, the rim is blurred); everything outside all boxes (grown by ``BOX_MARGIN_PX``)
  is background, ``BACKGROUND_PER_IMAGE`` random pixels an image;
- rectangles (``--boxes``): every pixel of a box is its colour;
- masks (``--masks``): every pixel with a nonzero mask value is that colour.

``split`` is the documented hold-back rule: without a test folder, every fourth image
(sorted by path, the 4th, 8th, ...) is held back, the rest calibrates.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kerberos.io import datasets as ds
from kerberos.world.field import Color

BALL_CLASS = 0  # YOLO class of the ball in msl-real (obj.names)
BALL_COLOR = Color.ORANGE  # the project's ball colour, whatever the ball's real hue
BALL_SHRINK = 0.6
BOX_MARGIN_PX = 2
BACKGROUND_PER_IMAGE = 20_000
HOLD_BACK_EVERY = 4


@dataclass
class Samples:
    """Labelled BGR pixels: ``{Color: (N, 3) uint8}`` plus background (M, 3) uint8 (may be empty)."""

    by_color: dict[Color, list[np.ndarray]] = field(default_factory=dict)
    background: list[np.ndarray] = field(default_factory=list)

    def add(self, color: Color, px: np.ndarray) -> None:
        if len(px):
            self.by_color.setdefault(Color(int(color)), []).append(px.reshape(-1, 3))

    def pixels(self) -> dict[Color, np.ndarray]:
        return {c: np.concatenate(v) for c, v in self.by_color.items()}

    def background_pixels(self) -> np.ndarray:
        return np.concatenate(self.background) if self.background else np.zeros((0, 3), np.uint8)


def ball_ellipse(shape: tuple[int, int], box: ds.LabelBox, shrink: float = BALL_SHRINK) -> np.ndarray:
    """Bool mask (H, W) of the ellipse inscribed in a box, radii scaled by ``shrink``."""
    h, w = shape
    cx, cy = (box.x0 + box.x1) / 2.0 - 0.5, (box.y0 + box.y1) / 2.0 - 0.5
    rx, ry = max(0.5, (box.x1 - box.x0) / 2.0 * shrink), max(0.5, (box.y1 - box.y0) / 2.0 * shrink)
    y0, y1 = max(0, int(cy - ry)), min(h, int(cy + ry) + 2)
    x0, x1 = max(0, int(cx - rx)), min(w, int(cx + rx) + 2)
    out = np.zeros((h, w), bool)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    out[y0:y1, x0:x1] = ((xx - cx) / rx) ** 2 + ((yy - cy) / ry) ** 2 <= 1.0
    return out


def outside_boxes(shape: tuple[int, int], boxes: Sequence[ds.LabelBox], margin_px: int = BOX_MARGIN_PX) -> np.ndarray:
    """Bool mask (H, W): pixels outside every box grown by ``margin_px``."""
    out = np.ones(shape, bool)
    for b in boxes:
        out[max(0, int(b.y0) - margin_px):max(0, int(np.ceil(b.y1)) + margin_px),
            max(0, int(b.x0) - margin_px):max(0, int(np.ceil(b.x1)) + margin_px)] = False
    return out


def yolo_samples(img: np.ndarray, boxes: Sequence[ds.LabelBox], rng: np.random.Generator,
                 into: Samples, n_background: int = BACKGROUND_PER_IMAGE) -> None:
    """Ball and background pixels of one YOLO-labelled image, added to ``into``."""
    shape = img.shape[:2]
    for b in boxes:
        if b.label == BALL_CLASS:
            into.add(BALL_COLOR, img[ball_ellipse(shape, b)])
    bg = img[outside_boxes(shape, boxes)]
    if len(bg):
        into.background.append(bg[rng.choice(len(bg), min(n_background, len(bg)), replace=False)])


def box_samples(img: np.ndarray, boxes: Sequence[ds.LabelBox], into: Samples) -> None:
    """Every pixel of each labelled rectangle is its colour."""
    h, w = img.shape[:2]
    for b in boxes:
        x0, y0 = max(0, int(round(b.x0))), max(0, int(round(b.y0)))
        x1, y1 = min(w, int(round(b.x1))), min(h, int(round(b.y1)))
        into.add(Color(b.label), img[y0:y1, x0:x1])


def mask_samples(img: np.ndarray, mask: np.ndarray, into: Samples) -> None:
    """Pixels of each nonzero mask value are that Color."""
    for value in np.unique(mask):
        if value and value < len(Color):
            into.add(Color(int(value)), img[mask == value])


def split(items: Sequence, every: int = HOLD_BACK_EVERY) -> tuple[list, list]:
    """(calibration, held back): every ``every``-th item (1-based) is held back."""
    train = [x for i, x in enumerate(items) if (i + 1) % every]
    test = [x for i, x in enumerate(items) if not (i + 1) % every]
    return train, test


Loader = Callable[[Samples, np.random.Generator], None]


def collect(loaders: Sequence[tuple[str, Loader]], seed: int = 0,
            progress: Callable[[int, int, str], None] | None = None) -> Samples:
    """Run per-image loaders (name, fn(samples, rng)) into one ``Samples``, with progress."""
    out, rng = Samples(), np.random.default_rng(seed)
    for i, (name, fn) in enumerate(loaders):
        if progress:
            progress(i, len(loaders), Path(name).name)
        fn(out, rng)
    if progress:
        progress(len(loaders), len(loaders), "")
    return out


def hits_ball(cx_px: float, cy_px: float, boxes: Sequence[ds.LabelBox]) -> bool:
    """The detection rule: a reported ball counts if its centre lies inside a ball box."""
    return any(b.label == BALL_CLASS and b.x0 <= cx_px + 0.5 <= b.x1 and b.y0 <= cy_px + 0.5 <= b.y1 for b in boxes)


def has_ball(boxes: Sequence[ds.LabelBox]) -> bool:
    return any(b.label == BALL_CLASS for b in boxes)
