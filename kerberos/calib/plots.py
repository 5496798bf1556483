"""Small charts drawn with OpenCV (no plotting library on the robot or in CI)."""

from __future__ import annotations

import cv2
import numpy as np

_PALETTE = [(180, 119, 31), (14, 127, 255), (44, 160, 44), (40, 39, 214), (189, 103, 148), (75, 86, 140),
            (194, 119, 227), (127, 127, 127)]
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def bar_chart(title: str, groups: list[str], series: dict[str, list[float]], width: int = 900,
              height: int = 420, y_max: float = 1.0) -> np.ndarray:
    """Grouped bars (one group per entry of ``groups``, one bar per series), values in [0, y_max]."""
    img = np.full((height, width, 3), 255, np.uint8)
    left, right, top, bottom = 60, 230, 40, 50
    cv2.putText(img, title, (left, 25), _FONT, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    plot_w, plot_h = width - left - right, height - top - bottom
    for k in range(6):
        y = top + plot_h - int(plot_h * k / 5)
        cv2.line(img, (left, y), (left + plot_w, y), (225, 225, 225), 1)
        cv2.putText(img, f"{y_max * k / 5:.1f}", (15, y + 5), _FONT, 0.45, (80, 80, 80), 1, cv2.LINE_AA)
    n_s = max(1, len(series))
    group_w = plot_w / max(1, len(groups))
    bar_w = group_w * 0.8 / n_s
    for gi, g in enumerate(groups):
        x_group = left + gi * group_w + group_w * 0.1
        for si, values in enumerate(series.values()):
            v = float(np.clip(values[gi], 0.0, y_max))
            x0 = int(x_group + si * bar_w)
            cv2.rectangle(img, (x0, top + plot_h - int(plot_h * v / y_max)), (int(x0 + bar_w) - 2, top + plot_h),
                          _PALETTE[si % len(_PALETTE)], -1)
        cv2.putText(img, g, (int(x_group + group_w * 0.35), height - 20), _FONT, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    for si, name in enumerate(series):
        y = top + 10 + 22 * si
        cv2.rectangle(img, (width - right + 15, y - 10), (width - right + 30, y + 3), _PALETTE[si % len(_PALETTE)], -1)
        cv2.putText(img, name, (width - right + 38, y + 2), _FONT, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return img
