"""A small JPEG of a camera frame for the coach's page."""

from __future__ import annotations

import cv2
import numpy as np

THUMB_WIDTH_PX = 160
JPEG_QUALITY = 70


def thumbnail_jpeg(bgr: np.ndarray, width_px: int = THUMB_WIDTH_PX, quality: int = JPEG_QUALITY) -> bytes:
    """``bgr`` (H, W, 3) uint8 scaled to ``width_px`` wide (aspect kept) as JPEG bytes."""
    h, w = bgr.shape[:2]
    small = cv2.resize(bgr, (width_px, max(1, round(h * width_px / w))), interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return buf.tobytes()
