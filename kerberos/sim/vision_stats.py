"""Honest statistics of the ball vision against ground truth: every frame counts, misses too.

A frame is **eligible** for a camera when, by ground truth, the ball lies wholly inside its
image (for the stereo pair: inside both) and within ``MAX_RANGE_M`` (stereo: of the head;
fisheye: on the floor, of the robot centre). Per camera:

- the detection rate: eligible frames that produced a fix, over all eligible frames;
- the misses by the locator's reason (``BallObservation.miss``), and ``no_observation``
  for eligible frames the stack never answered;
- the error of the fixes relative to distance, p50/p95, by distance band and for a static
  (under ``STATIC_MPS``) and a moving ball (up to ``MOVING_MAX_MPS``; faster is "fast");
  for the fisheye also the bearing error (degrees).

Fixes of ineligible frames (the ball cut by the border, farther than 8 m) are counted apart.
Fixes nearer than 0.5 m count for the detection rate; the error figures cover 0.5-8 m.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

MAX_RANGE_M = 8.0
BANDS_M = ((0.5, 2.0), (2.0, 4.0), (4.0, 8.0))
STATIC_MPS = 0.2
MOVING_MAX_MPS = 5.0


def motion(speed_mps: float) -> str:
    return "static" if speed_mps < STATIC_MPS else "moving" if speed_mps <= MOVING_MAX_MPS else "fast"


class CameraStats:
    """One camera's eligible frames, fixes and misses."""

    def __init__(self) -> None:
        self.eligible = 0
        self.misses: Counter = Counter()
        self.fixes: list[tuple[float, str, float, float]] = []  # (distance, motion, rel error, bearing err deg)
        self.other_fixes = 0

    def fix(self, distance_m: float, speed_mps: float, rel_error: float, bearing_err_deg: float = math.nan) -> None:
        self.eligible += 1
        self.fixes.append((distance_m, motion(speed_mps), rel_error, bearing_err_deg))

    def miss(self, reason: str) -> None:
        self.eligible += 1
        self.misses[reason or "no_blob"] += 1

    def summary(self) -> dict:
        n_fix = len(self.fixes)
        out = {"eligible_frames": self.eligible, "fixes": n_fix,
               "detection_rate": round(n_fix / self.eligible, 4) if self.eligible else None,
               "misses": dict(self.misses.most_common()), "fixes_of_ineligible_frames": self.other_fixes}
        d = np.array([f[0] for f in self.fixes]) if n_fix else np.zeros(0)
        kind = np.array([f[1] for f in self.fixes]) if n_fix else np.zeros(0, str)
        rel = np.array([f[2] for f in self.fixes]) if n_fix else np.zeros(0)
        bear = np.array([f[3] for f in self.fixes]) if n_fix else np.zeros(0)
        banded = (d >= BANDS_M[0][0]) & (d < BANDS_M[-1][1])  # the error figures cover 0.5-8 m
        for m in ("static", "moving", "fast"):
            sel = (kind == m) & banded
            block = {"n": int(sel.sum()), **_pcts(rel[sel], "error_rel")}
            for lo, hi in BANDS_M:
                band = sel & (d >= lo) & (d < hi)
                block[f"{lo:g}-{hi:g}m"] = {"n": int(band.sum()), **_pcts(rel[band], "error_rel")}
            if np.isfinite(bear[sel]).any():
                block.update(_pcts(bear[sel], "bearing_err_deg"))
            out[m] = block
        if np.isfinite(bear[banded]).any():
            out.update(_pcts(bear[banded], "bearing_err_deg"))
        out.update(_pcts(rel[banded], "error_rel"))
        return out

    def points(self) -> list[tuple[float, str, float]]:
        return [(f[0], f[1], f[2]) for f in self.fixes]


def _pcts(values: np.ndarray, name: str) -> dict:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if not len(v):
        return {f"{name}_p50": None, f"{name}_p95": None}
    return {f"{name}_p50": round(float(np.percentile(v, 50)), 5), f"{name}_p95": round(float(np.percentile(v, 95)), 5)}


def bearing_error_deg(est_xy, true_xy) -> float:
    a = math.atan2(est_xy[1], est_xy[0]) - math.atan2(true_xy[1], true_xy[0])
    return abs(math.degrees(math.remainder(a, 2 * math.pi)))


def format_lines(name: str, s: dict) -> list[tuple[str, str]]:
    """Table rows of one camera's summary."""
    def pct(x):
        return "-" if x is None else f"{100 * x:.1f}%"

    rate = s["detection_rate"]
    rows = [(f"{name} detection rate (eligible frames)", f"{'-' if rate is None else f'{100 * rate:.1f}%'} "
             f"({s['fixes']}/{s['eligible_frames']})")]
    if s["misses"]:
        rows.append((f"  {name} misses", ", ".join(f"{k} {v}" for k, v in s["misses"].items())))
    for m in ("static", "moving"):
        b = s[m]
        bands = "  ".join(f"{k} {pct(v['error_rel_p95'])} (n={v['n']})" for k, v in b.items()
                          if isinstance(v, dict))
        rows.append((f"  {name} {m} error/dist p95 by band", bands))
    if s.get("bearing_err_deg_p95") is not None:
        rows.append((f"  {name} bearing error p50/p95", f"{s['bearing_err_deg_p50']:.2f} / {s['bearing_err_deg_p95']:.2f} deg"))
    return rows
